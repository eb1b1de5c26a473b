"""Hit terms (the paper's r_hit): the sparse swing reward and the swing-style shaping.

``swing_reward`` is the paper's kernel on explicit tensors (so it is testable on its own and
reusable by the evaluation code); the registered ``swing`` term applies it at the scheduled hit
instant only. Its tolerances ``sigma_p`` and ``sigma_r`` are tightened during S2 by
:class:`~badminton_rl.rewards.curriculum.SigmaCurriculum` through ``RewardManager.set_params``.

Timing gates read ``TargetState``: ``time_to_hit`` (s until the active target's instant,
negative just after it) and ``targets_left`` (0: no active target any more).
Quaternions are (w, x, y, z); the racket's local z-axis is its face normal.
"""

from __future__ import annotations

import torch

from ..math3d import angle_between, quat_axis, to_yaw_frame
from ..mdp.state import MdpState
from .registry import reward_term

__all__ = ["SPEED_CREDIT", "hit_speed", "hold", "precision_kernel", "racket_approach",
           "racket_errors", "swing", "swing_reward", "y_align"]

SPEED_CREDIT = 0.3  # weight of the racket-speed part r_v inside r_swing (the paper's 0.3)


def racket_errors(racket_pos: torch.Tensor, racket_quat: torch.Tensor,
                  racket_vel: torch.Tensor, target_pos: torch.Tensor,
                  target_quat: torch.Tensor) -> dict[str, torch.Tensor]:
    """The hit's error terms, ``(...)`` each: ``pos_err`` |p - p*| (m), ``ori_err`` the angle
    between the racket z-axis and n* (rad), ``speed`` |v| and ``speed_normal`` v . n* (m/s).
    Used by :func:`swing_reward` and by the env's hit metrics, so both judge the same thing."""
    n_star = quat_axis(target_quat, 2)
    return {
        "pos_err": (racket_pos - target_pos).norm(dim=-1),
        "ori_err": angle_between(quat_axis(racket_quat, 2), n_star),
        "speed": racket_vel.norm(dim=-1),
        "speed_normal": (racket_vel * n_star).sum(-1),
    }


def precision_kernel(pos_err: torch.Tensor, ori_err: torch.Tensor,
                     sigma_p: float | torch.Tensor, sigma_r: float | torch.Tensor) -> torch.Tensor:
    """The paper's hitting-precision factor ``exp(-e_pos^2 / sigma_p) * exp(-e_ori / sigma_r)``
    (``sigma_p`` m^2, ``sigma_r`` rad), in (0, 1]; shared by :func:`swing_reward` and
    :func:`racket_approach`."""
    return torch.exp(-pos_err.square() / sigma_p) * torch.exp(-ori_err / sigma_r)


def swing_reward(racket_pos: torch.Tensor, racket_quat: torch.Tensor, racket_vel: torch.Tensor,
                 target_pos: torch.Tensor, target_quat: torch.Tensor,
                 sigma_p: float | torch.Tensor, sigma_r: float | torch.Tensor,
                 sigma_v: float | torch.Tensor) -> torch.Tensor:
    """The paper's r_swing, evaluated everywhere (the caller gates it in time).

    ``exp(-e_pos^2 / sigma_p) * exp(-e_ori / sigma_r) + 0.3 * (1 - exp(-max(0, v . n*) / sigma_v))``

    * ``e_pos = |p - p*|`` (m): racket centre to target position;
    * ``e_ori`` (rad, [0, pi]): angle between the racket z-axis and ``n*``, the target
      quaternion's z-axis;
    * ``v . n*`` (m/s): racket-centre velocity along ``n*``; motion against ``n*`` earns nothing.

    Units of the tolerances: ``sigma_p`` m^2, ``sigma_r`` rad, ``sigma_v`` m/s.
    Shapes: positions/velocity ``(..., 3)``, quaternions ``(..., 4)``; returns ``(...)`` in
    ``[0, 1.3)``: 1.0 for a perfect still hit, -> 1.3 as the speed along ``n*`` grows.
    """
    e = racket_errors(racket_pos, racket_quat, racket_vel, target_pos, target_quat)
    v_n = torch.clamp(e["speed_normal"], min=0.0)
    precision = precision_kernel(e["pos_err"], e["ori_err"], sigma_p, sigma_r)
    return precision + SPEED_CREDIT * (1.0 - torch.exp(-v_n / sigma_v))


