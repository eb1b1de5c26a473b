"""What the 50 Hz deploy loop talks to: a robot and a shuttle measurement source.

Any hardware driver or simulator that implements these two small protocols can run the
exported policy. :mod:`badminton_rl.deploy.sim` has the simulator-backed ones used for replay
and tests.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np


@dataclass
class RobotReading:
    """One reading of the robot (world frame z up; quaternions w, x, y, z; SI units)."""

    t: float  # s
    base_pos_w: np.ndarray  # (3,) pelvis position (mocap)
    base_quat_w: np.ndarray  # (4,) pelvis orientation (mocap / IMU)
    base_lin_vel_w: np.ndarray  # (3,) pelvis linear velocity (mocap)
    base_ang_vel_b: np.ndarray  # (3,) IMU gyro, base frame
    joint_pos: np.ndarray  # (21,) rad, joint order of the policy metadata
    joint_vel: np.ndarray  # (21,) rad/s
    racket_pos_w: np.ndarray  # (3,) racket centre (forward kinematics or mocap)
    racket_quat_w: np.ndarray  # (4,) racket frame, z = face normal


class RobotInterface(Protocol):
    def read(self) -> RobotReading: ...

    def apply(self, joint_targets: np.ndarray) -> None:
        """Hand 21 PD position targets (rad) to the joint controllers."""


class ShuttleSource(Protocol):
    def poll(self, t: float) -> list[tuple[float, np.ndarray]]:
        """Measurements ``(timestamp s, position (3,) m)`` that arrived up to time ``t``."""
