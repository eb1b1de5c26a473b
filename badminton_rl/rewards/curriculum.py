"""S2 tolerance curriculum: tightens the swing term's sigma_p 2.0 -> 0.1 and sigma_r 8.0 -> 1.0.

The paper: "initial tolerances are wide to allow a full swing to emerge, then gradually
tightened as training progresses". Two modes, chosen by the stage config's ``curriculum:`` block:

* ``iteration``: progress ``t = clip((it - it0 - start) / (end - start), 0, 1)`` over learning
  iterations, ``it0`` being the first iteration this curriculum saw (the stage start: a stage
  resumed from the previous stage's checkpoint inherits rsl-rl's iteration count, and the
  schedule must count from the stage start, not from zero).
* ``success``: ``t = level / num_levels``; the level steps up by one when the measured success
  rate exceeds ``threshold``, at most once every ``patience`` iterations.
* ``error``: ``t = level / num_levels``; the level follows the measured mean hit errors: the
  target level is the tightest one whose sigmas still satisfy ``pos_err^2 <= error_ratio *
  sigma_p`` and ``ori_err <= error_ratio * sigma_r`` (the precision kernel stays on its
  informative part for a typical hit: ``exp(-e^2/sigma_p)exp(-e/sigma_r) >= exp(-2 ratio)``),
  and the level moves one step towards it at most once every ``patience`` iterations (up or
  down). Our first S2 run (TRAINING.md) showed why: on a fixed iteration schedule the sigmas
  reached 0.1 m^2 while the racket was still ~0.8 m off, where the kernel is ~0.002 and flat.

Sigmas follow ``schedule``: ``linear`` ``a + (b - a) t`` or ``geometric`` ``a (b / a)^t``
(uniform in log space, so the tight end gets as many iterations as the loose one).

Call once per learning iteration and hand the result to the manager::

    sigmas = curriculum.update(it, success_rate)      # {"sigma_p": .., "sigma_r": ..}
    reward_manager.set_params(curriculum.term, **sigmas)

``state_dict()`` goes into the checkpoint, so a resumed S2 continues where it stopped. S1 has no
curriculum; S3 has none either and holds the swing sigmas where S2 left them (``inherit_sigmas``),
except ``s3_approach_tightening``, which keeps S2's curriculum on (``start_near`` places it when
the resumed checkpoint has sigmas but no curriculum state).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ..cfgutil import ConfigError, from_mapping

__all__ = ["MODES", "CurriculumCfg", "SigmaCurriculum"]

MODES = ("iteration", "success", "error")


@dataclass
class CurriculumCfg:
    """The stage config's ``curriculum:`` block."""

    term: str = "swing"  # reward term whose parameters are scheduled
    mode: str = "iteration"  # iteration | success | error
    schedule: str = "geometric"  # linear | geometric
    sigma_p: tuple[float, float] = (2.0, 0.1)  # (loose, tight), m^2
    sigma_r: tuple[float, float] = (8.0, 1.0)  # (loose, tight), rad
    start: int = 0  # iteration mode: iterations after the stage start where tightening begins
    end: int = 3000  # ... and where it reaches the tight values
    threshold: float = 0.6  # success mode: success rate that earns the next level
    num_levels: int = 10  # success mode: levels from loose (0) to tight (num_levels)
    patience: int = 50  # success/error modes: minimum iterations between two level steps
    error_ratio: float = 0.5  # error mode: e_pos^2 <= ratio * sigma_p, e_ori <= ratio * sigma_r

    def validate(self, where: str) -> None:
        if self.mode not in MODES:
            raise ConfigError(f"{where}.mode: {self.mode!r}; valid modes are {list(MODES)}")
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
        if self.error_ratio <= 0.0:
            raise ConfigError(f"{where}.error_ratio must be > 0, got {self.error_ratio}")


