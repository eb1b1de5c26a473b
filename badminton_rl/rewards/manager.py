"""RewardManager: turns a stage's ``rewards:`` table into one reward per world per step.

The dt convention lives here and only here (legged_gym's): the reward of a control step is

    r_t = sum_k  w_k * dt * term_k(state_t)

with ``w_k`` the Table V weight from ``conf/stage`` and ``dt`` the policy period (0.02 s). A
dense term of weight w is therefore worth about w per second of episode whatever the control
rate, and a sparse one (``swing``, active in one step) is worth ``w * dt`` per event
(4000 * 0.02 = 80 per hit at the peak of r_swing).

Logging: ``last_terms`` holds this step's weighted, dt-scaled per-term values; per-world
episode sums of the same values are accumulated in ``episode_sums`` (N, T) and :meth:`reset`
returns their mean over the worlds being reset, keyed ``Episode_Reward/<term>``. That is the plain mean episode sum
(not legged_gym's division by the maximal episode length in seconds): the values of all
terms add up to the mean episode return of those worlds, whatever the episode lengths.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import torch

from ..cfgutil import ConfigError, to_plain
from ..mdp.state import MdpState
from .registry import REQUIRED, TermSpec, registered_terms

__all__ = ["LOG_PREFIX", "RewardManager"]

LOG_PREFIX = "Episode_Reward/"
_ENTRY_KEYS = ("weight", "params")


class RewardManager:
    """Validated set of weighted terms for one stage.

    Args:
        terms_cfg: ``{term: {weight: float | None, params: {name: value}}}``. A term whose
            weight (or whole entry) is ``None`` is dropped, which is how a stage delta removes
            a term of the stage it builds on. Parameters not given keep the function defaults.
        num_envs: number of worlds N.
        device: torch device of the state tensors.
        dt: control period in s (``RobotInfo.control_dt``), the scale applied to every weight.

    Raises:
        ConfigError: at construction, for an unknown term (lists the valid terms), a missing or
            non-numeric weight (names the term), an unknown entry key, an unknown parameter
            (lists the term's parameters) or a required parameter left out.
    """

    def __init__(self, terms_cfg: Mapping[str, Mapping[str, Any] | None], num_envs: int,
                 device: torch.device | str, dt: float) -> None:
        if not dt > 0.0:
            raise ConfigError(f"RewardManager: dt must be > 0 s, got {dt}")
        terms_cfg = to_plain(terms_cfg) or {}
        if not isinstance(terms_cfg, Mapping):
            raise ConfigError(f"rewards: expected a mapping term -> {{weight, params}}, "
                              f"got {type(terms_cfg).__name__}")
        known = registered_terms()
        unknown = sorted(set(terms_cfg) - set(known))
        if unknown:
            raise ConfigError(f"rewards: unknown term(s) {unknown}; valid terms are {sorted(known)}")

        self.num_envs = int(num_envs)
        self.device = torch.device(device)
        self.dt = float(dt)
        self._specs: dict[str, TermSpec] = {}
        self._weights: dict[str, float] = {}
        self._params: dict[str, dict[str, Any]] = {}
        for name, entry in terms_cfg.items():
            parsed = self._parse_entry(name, entry, known[name])
            if parsed is None:
                continue
            self._specs[name] = known[name]
            self._weights[name], self._params[name] = parsed

        self.last_terms: dict[str, torch.Tensor] = {
            k: torch.zeros(self.num_envs, device=self.device) for k in self._specs}
        # (N, T), columns in term_names order: one masked_fill_ resets every term of a world
        self._episode_sums = torch.zeros(self.num_envs, len(self._specs), device=self.device)
        self._scale: torch.Tensor | None = None  # (T,) weight * dt, built at the first step
        self.last_weighted = torch.zeros_like(self._episode_sums)

    @staticmethod
    def _parse_entry(name: str, entry: Any, spec: TermSpec) -> tuple[float, dict] | None:
        if entry is None:
            return None
        if not isinstance(entry, Mapping):
            raise ConfigError(f"rewards.{name}: expected {{weight: ..., params: {{...}}}}, "
                              f"got {entry!r}")
        bad_keys = sorted(set(entry) - set(_ENTRY_KEYS))
        if bad_keys:
            raise ConfigError(f"rewards.{name}: unknown key(s) {bad_keys}; "
                              f"valid keys are {list(_ENTRY_KEYS)}")
        if "weight" not in entry:
            raise ConfigError(f"rewards.{name}: missing 'weight' (give a number, or null to "
                              f"drop the term)")
        weight = entry["weight"]
        if weight is None:
            return None
        if isinstance(weight, bool) or not isinstance(weight, (int, float)) \
                or not math.isfinite(weight):
            raise ConfigError(f"rewards.{name}: weight must be a finite number, got {weight!r}")
        given = dict(entry.get("params") or {})
        _check_params(name, spec, given)
        missing = [p for p, d in spec.params.items() if d is REQUIRED and p not in given]
        if missing:
            raise ConfigError(f"rewards.{name}: required parameter(s) {missing} not given")
        expected = 1.0 if spec.kind == "reward" else -1.0
        if weight * expected < 0.0:
            warnings.warn(f"rewards.{name}: a {spec.kind} term with weight {weight}; "
                          f"{'costs take negative' if spec.kind == 'cost' else 'rewards take positive'}"
                          f" weights (is the sign a typo?)", stacklevel=3)
        params = {p: d for p, d in spec.params.items() if d is not REQUIRED}
        params.update(given)
        return float(weight), params

    # -- introspection ------------------------------------------------------------------------

    @property
    def term_names(self) -> list[str]:
        """Active terms, in config order."""
        return list(self._specs)

    @property
    def weights(self) -> dict[str, float]:
        """Config weights (Table V), before the dt scaling."""
        return dict(self._weights)

    @property
    def scaled_weights(self) -> dict[str, float]:
        """``weight * dt``: what actually multiplies each term."""
        return {k: w * self.dt for k, w in self._weights.items()}

    @property
    def episode_sums(self) -> torch.Tensor:
        """(N, T) per-world sums of ``w * dt * term`` since each world's episode start, columns
        in ``term_names`` order (the live buffer: read it before :meth:`reset`)."""
        return self._episode_sums

    @property
    def params(self) -> dict[str, dict[str, Any]]:
        """Current parameters of every term (a copy)."""
        return {k: dict(v) for k, v in self._params.items()}

    def spec(self, term: str) -> TermSpec:
        self._require(term)
        return self._specs[term]

    def set_params(self, term: str, **params: Any) -> None:
        """Change parameters of an active term (the sigma curriculum's entry point).

        Raises:
            ConfigError: for a term that is not active or a parameter it does not have.
        """
        self._require(term)
        _check_params(term, self._specs[term], params)
        self._params[term].update(params)

    def _require(self, term: str) -> None:
        if term not in self._specs:
            raise ConfigError(f"reward term {term!r} is not active in this stage; "
                              f"active terms are {self.term_names}")

    # -- per step -----------------------------------------------------------------------------

    def compute(self, state: MdpState) -> torch.Tensor:
        """Total reward ``sum_k w_k * dt * term_k(state)`` of this step, shape (N,).

        Also refreshes ``last_terms`` and adds to the episode sums. No host synchronisation.
        """
        n = state.num_envs
        if n != self.num_envs:
            raise ValueError(f"RewardManager built for {self.num_envs} worlds, got a state of {n}")
        if abs(state.info.control_dt - self.dt) > 1e-9:
            raise ValueError(f"RewardManager built with dt = {self.dt} s, but the state's "
                             f"control_dt is {state.info.control_dt} s (pass the policy period)")
        if not self._specs:
            return torch.zeros(n, device=self.device)
        values = []
        for name, spec in self._specs.items():
            value = spec.fn(state, **self._params[name])
            if value.shape != (n,):
                raise ValueError(f"reward term {name!r} returned shape {tuple(value.shape)}, "
                                 f"expected ({n},)")
            values.append(value)
        # one stacked multiply-add for all terms (a few kernels instead of four per term)
        if self._scale is None or self._scale.device != values[0].device:
            self._scale = torch.tensor([self._weights[t] * self.dt for t in self._specs],
                                       device=values[0].device, dtype=values[0].dtype)
        weighted = torch.stack(values, dim=1) * self._scale  # (N, T)
        self._episode_sums += weighted
        self.last_weighted = weighted  # (N, T) in term_names order
        self.last_terms = dict(zip(self._specs, weighted.unbind(1)))
        return weighted.sum(dim=1)

    def reset(self, env_ids: torch.Tensor | Sequence[int] | None = None) -> dict[str, torch.Tensor]:
        """Mean episode sum per term over the worlds being reset, then zero their sums.

        ``env_ids``: a bool mask (N,) (no host synchronisation at all), long indices, or None
        for all worlds. Returns ``{"Episode_Reward/<term>": 0-d tensor}``: tensors, not floats,
        so that calling it every step costs no host synchronisation (rsl-rl's logger takes
        tensors). Empty for an empty index list; zeros for an all-False mask.
        """
        sums = self._episode_sums
        if env_ids is None:
            means = sums.mean(0)
            sums.zero_()
        elif isinstance(env_ids, torch.Tensor) and env_ids.dtype == torch.bool:
            if env_ids.shape != (self.num_envs,):
                raise ValueError(f"reset mask must have shape ({self.num_envs},), "
                                 f"got {tuple(env_ids.shape)}")
            m = env_ids.to(sums.dtype).unsqueeze(-1)
            means = (sums * m).sum(0) / m.sum().clamp(min=1.0)
            sums.masked_fill_(env_ids.unsqueeze(-1), 0.0)
        else:
            ids = torch.as_tensor(env_ids, dtype=torch.long, device=self.device)
            if ids.numel() == 0:
                return {}
            means = sums[ids].mean(0)
            sums[ids] = 0.0
        return {LOG_PREFIX + name: v for name, v in zip(self._specs, means.unbind())}


def _check_params(term: str, spec: TermSpec, given: Mapping[str, Any]) -> None:
    unknown = sorted(set(given) - set(spec.params))
    if unknown:
        valid = sorted(spec.params) or "none (it takes no parameters)"
        raise ConfigError(f"rewards.{term}: unknown parameter(s) {unknown}; valid parameters "
                          f"are {valid}")
