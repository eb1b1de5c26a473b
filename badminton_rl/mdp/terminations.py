"""Episode terminations: falls and invalid physics end an episode; the schedule's end times out."""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from badminton_rl.mdp.state import MdpState


@dataclass
class TerminationConfig:
    min_base_height: float = 0.40  # m: pelvis below this is a fall
    max_tilt: float = 1.0  # rad: pelvis tilt (angle of its z-axis to vertical) above this is a fall

    def validate(self, where: str = "env.termination") -> None:
        if self.min_base_height <= 0 or not 0 < self.max_tilt < 3.15:
            raise ValueError(f"{where}: min_base_height must be > 0 m and max_tilt in (0, pi) rad")


def fallen(s: MdpState, cfg: TerminationConfig) -> torch.Tensor:
    """Bool (N,): base too low or tilted past ``max_tilt``."""
    low = s.robot.base_pos_w[:, 2] < cfg.min_base_height
    # projected gravity z = -cos(tilt)
    tilted = -s.robot.projected_gravity_b[:, 2] < math.cos(cfg.max_tilt)
    return low | tilted
