"""Settings of the shuttle EKF (:mod:`badminton_rl.shuttle.ekf` and its batched twin `ekf_batch`).

:class:`EKFConfig` is a frozen dataclass built from a plain dict or an OmegaConf ``DictConfig``
(``conf/ekf/default.yaml`` holds the same defaults, with units). Construction validates every
field and fails fast: an unknown key names the valid keys, a bad value names the field and the
allowed range.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

from badminton_rl.shuttle.dynamics import DEFAULT_L
from badminton_rl.shuttle.intercept import SearchParams

__all__ = ["EKFConfig"]

_POSITIVE = ("length", "inv_length_std", "meas_std", "max_substep", "gate_chi2", "reset_gap",
             "step_scale", "max_step", "min_step", "max_horizon")
_NON_NEGATIVE = ("accel_psd", "inv_length_psd", "init_resid_floor", "activation_time")


@dataclass(frozen=True)
class EKFConfig:
    """EKF settings; ``conf/ekf/default.yaml`` holds the same defaults with comments."""

    length: float = DEFAULT_L  # nominal aerodynamic length L (m): prior mean / fixed value
    estimate_inv_length: bool = True  # add k = 1/L (1/m) to the state
    inv_length_std: float = 0.05  # prior std of k (1/m)
    inv_length_bounds: tuple[float, float] = (0.05, 1.0)  # k clipped here after updates (1/m)
    meas_std: float = 0.002  # position measurement noise std per axis (m)
    accel_psd: float = 0.02  # white-acceleration process noise PSD (m^2/s^3)
    inv_length_psd: float = 1e-5  # random-walk PSD of k (1/m^2/s)
    init_samples: int = 5  # measurements in the initial least-squares fit
    init_resid_floor: float = 0.001  # m, model-error std added to meas_std in that fit
    max_substep: float = 0.01  # s, longest RK4 substep of the process model
    gate_chi2: float = 16.27  # Mahalanobis gate, chi-square with 3 dof (16.27: p = 0.999)
    reinit_after_rejects: int = 5  # consecutive gate rejections that restart the filter
    reset_gap: float = 0.5  # s without an accepted measurement that starts a new flight
    frame_period: float | None = 0.01  # s, nominal mocap period, for counting dropped frames
    activation_time: float = 0.36  # s of flight seen before predict_intercept answers
    band: tuple[float, float] = (1.5, 1.6)  # m, interception band; crossing level = band[1]
    step_scale: float = 0.3  # intercept search: step = step_scale / (k |v|)
    max_step: float = 0.08  # s, intercept search: longest step
    min_step: float = 0.001  # s, intercept search: shortest retry step near an apex
    max_horizon: float = 3.0  # s, intercept search: give up after this
    newton_iters: int = 3  # intercept search: crossing refinement iterations

    @classmethod
    def from_dict(cls, cfg: Mapping[str, Any] | None) -> EKFConfig:
        """Build from a plain dict or an OmegaConf ``DictConfig``; fails on unknown keys."""
        if cfg is None:
            return cls()
        if isinstance(cfg, cls):
            return cfg
        if not isinstance(cfg, Mapping):
            raise TypeError(f"ekf config: expected a mapping, got {type(cfg).__name__}")
        valid = [f.name for f in fields(cls)]
        unknown = sorted(set(cfg) - set(valid))
        if unknown:
            raise ValueError(f"ekf config: unknown key(s) {unknown}; valid keys are {valid}")
        kw = {k: (tuple(v) if k in ("band", "inv_length_bounds") and v is not None
                  and not isinstance(v, str) else v) for k, v in cfg.items()}
        return cls(**kw)

    def __post_init__(self) -> None:
        def num(name: str) -> float:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"ekf.{name} must be a finite number, got {v!r}")
            return float(v)

        for name in _POSITIVE:
            if num(name) <= 0:
                raise ValueError(f"ekf.{name} must be > 0, got {getattr(self, name)!r}")
        for name in _NON_NEGATIVE:
            if num(name) < 0:
                raise ValueError(f"ekf.{name} must be >= 0, got {getattr(self, name)!r}")
        if not isinstance(self.estimate_inv_length, bool):
            raise TypeError(f"ekf.estimate_inv_length must be true/false, "
                             f"got {self.estimate_inv_length!r}")
        for name, lo in (("init_samples", 3), ("newton_iters", 1),
                         ("reinit_after_rejects", self.init_samples)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < lo:
                raise ValueError(f"ekf.{name} must be an integer >= {lo}, got {v!r}")
        if self.frame_period is not None and (isinstance(self.frame_period, bool) or not
                                              isinstance(self.frame_period, (int, float))
                                              or not self.frame_period > 0):
            raise ValueError(f"ekf.frame_period must be > 0 s or null, got {self.frame_period!r}")
        for name in ("band", "inv_length_bounds"):
            v = getattr(self, name)
            if (not isinstance(v, tuple) or len(v) != 2 or not all(
                    isinstance(c, (int, float)) and not isinstance(c, bool) and math.isfinite(c)
                    for c in v) or not v[0] < v[1]):
                raise ValueError(f"ekf.{name} must be [low, high] with low < high, got {v!r}")
        lo, hi = self.inv_length_bounds
        if not 0 <= lo < 1.0 / self.length < hi:
            raise ValueError(f"ekf.inv_length_bounds {list(self.inv_length_bounds)} must hold "
                             f"1/length = {1.0 / self.length:.4f} 1/m and be >= 0")
        if self.min_step >= self.max_step:
            raise ValueError(f"ekf.min_step ({self.min_step}) must be < max_step "
                             f"({self.max_step})")

    @property
    def dim_x(self) -> int:
        return 7 if self.estimate_inv_length else 6

    def search_params(self) -> SearchParams:
        return SearchParams(z_cross=float(self.band[1]), step_scale=self.step_scale,
                            max_step=self.max_step, min_step=self.min_step,
                            max_horizon=self.max_horizon, newton_iters=self.newton_iters)