@reward_term(kind="reward")
def swing(s: MdpState, *, sigma_p: float = 2.0, sigma_r: float = 8.0,
          sigma_v: float = 3.0) -> torch.Tensor:
    """The paper's hit reward: ``1[hit_now] * swing_reward(racket, target, sigma_p, sigma_r, sigma_v)``.

    Active only in the control step that holds the scheduled hit instant
    (``TargetState.hit_now``), 0 elsewhere; range ``[0, 1.3)``. Defaults are the loose S2 start
    (sigma_p = 2.0 m^2, sigma_r = 8.0 rad); sigma_v = 3.0 m/s is fixed in the paper.
    """
    r = swing_reward(s.racket.pos_w, s.racket.quat_w, s.racket.lin_vel_w,
                     s.target.pos_w, s.target.quat_w, sigma_p, sigma_r, sigma_v)
    return torch.where(s.target.hit_now, r, torch.zeros_like(r))


@reward_term(kind="reward")
def hit_speed(s: MdpState, *, speed_goal: float = 5.5, sigma_p: float = 0.01,
              sigma_r: float = 0.5) -> torch.Tensor:
    """Speed at a precise hit (ours, not the paper's):
    ``1[hit_now] * exp(-e_pos^2 / sigma_p) * exp(-e_ori / sigma_r) * min(1, max(0, v . n*) / speed_goal)``.

    Active only in the control step that holds a scheduled instant, like :func:`swing`; range
    [0, 1]. Units: ``speed_goal`` m/s, ``sigma_p`` m^2 (0.01: a 0.1 m error keeps e^-1),
    ``sigma_r`` rad.

    Why: the paper's speed credit inside r_swing, ``0.3 (1 - exp(-v / 3))``, saturates early and
    is added to the precision part, so its slope at the learned 2.6-2.9 m/s (0.04 per m/s) is
    small next to what precision pays, and it pays as much for a fast miss as for a fast hit.
    This term pays linearly up to ``speed_goal`` and only in proportion to a tight precision
    kernel, so speed is worth most where the hit is good and never buys a miss
    (TRAINING.md, "S3, run 4").
    """
    if not speed_goal > 0.0:
        raise ValueError(f"hit_speed: speed_goal must be > 0 m/s, got {speed_goal}")
    e = racket_errors(s.racket.pos_w, s.racket.quat_w, s.racket.lin_vel_w, s.target.pos_w,
                      s.target.quat_w)
    speed = torch.clamp(e["speed_normal"] / speed_goal, min=0.0, max=1.0)
    r = precision_kernel(e["pos_err"], e["ori_err"], sigma_p, sigma_r) * speed
    return torch.where(s.target.hit_now, r, torch.zeros_like(r))


def _before_instant(s: MdpState, window_before: float, window_end: float = 0.0) -> torch.Tensor:
    """Bool (N,): a target pending and its instant at most ``window_before`` s ahead and more
    than ``window_end`` s ahead (``window_end < time_to_hit <= window_before``), the pre-hit
    window of the shaping terms."""
    t = s.target.time_to_hit
    return (s.target.targets_left > 0) & (t > window_end) & (t <= window_before)


@reward_term(kind="reward")
def racket_approach(s: MdpState, *, window_before: float = 0.4, sigma_p: float = 0.25,
                    sigma_r: float = 2.0, lead_speed: float = 0.0) -> torch.Tensor:
    """Dense pre-hit shaping (ours, not the paper's): the precision part of the swing kernel,
    ``exp(-e_pos^2 / sigma_p) * exp(-e_ori / sigma_r)``, in every control step of the last
    ``window_before`` seconds before a scheduled instant (``0 < time_to_hit <= window_before``
    with a target pending); 0 elsewhere. Range [0, 1].

    Why: the paper's sparse ``swing`` pays once per hit, so the policy must discover a
    coordinated 0.3-0.4 m reach by exploration alone (TRAINING.md, S2 run 1: 713 iterations did
    not). This term pays for every step the racket is near the target just before the instant,
    so the reach has a gradient from the first iteration. It is S2 shaping: S3 drops it with the
    other approach terms. Units: ``sigma_p`` m^2 (0.25: a 0.5 m error keeps e^-1), ``sigma_r``
    rad, ``window_before`` s.

    ``lead_speed`` (m/s) moves the point it pulls to back along the target normal,
    ``p* - n* lead_speed time_to_hit``: with 0 (the default) the racket is paid for waiting at
    the target, which a fast swing through it forgoes; with ``v`` it is paid for the straight
    approach that reaches the target at the instant with speed ``v`` along ``n*``.
    """
    t = s.target.time_to_hit
    aim = s.target.pos_w
    if lead_speed != 0.0:
        aim = aim - quat_axis(s.target.quat_w, 2) * (lead_speed * t.clamp(min=0.0)).unsqueeze(-1)
    e = racket_errors(s.racket.pos_w, s.racket.quat_w, s.racket.lin_vel_w, aim, s.target.quat_w)
    r = precision_kernel(e["pos_err"], e["ori_err"], sigma_p, sigma_r)
    return torch.where(_before_instant(s, window_before), r, torch.zeros_like(r))


