"""A stage config (``conf/stage/*.yaml``) -> the env's reward manager and curriculum."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import torch

from badminton_rl.cfgutil import ConfigError
from badminton_rl.rewards import RewardManager, SigmaCurriculum

STAGE_KEYS = ("name", "previous", "domain_rand", "obs_noise", "curriculum", "rewards",
              "inherit_sigmas")


def build_stage(stage: Mapping[str, Any], num_envs: int, device: torch.device | str,
                dt: float) -> tuple[RewardManager, SigmaCurriculum | None]:
    unknown = sorted(set(stage) - set(STAGE_KEYS))
    if unknown:
        raise ConfigError(f"stage: unknown key(s) {unknown}; valid keys are {list(STAGE_KEYS)}")
    manager = RewardManager(stage.get("rewards") or {}, num_envs, device, dt)
    curriculum = SigmaCurriculum.from_stage(stage)
    if curriculum is not None and curriculum.term in manager.term_names:
        manager.set_params(curriculum.term, **curriculum.sigmas())
    return manager, curriculum


def inherited_sigmas(env_state: Mapping[str, Any] | None) -> tuple[str, dict[str, float]] | None:
    """The sigmas a stage with ``inherit_sigmas: true`` takes from a resumed checkpoint's env
    state: the ones an earlier stage inherited itself (``inherited_sigmas``, so that every chunk
    of S3 keeps them), else the last sigmas of the checkpoint's curriculum (S2's tight end, as
    far as it got). ``(term, {"sigma_p", "sigma_r"})``, or None where the checkpoint has neither
    (e.g. after S1: the stage's own params hold)."""
    if not env_state:
        return None
    saved = env_state.get("inherited_sigmas")
    if saved:
        return str(saved["term"]), {k: float(saved[k]) for k in ("sigma_p", "sigma_r")}
    state = env_state.get("curriculum")
    if not state:
        return None
    curriculum = SigmaCurriculum(state["cfg"])
    curriculum.load_state_dict(state)
    return curriculum.term, curriculum.sigmas()
