"""Locomotion terms (the paper's r_loco): posture, footwork, gait shaping, target approach.

Every function is a pure term ``term(s, *, params) -> (N,)`` on an :class:`MdpState`; it reads
the state and never writes to it. The feet counters (``air_time``, ``contact_time``,
``last_*_time``, ``swing_peak_height``, ``first_contact``) are updated by the env once per step
*before* the rewards, so a term sees this step's contact phase.

Conventions: a ``cost`` term returns a value ``>= 0`` and gets a negative weight in
``conf/stage``; a ``reward`` term returns a value in ``[0, 1]`` and gets a positive weight. The
manager multiplies by ``weight * control_dt``; nothing here knows about dt except ``dof_acc``.
Heights are world z on the flat court (floor at z = 0). Feet are ordered (left, right).
Where the paper names a term without defining it, the docstring says whose meaning we use
(legged_gym, humanoid-gym, unitree_rl_gym) or that the definition is ours.
"""

from __future__ import annotations

import torch

from ..math3d import quat_apply_inverse
from ..mdp.state import MdpState
from .registry import reward_term

__all__ = [
    "air_land_time",
    "base_ang_vel_xy",
    "base_height",
    "base_orientation",
    "contact_no_vel",
    "face_the_net",
    "feet_distance",
    "feet_height",
    "feet_no_fly",
    "feet_orientation",
    "sym_contact_forces",
    "sym_step",
    "target_approach",
]


def _wrap_to_pi(a: torch.Tensor) -> torch.Tensor:
    return torch.atan2(torch.sin(a), torch.cos(a))


@reward_term(kind="reward")
def base_height(s: MdpState, *, offset: float = 0.0, std: float = 0.1) -> torch.Tensor:
    """Pelvis at its nominal height: ``exp(-((z_base - h*) / std)^2)``, ``h* = h_nom + offset``.

    ``z_base`` (m) is the pelvis height above the flat floor, ``h_nom`` is
    ``RobotInfo.base_height_nominal``; ``std`` (m) sets the width. Range ``(0, 1]``, 1 at h*.
    A Gaussian rather than legged_gym's squared cost because Table V gives it a positive weight;
    ``std`` is wide enough (10 cm) that a lunge toward a low target is not ruled out.
    """
    err = s.robot.base_pos_w[:, 2] - (s.info.base_height_nominal + offset)
    return torch.exp(-torch.square(err / std))


@reward_term(kind="cost")
def base_ang_vel_xy(s: MdpState) -> torch.Tensor:
    """Roll/pitch rate of the base: ``wx^2 + wy^2`` ((rad/s)^2, base frame; legged_gym
    ``ang_vel_xy``). 0 when the base only turns about its z-axis."""
    return torch.sum(torch.square(s.robot.base_ang_vel_b[:, :2]), dim=1)


@reward_term(kind="cost")
def base_orientation(s: MdpState) -> torch.Tensor:
    """Base tilt: ``gx^2 + gy^2`` of the projected gravity in the base frame (= sin^2 tilt,
    dimensionless, in [0, 1]; legged_gym ``orientation``). 0 when upright."""
    return torch.sum(torch.square(s.robot.projected_gravity_b[:, :2]), dim=1)


@reward_term(kind="cost")
def contact_no_vel(s: MdpState) -> torch.Tensor:
    """Feet moving while on the ground: ``sum_f c_f * |v_f|^2`` ((m/s)^2, world frame;
    unitree_rl_gym ``contact_no_vel``). Penalises both sliding and the touchdown speed of a
    landing foot (the paper's "touchdown speed", hard landings). 0 for still or airborne feet."""
    c = s.feet.contact.float()
    return torch.sum(c * torch.sum(torch.square(s.feet.lin_vel_w), dim=-1), dim=1)


@reward_term(kind="reward")
def feet_orientation(s: MdpState, *, std: float = 0.2) -> torch.Tensor:
    """Soles parallel to the floor: ``mean_f exp(-|g_xy,f|^2 / std^2)``.

    ``g_xy,f`` is the xy part of world gravity in foot f's frame (``|g_xy| = sin tilt``), so
    ``std`` is a tilt in sine units (0.2 ~ 11.5 deg). Range ``(0, 1]``, 1 with both soles flat.
    Our definition (the paper: "foot posture"); it is the exp kernel of the usual humanoid
    ``feet_orientation`` cost, since Table V gives it a positive weight. Yaw is free.
    """
    g = torch.zeros_like(s.feet.pos_w)
    g[..., 2] = -1.0
    g_f = quat_apply_inverse(s.feet.quat_w, g)
    tilt2 = torch.sum(torch.square(g_f[..., :2]), dim=-1)
    return torch.mean(torch.exp(-tilt2 / std**2), dim=1)


@reward_term(kind="cost")
def feet_no_fly(s: MdpState, *, grace: float = 0.1) -> torch.Tensor:
    """Both feet in the air for too long: ``1[no foot in contact and min_f air_time_f >= grace]``.

    ``min_f air_time_f`` (s) is how long the double flight has lasted, so flights shorter than
    ``grace`` (a split step) are free. Our definition of the paper's "no-double-flight".
    Values {0, 1}; 0 whenever a foot is down.
    """
    airborne = ~torch.any(s.feet.contact, dim=1)
    flight = torch.min(s.feet.air_time, dim=1).values
    return (airborne & (flight >= grace)).float()


