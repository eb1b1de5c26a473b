"""Typed state that observations, rewards and terminations read.

The task env fills one :class:`MdpState` per control step (after physics, after the timers are
updated) and hands it to every reward term, observation builder and termination check. Nothing
downstream reads the simulator directly, so every term can be unit-tested on hand-made tensors
(see :func:`MdpState.zeros`) and the deploy loop can build the very same observation.

Shapes: ``N`` worlds, ``J = 21`` actuated joints, ``F = 2`` feet (left, right).
Frames: ``_w`` world, ``_b`` base (pelvis) frame. Quaternions are MuJoCo order (w, x, y, z).
Units: SI (m, s, rad, N, N*m).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch

from badminton_rl.math3d import quat_apply_inverse, yaw_from_quat

NUM_JOINTS = 21
NUM_FEET = 2


@dataclass
class RobotInfo:
    """Constants of the robot, resolved once at start-up (no per-step work)."""

    joint_names: list[str]
    default_joint_pos: torch.Tensor  # (J,) home pose, rad
    joint_pos_limits: torch.Tensor  # (J, 2) lower, upper, rad
    joint_vel_limits: torch.Tensor  # (J,) rad/s (actuator no-load speed)
    joint_torque_limits: torch.Tensor  # (J,) N*m (actuator peak torque)
    arm_joint_ids: torch.Tensor  # (A,) long, indices into J of the arm joints (hold pose term)
    left_joint_ids: torch.Tensor  # (K,) long, left-side joints in the order of right_joint_ids
    right_joint_ids: torch.Tensor  # (K,) long
    hold_joint_pos: torch.Tensor  # (J,) racket-holding pose for the ``hold`` term, rad
    base_height_nominal: float  # m, pelvis height at ``home`` on flat ground
    total_mass: float  # kg
    control_dt: float  # s, policy period (0.02)


@dataclass
class RobotState:
    base_pos_w: torch.Tensor  # (N, 3)
    base_quat_w: torch.Tensor  # (N, 4)
    base_lin_vel_w: torch.Tensor  # (N, 3)
    base_lin_vel_b: torch.Tensor  # (N, 3)
    base_ang_vel_b: torch.Tensor  # (N, 3)
    projected_gravity_b: torch.Tensor  # (N, 3) unit gravity direction in the base frame
    base_yaw: torch.Tensor  # (N,) rad, heading about world z (0 = facing the net, +x)
    joint_pos: torch.Tensor  # (N, J)
    joint_vel: torch.Tensor  # (N, J)
    joint_vel_prev: torch.Tensor  # (N, J) joint velocity one control step earlier
    joint_torque: torch.Tensor  # (N, J) actuator torque applied in the last physics substep
    actions: torch.Tensor  # (N, J) raw policy action of this step
    prev_actions: torch.Tensor  # (N, J) raw policy action of the previous step
    com_lin_vel_w: torch.Tensor  # (N, 3) whole-body centre-of-mass velocity
    collision_force: torch.Tensor  # (N,) N, summed contact force on bodies that must not touch


@dataclass
class FeetState:
    pos_w: torch.Tensor  # (N, F, 3) sole centre
    quat_w: torch.Tensor  # (N, F, 4)
    lin_vel_w: torch.Tensor  # (N, F, 3)
    contact_force: torch.Tensor  # (N, F) N, normal force from the floor
    contact: torch.Tensor  # (N, F) bool, in contact this step
    first_contact: torch.Tensor  # (N, F) bool, touched down this step
    air_time: torch.Tensor  # (N, F) s, time since lift-off (0 while in contact)
    contact_time: torch.Tensor  # (N, F) s, time since touch-down (0 while in the air)
    last_air_time: torch.Tensor  # (N, F) s, duration of the last completed flight phase
    last_contact_time: torch.Tensor  # (N, F) s, duration of the last completed stance phase
    swing_peak_height: torch.Tensor  # (N, F) m, highest sole height of the current/last swing


@dataclass
class RacketState:
    pos_w: torch.Tensor  # (N, 3) racket head centre (site ``racket_center``)
    quat_w: torch.Tensor  # (N, 4) its z-axis is the face normal
    lin_vel_w: torch.Tensor  # (N, 3)


NO_PREVIOUS_HIT_S = 1.0e3  # TargetState.time_since_hit before the episode's first instant


@dataclass
class TargetState:
    pos_w: torch.Tensor  # (N, 3) active hit target (racket centre at the instant)
    quat_w: torch.Tensor  # (N, 4) target racket orientation; z-axis = n*
    time_to_hit: torch.Tensor  # (N,) s until the active target's instant (may be < 0 just after)
    hit_now: torch.Tensor  # (N,) bool, the scheduled instant falls in this control step
    targets_left: torch.Tensor  # (N,) long, targets not yet scheduled, the active one included
    next_pos_w: torch.Tensor  # (N, 3) the target after the active one (critic only)
    next_quat_w: torch.Tensor  # (N, 4)
    next_time_to_hit: torch.Tensor  # (N,) s
    # (N,) s since the previous scheduled instant of this episode (NO_PREVIOUS_HIT_S before the
    # first): the active target switches at an instant, so "just after a hit" is read here
    time_since_hit: torch.Tensor = field(default=None)


@dataclass
class MdpState:
    info: RobotInfo
    robot: RobotState
    feet: FeetState
    racket: RacketState
    target: TargetState
    episode_time: torch.Tensor = field(default=None)  # (N,) s since the episode start
    # (N,) bool: this step ends the episode in a fall (the env's fall test, set after the physics
    # and before the rewards; False in the states the observations are read from)
    fell: torch.Tensor = field(default=None)

    @property
    def num_envs(self) -> int:
        return self.robot.base_pos_w.shape[0]

    @staticmethod
    def zeros(num_envs: int, info: RobotInfo | None = None, device: str = "cpu") -> MdpState:
        """A neutral state (robot upright at nominal height, everything else zero) for tests."""
        n, j, f = num_envs, NUM_JOINTS, NUM_FEET
        z = lambda *s: torch.zeros(*s, device=device)
        info = info or default_robot_info(device)
        quat = z(n, 4)
        quat[:, 0] = 1.0
        fquat = z(n, f, 4)
        fquat[..., 0] = 1.0
        base = z(n, 3)
        base[:, 2] = info.base_height_nominal
        grav = z(n, 3)
        grav[:, 2] = -1.0
        q = info.default_joint_pos.expand(n, j).clone()
        robot = RobotState(base, quat.clone(), z(n, 3), z(n, 3), z(n, 3), grav, z(n), q, z(n, j),
                           z(n, j), z(n, j), z(n, j), z(n, j), z(n, 3), z(n))
        feet = FeetState(z(n, f, 3), fquat, z(n, f, 3), z(n, f),
                         torch.ones(n, f, dtype=torch.bool, device=device),
                         torch.zeros(n, f, dtype=torch.bool, device=device),
                         z(n, f), z(n, f), z(n, f), z(n, f), z(n, f))
        racket = RacketState(z(n, 3), quat.clone(), z(n, 3))
        target = TargetState(z(n, 3), quat.clone(), z(n),
                             torch.zeros(n, dtype=torch.bool, device=device),
                             torch.zeros(n, dtype=torch.long, device=device),
                             z(n, 3), quat.clone(), z(n),
                             torch.full((n,), NO_PREVIOUS_HIT_S, device=device))
        return MdpState(info, robot, feet, racket, target, z(n),
                        torch.zeros(n, dtype=torch.bool, device=device))


def base_frame_terms(base_quat_w: torch.Tensor, base_lin_vel_w: torch.Tensor
                     ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Derived base quantities of the observation, ``(N, 3), (N, 3), (N,)``: linear velocity
    in the base frame, unit gravity in the base frame, heading. One place for the env and the
    deploy loop, so both build the very same observation."""
    down = torch.zeros_like(base_lin_vel_w)
    down[:, 2] = -1.0
    vecs = torch.stack((base_lin_vel_w, down), dim=1)  # one rotation for both vectors
    lin_vel_b, grav_b = quat_apply_inverse(base_quat_w.unsqueeze(1), vecs).unbind(1)
    return lin_vel_b, grav_b, yaw_from_quat(base_quat_w)


def default_robot_info(device: str = "cpu") -> RobotInfo:
    """Robot constants for tests that run without the MJCF (the env builds the real one)."""
    j = NUM_JOINTS
    names = [f"j{i}" for i in range(j)]
    lim = torch.tensor([[-1.5, 1.5]] * j, device=device)
    return RobotInfo(
        joint_names=names,
        default_joint_pos=torch.zeros(j, device=device),
        joint_pos_limits=lim,
        joint_vel_limits=torch.full((j,), 15.0, device=device),
        joint_torque_limits=torch.full((j,), 96.0, device=device),
        arm_joint_ids=torch.arange(13, 21, device=device),
        left_joint_ids=torch.cat((torch.arange(0, 6), torch.arange(13, 17))).to(device),
        right_joint_ids=torch.cat((torch.arange(6, 12), torch.arange(17, 21))).to(device),
        hold_joint_pos=torch.zeros(j, device=device),
        base_height_nominal=0.72,
        total_mass=30.0,
        control_dt=0.02,
    )