class SigmaCurriculum:
    """Schedules ``sigma_p`` and ``sigma_r`` of the swing term (see the module docstring)."""

    def __init__(self, cfg: CurriculumCfg | Mapping[str, Any] | None = None) -> None:
        self.cfg = from_mapping(CurriculumCfg, cfg, "curriculum")
        self.origin: int | None = None  # first iteration seen = the stage start
        self.level = 0  # success mode
        self.last_step = 0  # success mode: iteration of the last level change
        self.progress = 0.0  # t in [0, 1]
        self._jump = False  # error mode after a resume from another mode: first measurement sets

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

    def update(self, iteration: int, success_rate: float | None = None,
               pos_err: float | None = None, ori_err: float | None = None) -> dict[str, float]:
        """Advance to learning iteration ``iteration`` and return the current sigmas.

        ``success_rate`` (in [0, 1]) is only read in ``success`` mode, the mean hit errors
        ``pos_err`` (m) and ``ori_err`` (rad) only in ``error`` mode; None leaves the level
        unchanged.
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
            target = self.level
            if c.mode == "success" and success_rate is not None and success_rate > c.threshold:
                target = self.level + 1
            elif c.mode == "error" and pos_err is not None and ori_err is not None:
                target = self._error_level(float(pos_err), float(ori_err))
                if self._jump:  # the saved level came from another mode: take the measured one
                    self.level, self.last_step, self._jump = target, iteration, False
            target = min(max(target, 0), c.num_levels)
            if target != self.level and iteration - self.last_step >= c.patience:
                self.level += 1 if target > self.level else -1
                self.last_step = iteration
            self.progress = self.level / c.num_levels
        return self.sigmas()

    def start_near(self, sigma_p: float) -> int:
        """Put a level mode at the level whose sigma_p is nearest ``sigma_p`` (in log space) and
        return it: for a checkpoint without a curriculum state whose swing sigmas are known (an
        S3 checkpoint, ``inherit_sigmas``), so that the schedule goes on from there instead of
        from its loose end."""
        c = self.cfg
        if c.mode == "iteration":
            raise ConfigError("start_near: an iteration-mode curriculum follows the iteration "
                              "count, not a level")
        dist = [abs(math.log(self._interp(c.sigma_p, lv / c.num_levels) / sigma_p))
                for lv in range(c.num_levels + 1)]
        self.level = dist.index(min(dist))
        self.progress = self.level / c.num_levels
        return self.level

    def _error_level(self, pos_err: float, ori_err: float) -> int:
        """The tightest level whose sigmas keep the typical hit on the kernel's slope."""
        c, best = self.cfg, 0
        for level in range(c.num_levels + 1):
            t = level / c.num_levels
            sp, sr = self._interp(c.sigma_p, t), self._interp(c.sigma_r, t)
            if pos_err ** 2 <= c.error_ratio * sp and ori_err <= c.error_ratio * sr:
                best = level
        return best

    def _interp(self, pair: tuple[float, float], t: float | None = None) -> float:
        a, b = pair
        t = self.progress if t is None else t
        if self.cfg.schedule == "linear":
            return a + (b - a) * t
        return a * (b / a) ** t

    def state_dict(self) -> dict[str, Any]:
        return {"cfg": dataclasses.asdict(self.cfg), "origin": self.origin, "level": self.level,
                "last_step": self.last_step, "progress": self.progress}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore the progress. The schedule itself stays the one of this run's config (the
        command line is the record), but a checkpoint of a different ``mode`` is refused, except
        by ``error`` mode, which follows the errors from wherever it starts: it takes the
        nearest level to the saved progress, then, at its first error measurement, the level
        that the measured errors call for (no patience for that first move). In the level modes
        the saved level is the state and the progress follows this config's ``num_levels``, so
        a schedule extended past its old tight end with the same per-level steps (e.g. 10 ->
        18 levels, sigma_p [2.0, 0.1] -> [2.0, 2.0 * 0.05 ** 1.8]) resumes at the same sigmas."""
        saved_mode = state["cfg"]["mode"]
        if saved_mode != self.cfg.mode and self.cfg.mode != "error":
            raise ConfigError(f"curriculum checkpoint has mode {saved_mode!r}, this config "
                              f"{self.cfg.mode!r}")
        self.origin = state["origin"]
        self.last_step = int(state["last_step"])
        self.progress = float(state["progress"])
        self.level = int(state["level"])
        if saved_mode != self.cfg.mode:
            self.level = round(self.progress * self.cfg.num_levels)
            self._jump = True
        if self.cfg.mode != "iteration":
            self.level = min(max(self.level, 0), self.cfg.num_levels)
            self.progress = self.level / self.cfg.num_levels