@reward_term(kind="reward")
def feet_height(s: MdpState, *, target: float = 0.08, std: float = 0.03) -> torch.Tensor:
    """A proper step: in single support, ``sum_f (1 - c_f) exp(-((h_peak,f - target)/std)^2)``.

    ``h_peak,f`` (m) is the highest sole height of foot f's current swing
    (``FeetState.swing_peak_height``), so the reward grows as the swing foot reaches ``target``
    and overshooting costs it again. 0 in double support and in double flight (so hopping
    earns nothing here). Range [0, 1]. Our definition of the paper's "step height"; it is the
    stepping incentive that the ``air_land_time`` cost bounds.
    """
    swing = (~s.feet.contact).float()
    single = (torch.sum(swing, dim=1) == 1.0).float()
    k = torch.exp(-torch.square((s.feet.swing_peak_height - target) / std))
    return single * torch.sum(swing * k, dim=1)


@reward_term(kind="reward")
def feet_distance(s: MdpState, *, min_dist: float = 0.2, max_dist: float = 0.6,
                  scale: float = 100.0) -> torch.Tensor:
    """Feet neither crossed nor split: humanoid-gym ``feet_distance``.

    ``d = |p_left - p_right|_xy`` (m); ``r = (exp(-scale |min(d - min_dist, 0)|)
    + exp(-scale |max(d - max_dist, 0)|)) / 2``, each deviation clipped at 0.5 m. Range
    ``(0, 1]``, 1 for ``min_dist <= d <= max_dist`` (``scale`` in 1/m).
    """
    d = torch.norm(s.feet.pos_w[:, 0, :2] - s.feet.pos_w[:, 1, :2], dim=-1)
    d_min = torch.clamp(d - min_dist, -0.5, 0.0)
    d_max = torch.clamp(d - max_dist, 0.0, 0.5)
    return 0.5 * (torch.exp(-torch.abs(d_min) * scale) + torch.exp(-torch.abs(d_max) * scale))


@reward_term(kind="cost")
def air_land_time(s: MdpState, *, max_air_time: float = 0.5,
                  min_land_time: float = 0.1) -> torch.Tensor:
    """Feet kept in the air too long, or put down too briefly (the paper's "air_time & land_time").

    ``sum_f [ max(air_time_f - max_air_time, 0)
             + first_contact_f * max(min_land_time - last_contact_time_f, 0) ]``  (s)

    * air: the running flight time of a foot beyond ``max_air_time`` (s), charged every step it
      stays up, so holding a foot up costs quadratically in the overrun and a foot that never
      lands is charged too (an event-only cost would miss it);
    * land: at touchdown, how much the stance before this flight fell short of
      ``min_land_time`` (s): stops tap-dancing (stance phases of one or two control steps).

    Our definition (the paper's text: "penalizes feet staying off the ground too long").
    0 during normal stepping, so that its large Table V weight (-500) bites only on the excess.
    """
    air = torch.clamp(s.feet.air_time - max_air_time, min=0.0)
    land = s.feet.first_contact.float() * torch.clamp(min_land_time - s.feet.last_contact_time,
                                                      min=0.0)
    return torch.sum(air + land, dim=1)


@reward_term(kind="reward")
def sym_contact_forces(s: MdpState, *, std: float = 0.5) -> torch.Tensor:
    """Load shared between the feet in double support: ``1[both down] exp(-(dF / sum F)^2 / std^2)``.

    ``dF = F_left - F_right``, ``sum F = F_left + F_right`` (N, floor normal forces), so the
    ratio is in [-1, 1] and scale-free (``std`` dimensionless: 0.5 gives e^-1 at a 75/25
    split). 0 in single support or flight. Range [0, 1]. Our definition.
    """
    f = s.feet.contact_force
    both = torch.all(s.feet.contact, dim=1).float()
    ratio = (f[:, 0] - f[:, 1]) / torch.clamp(f[:, 0] + f[:, 1], min=1.0)
    return both * torch.exp(-torch.square(ratio) / std**2)


@reward_term(kind="cost")
def sym_step(s: MdpState) -> torch.Tensor:
    """Left and right steps alike in timing: ``|T_air,L - T_air,R| + |T_stance,L - T_stance,R|``.

    ``T_air`` and ``T_stance`` (s) are the durations of each foot's last completed flight and
    stance phases (``last_air_time``, ``last_contact_time``). 0 for a symmetric gait.
    Our definition of the paper's "step symmetry"; joint-space mirror symmetry is not used
    because badminton stances (lunges, the racket side) are asymmetric by nature.
    """
    a, c = s.feet.last_air_time, s.feet.last_contact_time
    return torch.abs(a[:, 0] - a[:, 1]) + torch.abs(c[:, 0] - c[:, 1])


@reward_term(kind="reward")
def face_the_net(s: MdpState, *, yaw: float = 0.0, std: float = 0.5) -> torch.Tensor:
    """Heading toward the net: ``exp(-(wrap(psi - yaw) / std)^2)``.

    ``psi`` = ``RobotState.base_yaw`` (rad, 0 = facing +x, the net); ``yaw`` (rad) the wanted
    heading, ``std`` (rad) the width. Range ``(0, 1]``, 1 when facing the net. Our definition
    (the paper: "orienting the robot towards the incoming shuttle").
    """
    err = _wrap_to_pi(s.robot.base_yaw - yaw)
    return torch.exp(-torch.square(err / std))


@reward_term(kind="reward")
def target_approach(s: MdpState, *, scale: float = 4.0, deadband: float = 0.3) -> torch.Tensor:
    """The paper's S1 r_track: ``exp(-scale * max(d - deadband, 0))``.

    ``d = |(p*_target - p_base)_xy|`` (m) is the horizontal distance from the pelvis to the
    active hit target; ``scale`` (1/m) = 4, ``deadband`` (m) = 0.3 as in the paper.
    Range ``(0, 1]``, 1 anywhere within ``deadband``.
    """
    d = torch.norm(s.target.pos_w[:, :2] - s.robot.base_pos_w[:, :2], dim=-1)
    return torch.exp(-scale * torch.clamp(d - deadband, min=0.0))
