"""S2 tolerance curriculum: tightens the swing term's sigma_p 2.0 -> 0.1 and sigma_r 8.0 -> 1.0.

The paper: "initial tolerances are wide to allow a full swing to emerge, then gradually
tightened as training progresses". Two modes, chosen by the stage config's ``curriculum:`` block:

* ``iteration``: progress ``t = clip((it - it0 - start) / (end - start), 0, 1)`` over learning
  iterations, ``it0`` being the first iteration this curriculum saw (the stage start: a stage
  resumed from the previous stage's checkpoint inherits rsl-rl's iteration count, and the
  schedule must count from the stage start, not from zero).
* ``success``: ``t = level / num_levels``; the level steps up by one when the measured success
  rate exceeds ``threshold``, at most once every ``patience`` iterations.

Sigmas follow ``schedule``: ``linear`` ``a + (b - a) t`` or ``geometric`` ``a (b / a)^t``
(uniform in log space, so the tight end gets as many iterations as the loose one).

Call once per learning iteration and hand the result to the manager::

    sigmas = curriculum.update(it, success_rate)      # {"sigma_p": .., "sigma_r": ..}
    reward_manager.set_params(curriculum.term, **sigmas)

``state_dict()`` goes into the checkpoint, so a resumed S2 continues where it stopped. S1 has no
curriculum; S3 has none either and fixes the swing sigmas at the tight values in its config.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ..cfgutil import ConfigError, from_mapping

__all__ = ["CurriculumCfg", "SigmaCurriculum"]


@dataclass
class CurriculumCfg:
    """The stage config's ``curriculum:`` block."""

    term: str = "swing"  # reward term whose parameters are scheduled
    mode: str = "iteration"  # iteration | success
    schedule: str = "geometric"  # linear | geometric
    sigma_p: tuple[float, float] = (2.0, 0.1)  # (loose, tight), m^2
    sigma_r: tuple[float, float] = (8.0, 1.0)  # (loose, tight), rad
    start: int = 0  # iteration mode: iterations after the stage start where tightening begins
    end: int = 3000  # ... and where it reaches the tight values
    threshold: float = 0.6  # success mode: success rate that earns the next level
    num_levels: int = 10  # success mode: levels from loose (0) to tight (num_levels)
    patience: int = 50  # success mode: minimum iterations between two level steps

    def validate(self, where: str) -> None:
        if self.mode not in ("iteration", "success"):
            raise ConfigError(f"{where}.mode: {self.mode!r}; valid modes are "
                              f"['iteration', 'success']")
        if self.schedule not in ("linear", "geometric"):
            raise ConfigError(f"{where}.schedule: {self.schedule!r}; valid schedules are "
                              f"['linear', 'geometric']")
        for key in ("sigma_p", "sigma_r"):
            pair = getattr(self, key)
            if len(pair) != 2 or min(pair) <= 0.0:
                raise ConfigError(f"{where}.{key}: expected [loose, tight] > 0, got {pair}")
            setattr(self, key, (float(pair[0]), float(pair[1])))
        if self.end <= self.start:
            raise ConfigError(f"{where}: end ({self.end}) must be > start ({self.start})")
        if self.num_levels < 1 or self.patience < 0:
            raise ConfigError(f"{where}: num_levels must be >= 1 and patience >= 0")


class SigmaCurriculum:
    """Schedules ``sigma_p`` and ``sigma_r`` of the swing term (see the module docstring)."""

    def __init__(self, cfg: CurriculumCfg | Mapping[str, Any] | None = None) -> None:
        self.cfg = from_mapping(CurriculumCfg, cfg, "curriculum")
        self.origin: int | None = None  # first iteration seen = the stage start
        self.level = 0  # success mode
        self.last_step = 0  # success mode: iteration of the last level change
        self.progress = 0.0  # t in [0, 1]

    @classmethod
    def from_stage(cls, stage_cfg: Mapping[str, Any]) -> SigmaCurriculum | None:
        """The curriculum of a composed stage config, or None where it has none."""
        block = stage_cfg.get("curriculum")
        return None if block is None else cls(block)

    @property
    def term(self) -> str:
        return self.cfg.term

    def sigmas(self) -> dict[str, float]:
        """Current values, ``{"sigma_p": m^2, "sigma_r": rad}``."""
        return {"sigma_p": self._interp(self.cfg.sigma_p), "sigma_r": self._interp(self.cfg.sigma_r)}

    def update(self, iteration: int, success_rate: float | None = None) -> dict[str, float]:
        """Advance to learning iteration ``iteration`` and return the current sigmas.

        ``success_rate`` (in [0, 1]) is only read in ``success`` mode, where None leaves the
        level unchanged.
        """
        iteration = int(iteration)
        if self.origin is None:
            self.origin = iteration
            self.last_step = iteration
        c = self.cfg
        if c.mode == "iteration":
            t = (iteration - self.origin - c.start) / (c.end - c.start)
            self.progress = min(max(t, 0.0), 1.0)
        else:
            if (success_rate is not None and success_rate > c.threshold
                    and self.level < c.num_levels and iteration - self.last_step >= c.patience):
                self.level += 1
                self.last_step = iteration
            self.progress = self.level / c.num_levels
        return self.sigmas()

    def _interp(self, pair: tuple[float, float]) -> float:
        a, b = pair
        t = self.progress
        if self.cfg.schedule == "linear":
            return a + (b - a) * t
        return a * (b / a) ** t

    def state_dict(self) -> dict[str, Any]:
        return {"cfg": dataclasses.asdict(self.cfg), "origin": self.origin, "level": self.level,
                "last_step": self.last_step, "progress": self.progress}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore the progress. The schedule itself stays the one of this run's config (the
        command line is the record), but a checkpoint of a different ``mode`` is refused."""
        saved_mode = state["cfg"]["mode"]
        if saved_mode != self.cfg.mode:
            raise ConfigError(f"curriculum checkpoint has mode {saved_mode!r}, this config "
                              f"{self.cfg.mode!r}")
        self.origin = state["origin"]
        self.level = int(state["level"])
        self.last_step = int(state["last_step"])
        self.progress = float(state["progress"])
