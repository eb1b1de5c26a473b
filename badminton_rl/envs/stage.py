"""A stage config (``conf/stage/*.yaml``) -> the env's reward manager and curriculum."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import torch

from badminton_rl.cfgutil import ConfigError
from badminton_rl.rewards import RewardManager, SigmaCurriculum

STAGE_KEYS = ("name", "previous", "domain_rand", "obs_noise", "curriculum", "rewards")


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
