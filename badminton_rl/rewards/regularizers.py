"""Global regularisation terms (the paper's r_global): smoothness, hardware limits, effort.

legged_gym conventions throughout (the paper cites them), written per term below. Sums run
over all J actuated joints; limits come from ``RobotInfo`` (resolved once at start-up).
Soft limits shrink the range about its midpoint by ``soft_ratio`` before it is penalised, as
legged_gym's ``soft_dof_pos_limit`` and friends do.
"""

from __future__ import annotations

import torch

from ..mdp.state import MdpState
from .registry import reward_term

__all__ = [
    "action_rate",
    "collision",
    "dof_acc",
    "dof_pos_limit",
    "dof_torque",
    "dof_torque_limit",
    "dof_vel",
    "dof_vel_limit",
    "energy",
    "momentum_positive",
    "termination",
]


@reward_term(kind="cost")
def action_rate(s: MdpState) -> torch.Tensor:
    """Change of the raw policy action: ``sum_j (a_j - a_prev,j)^2`` (action units^2;
    legged_gym ``action_rate``). 0 for a constant action."""
    return torch.sum(torch.square(s.robot.actions - s.robot.prev_actions), dim=1)


@reward_term(kind="cost")
def dof_pos_limit(s: MdpState, *, soft_ratio: float = 0.95) -> torch.Tensor:
    """Joints beyond their soft position limits: ``sum_j max(lo'_j - q_j, 0) + max(q_j - hi'_j, 0)``
    (rad; legged_gym ``dof_pos_limits``).

    ``[lo', hi']`` is ``RobotInfo.joint_pos_limits`` shrunk about its midpoint to ``soft_ratio``
    of its width. 0 inside the soft range.
    """
    lim = s.info.joint_pos_limits
    mid = 0.5 * (lim[:, 0] + lim[:, 1])
    half = 0.5 * (lim[:, 1] - lim[:, 0]) * soft_ratio
    q = s.robot.joint_pos
    out = torch.clamp(mid - half - q, min=0.0) + torch.clamp(q - (mid + half), min=0.0)
    return torch.sum(out, dim=1)


@reward_term(kind="cost")
def dof_vel_limit(s: MdpState, *, soft_ratio: float = 0.9, clip: float = 1.0) -> torch.Tensor:
    """Joint speed beyond ``soft_ratio`` of its limit: ``sum_j clip(|qd_j| - soft_ratio qd_max,j,
    0, clip)`` (rad/s; legged_gym ``dof_vel_limits``, whose per-joint clip at 1 rad/s keeps one
    runaway joint from dominating). 0 below the soft limit."""
    over = torch.abs(s.robot.joint_vel) - soft_ratio * s.info.joint_vel_limits
    return torch.sum(torch.clamp(over, min=0.0, max=clip), dim=1)


@reward_term(kind="cost")
def dof_torque_limit(s: MdpState, *, soft_ratio: float = 0.9) -> torch.Tensor:
    """Torque beyond ``soft_ratio`` of the actuator peak: ``sum_j max(|tau_j| - soft_ratio
    tau_max,j, 0)`` (N*m; legged_gym ``torque_limits``). 0 below the soft limit."""
    over = torch.abs(s.robot.joint_torque) - soft_ratio * s.info.joint_torque_limits
    return torch.sum(torch.clamp(over, min=0.0), dim=1)


@reward_term(kind="cost")
def dof_acc(s: MdpState) -> torch.Tensor:
    """Joint acceleration: ``sum_j ((qd_j - qd_prev,j) / control_dt)^2`` ((rad/s^2)^2;
    legged_gym ``dof_acc``, differenced over one policy step ``RobotInfo.control_dt``).
    0 at constant joint velocity."""
    acc = (s.robot.joint_vel - s.robot.joint_vel_prev) / s.info.control_dt
    return torch.sum(torch.square(acc), dim=1)


@reward_term(kind="cost")
def dof_vel(s: MdpState) -> torch.Tensor:
    """Joint speed: ``sum_j qd_j^2`` ((rad/s)^2; legged_gym ``dof_vel``). 0 at rest."""
    return torch.sum(torch.square(s.robot.joint_vel), dim=1)


@reward_term(kind="cost")
def dof_torque(s: MdpState) -> torch.Tensor:
    """Joint torque: ``sum_j tau_j^2`` ((N*m)^2; legged_gym ``torques``). 0 without effort."""
    return torch.sum(torch.square(s.robot.joint_torque), dim=1)


@reward_term(kind="reward")
def momentum_positive(s: MdpState, *, v_scale: float = 0.5, deadband: float = 0.3) -> torch.Tensor:
    """Whole-body momentum toward the target: ``1[d > deadband] (1 - exp(-max(0, v_com . u) / v_scale))``.

    ``u`` is the horizontal unit vector from the pelvis to the active target, ``d`` that
    distance (m), ``v_com`` the centre-of-mass velocity (m/s, i.e. linear momentum / total
    mass, so robot-size independent), ``v_scale`` (m/s) the speed at which the credit reaches
    1 - e^-1. Moving away earns nothing; inside ``deadband`` (the target_approach plateau)
    nothing either, so it does not push the robot to oscillate around the target.
    Our definition (the paper names it in r_global without defining it). Range [0, 1).
    """
    delta = s.target.pos_w[:, :2] - s.robot.base_pos_w[:, :2]
    d = torch.norm(delta, dim=-1)
    u = delta / torch.clamp(d, min=1e-6).unsqueeze(-1)
    v_u = torch.clamp(torch.sum(s.robot.com_lin_vel_w[:, :2] * u, dim=-1), min=0.0)
    return (d > deadband).float() * (1.0 - torch.exp(-v_u / v_scale))


@reward_term(kind="cost")
def energy(s: MdpState) -> torch.Tensor:
    """Mechanical power: ``sum_j |tau_j * qd_j|`` (W; the humanoid legged_gym forks' ``energy``).
    0 when no joint both moves and pushes."""
    return torch.sum(torch.abs(s.robot.joint_torque * s.robot.joint_vel), dim=1)


@reward_term(kind="cost")
def collision(s: MdpState, *, threshold: float = 1.0) -> torch.Tensor:
    """Forbidden contact: ``1[F_coll > threshold]`` with ``F_coll`` (N) the summed contact force
    on bodies that must not touch (``RobotState.collision_force``: self-collision, racket or
    knees on the floor ...; the env decides the set). legged_gym ``collision`` counts bodies;
    we have one summed force, so the cost is {0, 1}."""
    return (s.robot.collision_force > threshold).float()


@reward_term(kind="cost")
def termination(s: MdpState) -> torch.Tensor:
    """A fall in this step: ``1[fell]``, the env's own fall test (``env.termination``; invalid
    physics is not a fall); legged_gym ``termination``. Not in the paper's Table V.

    Why it exists: a fall ends the episode with no bootstrap, which costs only the reward still
    to come. After the sixth instant that is under a second of recovery, so a policy can buy a
    better last hit with a fall that costs it nearly nothing (S2 run 5, TRAINING.md)."""
    return s.fell.float()