@reward_term(kind="reward")
def hit_stance(s: MdpState, *, offset: tuple[float, float] = (-0.15, 0.0), sigma: float = 0.4,
               window_before: float = 0.6, window_end: float = 0.0) -> torch.Tensor:
    """Pre-hit footwork (ours, not the paper's): ``exp(-|e|^2 / sigma^2)`` with ``e`` the
    target's horizontal offset from the pelvis, in the pelvis' yaw frame (x forward, y left),
    minus ``offset`` (m), in every control step from ``window_before`` s to ``window_end`` s
    before a scheduled instant (``window_end < time_to_hit <= window_before``, a target
    pending); 0 elsewhere. Range [0, 1]; ``sigma`` in m. ``window_end`` > 0 leaves the last
    moments (the backswing and the strike) to the swing terms.

    Why: the paper's ``target_approach`` pays for the pelvis anywhere within 0.3 m of the
    target, but the arm can present the face only from some of those stances: with the pelvis
    held, a target more than ~0.1 m ahead of it is out of reach at the required normal
    (``tools/reach_study.py --stance-x ...``), and the S2 policy of iteration 4153 hits none of
    the targets it meets more than 0.1 m ahead (TRAINING.md, "S2, run 4"). The default offset is
    the middle of the stance map's reachable region (target 0.15 m behind the pelvis).
    """
    if not 0.0 <= window_end < window_before:
        raise ValueError(f"hit_stance: window_end ({window_end}) must be >= 0 and below "
                         f"window_before ({window_before})")
    d = to_yaw_frame(s.target.pos_w - s.robot.base_pos_w, s.robot.base_yaw.reshape(-1))
    ex, ey = d[:, 0] - offset[0], d[:, 1] - offset[1]
    r = torch.exp(-(ex * ex + ey * ey) / (sigma * sigma))
    return torch.where(_before_instant(s, window_before, window_end), r, torch.zeros_like(r))


@reward_term(kind="reward")
def y_align(s: MdpState, *, window_before: float = 0.5, window_after: float = 0.2) -> torch.Tensor:
    """The paper's r_y-align, ``(y_racket . y_world)^2``, around a hit only.

    ``y_racket`` is the racket's local y-axis in the world frame. Active while a target is
    pending and ``-window_after <= time_to_hit <= window_before`` (s): the backswing, the
    strike and the follow-through, which is the motion it is meant to shape (the paper: "a
    human-like backswing and forward swing"); 0 elsewhere so it does not fix the racket pose
    between hits. ``window_before: .inf`` makes it always active. Range [0, 1].
    "After" an instant is read from ``time_since_hit`` (the active target switches to the next
    one at the instant, so ``time_to_hit`` is only negative after the episode's last one).
    """
    y = quat_axis(s.racket.quat_w, 1)
    r = torch.square(y[:, 1])
    t = s.target.time_to_hit
    before = (t <= window_before) & (t >= -window_after)
    after = s.target.time_since_hit <= window_after
    active = (s.target.targets_left > 0) & (before | after)
    return torch.where(active, r, torch.zeros_like(r))


@reward_term(kind="reward")
def hold(s: MdpState, *, min_time_to_hit: float = 1.0, follow_through: float = 0.3) -> torch.Tensor:
    """The paper's r_hold = ``-sum_arm (q_j - q_hold_j)^2`` (rad^2), when no hit is near.

    SIGN EXCEPTION: this is the one term that returns a non-positive value and takes a
    *positive* weight (+10), exactly as the paper writes both r_hold and Table V; every other
    penalty returns a non-negative cost with a negative weight. Its ``kind`` is ``reward``
    (larger is better), so the manager's weight-sign check agrees.

    Arm joints are ``RobotInfo.arm_joint_ids``, the pose ``RobotInfo.hold_joint_pos``. Active
    when no target is left, when the next instant is more than ``min_time_to_hit`` (s) ahead,
    or more than ``follow_through`` (s) past the previous one (``time_since_hit``; or past the
    episode's last, ``time_to_hit < -follow_through``): the paper wants it for stability "when no
    shuttle is launched", and it must fight neither the backswing nor the follow-through. 0 at
    the hold pose and when inactive.
    """
    ids = s.info.arm_joint_ids
    err = s.robot.joint_pos[:, ids] - s.info.hold_joint_pos[ids]
    r = -torch.sum(torch.square(err), dim=1)
    t = s.target.time_to_hit
    follow = s.target.time_since_hit < follow_through
    active = ((s.target.targets_left <= 0) | ((t > min_time_to_hit) & ~follow)
              | (t < -follow_through))
    return torch.where(active, r, torch.zeros_like(r))
