"""r_hit terms: the paper's swing kernel, its instant gate, y_align and hold."""

import math

import pytest
import torch

from badminton_rl.math3d import quat_from_z_axis
from badminton_rl.mdp.state import MdpState
from badminton_rl.rewards import RewardManager, get_term, hit

SIG = {"sigma_p": 0.1, "sigma_r": 1.0, "sigma_v": 3.0}


def approx(value: torch.Tensor, expected) -> None:
    torch.testing.assert_close(value, torch.as_tensor(expected, dtype=value.dtype).expand_as(value),
                               atol=1e-5, rtol=1e-5)


def rot_x(angle: float) -> torch.Tensor:
    return torch.tensor([math.cos(angle / 2), math.sin(angle / 2), 0.0, 0.0])


def kernel(pos=(0.0, 0.0, 0.0), quat=(1.0, 0.0, 0.0, 0.0), vel=(0.0, 0.0, 0.0), **sig):
    """swing_reward against a target at the origin whose n* is world +z."""
    p, q, v = (torch.tensor(x, dtype=torch.float32) for x in (pos, quat, vel))
    q_star = torch.tensor([1.0, 0.0, 0.0, 0.0])
    return hit.swing_reward(p, q, v, torch.zeros(3), q_star, **{**SIG, **sig})


def test_swing_reward_paper_values():
    approx(kernel(), 1.0)  # perfect still hit
    approx(kernel(vel=(0.0, 0.0, 1e4)), 1.3)  # speed -> infinity along n*
    approx(kernel(vel=(0.0, 0.0, -50.0)), 1.0)  # against n*: no credit
    approx(kernel(vel=(50.0, 0.0, 0.0)), 1.0)  # across n*: no credit
    approx(kernel(vel=(0.0, 0.0, 5.0)), 1.0 + 0.3 * (1 - math.exp(-5.0 / 3.0)))
    assert 1.0 + 0.3 * 0.8 < kernel(vel=(0.0, 0.0, 5.0)) < 1.3  # paper: 5 m/s gives > 80 %
    # known value with both errors: e_pos = 0.2 m, e_ori = 0.5 rad about x
    r = kernel(pos=(0.2, 0.0, 0.0), quat=tuple(rot_x(0.5).tolist()), sigma_p=0.1, sigma_r=1.0)
    approx(r, math.exp(-0.04 / 0.1) * math.exp(-0.5))


def test_swing_reward_monotone_in_both_errors():
    errs = torch.linspace(0.0, 1.5, 16)
    pos = torch.stack((errs, torch.zeros(16), torch.zeros(16)), -1)
    unit = torch.tensor([1.0, 0, 0, 0]).expand(16, 4)
    zeros3 = torch.zeros(16, 3)
    r_pos = hit.swing_reward(pos, unit, zeros3, zeros3, unit, **SIG)
    assert torch.all(r_pos[1:] < r_pos[:-1])
    angles = torch.linspace(0.0, math.pi, 16)
    quats = torch.stack([rot_x(a.item()) for a in angles])
    r_ori = hit.swing_reward(zeros3, quats, zeros3, zeros3, unit, **SIG)
    assert torch.all(r_ori[1:] < r_ori[:-1])
    assert torch.all((r_pos >= 0) & (r_ori >= 0) & (r_pos <= 1.0) & (r_ori <= 1.0))


def test_swing_reward_uses_target_normal_not_world_z():
    n_star = torch.tensor([1.0, 0.0, 0.0])
    q_star = quat_from_z_axis(n_star)
    r = hit.swing_reward(torch.zeros(3), q_star, 1e4 * n_star, torch.zeros(3), q_star, **SIG)
    approx(r, 1.3)
    r_world_z = hit.swing_reward(torch.zeros(3), torch.tensor([1.0, 0, 0, 0]), 1e4 * n_star,
                                 torch.zeros(3), q_star, **SIG)
    approx(r_world_z, math.exp(-math.pi / 2) + 0.3)  # racket normal 90 deg off n*


def test_looser_sigmas_give_more_credit():
    off = {"pos": (0.3, 0.0, 0.0), "quat": tuple(rot_x(0.4).tolist())}
    assert kernel(**off, sigma_p=2.0, sigma_r=8.0) > kernel(**off, sigma_p=0.1, sigma_r=1.0)


def test_swing_term_active_only_at_the_instant():
    s = MdpState.zeros(3)
    s.racket.lin_vel_w[:, 2] = 1e4
    approx(hit.swing(s), 0.0)  # hit_now False everywhere
    s.target.hit_now[:] = torch.tensor([True, False, True])
    s.racket.pos_w[2, 0] = 0.3
    r = hit.swing(s, **SIG)
    approx(r, [1.3, 0.0, math.exp(-0.09 / 0.1) + 0.3])


def test_y_align_value_and_window():
    s = MdpState.zeros(4)
    s.target.targets_left[:] = 1
    s.target.time_to_hit[:] = torch.tensor([0.0, 0.4, -0.1, 0.8])
    approx(hit.y_align(s), [1.0, 1.0, 1.0, 0.0])  # racket y = world y; last is outside
    s.racket.quat_w[:] = rot_x(math.pi / 3)  # y-axis tilted 60 deg: cos^2 = 1/4
    approx(hit.y_align(s, window_before=0.5, window_after=0.2), [0.25, 0.25, 0.25, 0.0])
    s.racket.quat_w[:] = rot_x(math.pi / 2)  # zero point: racket y vertical
    approx(hit.y_align(s, window_before=float("inf")), 0.0)
    s.racket.quat_w[:] = torch.tensor([1.0, 0, 0, 0])
    s.target.targets_left[:] = 0  # no target pending: inactive
    approx(hit.y_align(s, window_before=float("inf")), 0.0)


def test_hold_value_sign_and_gate():
    s = MdpState.zeros(4)
    ids = s.info.arm_joint_ids
    s.robot.joint_pos[:, ids[0]] = 0.5
    s.robot.joint_pos[:, ids[1]] = -1.0
    s.target.targets_left[:] = torch.tensor([1, 1, 1, 0])
    s.target.time_to_hit[:] = torch.tensor([2.0, 0.3, -0.5, 0.3])
    r = hit.hold(s, min_time_to_hit=1.0, follow_through=0.3)
    # the paper's r_hold = -sum (q - q_hold)^2; inactive near the instant (second world)
    approx(r, [-1.25, 0.0, -1.25, -1.25])
    s.robot.joint_pos[:, ids] = s.info.hold_joint_pos[ids]
    approx(hit.hold(s), 0.0)  # zero point: at the hold pose
    s.robot.joint_pos[:, 0] = 1.0  # a leg joint does not count
    approx(hit.hold(s), 0.0)


def test_hold_sign_convention_with_table_weight():
    """hold keeps the paper's sign: values <= 0, weight +10, so deviation lowers the reward."""
    spec = get_term("hold")
    assert spec.kind == "reward"
    s = MdpState.zeros(2)
    s.target.targets_left[:] = 0
    s.robot.joint_pos[1, s.info.arm_joint_ids] = 0.3
    m = RewardManager({"hold": {"weight": 10.0}}, 2, "cpu", 0.02)
    total = m.compute(s)
    approx(total, [0.0, -10.0 * 0.02 * 8 * 0.09])


def test_kinds_and_groups():
    for name in ("swing", "y_align", "hold"):
        assert get_term(name).kind == "reward" and get_term(name).group == "hit"
    assert set(get_term("swing").params) == {"sigma_p", "sigma_r", "sigma_v"}


def test_hold_and_y_align_after_an_instant_read_time_since_hit():
    # just after a hit the next target is already active (time_to_hit > 1 s): the follow-through
    # is read from time_since_hit, so hold stays off and y_align on for that window
    s = MdpState.zeros(3)
    ids = s.info.arm_joint_ids
    s.robot.joint_pos[:, ids[0]] = 0.5
    s.target.targets_left[:] = 3
    s.target.time_to_hit[:] = 1.2
    s.target.time_since_hit[:] = torch.tensor([0.02, 0.25, 0.5])
    approx(hit.hold(s, min_time_to_hit=1.0, follow_through=0.3), [0.0, 0.0, -0.25])
    approx(hit.y_align(s, window_before=0.5, window_after=0.2), [1.0, 0.0, 0.0])


def test_racket_approach_value_and_window():
    s = MdpState.zeros(5)
    s.target.targets_left[:] = torch.tensor([1, 1, 1, 1, 0])
    s.target.time_to_hit[:] = torch.tensor([0.2, 0.4, 0.0, 0.6, 0.2])
    s.racket.pos_w[:, 0] = 0.5  # 0.5 m from the target at the origin, normal aligned
    r = hit.racket_approach(s, window_before=0.4, sigma_p=0.25, sigma_r=2.0)
    # inside the window (0, 0.4]: e^-1; at the instant itself (the sparse swing's step), after
    # the window's start, or with no target pending: 0
    approx(r, [math.exp(-1.0), math.exp(-1.0), 0.0, 0.0, 0.0])
    s.racket.pos_w[:] = 0.0
    s.racket.quat_w[:] = rot_x(0.5)
    approx(hit.racket_approach(s, sigma_r=2.0)[0], math.exp(-0.25))
    s.racket.quat_w[:] = torch.tensor([1.0, 0, 0, 0])
    approx(hit.racket_approach(s)[:2], 1.0)  # zero error: the kernel's top


def test_racket_approach_monotone_in_distance():
    s = MdpState.zeros(16)
    s.target.targets_left[:] = 1
    s.target.time_to_hit[:] = 0.1
    s.racket.pos_w[:, 2] = torch.linspace(0.0, 1.5, 16)
    r = hit.racket_approach(s)
    assert torch.all(r[1:] < r[:-1]) and torch.all((r > 0) & (r <= 1))


def test_racket_approach_lead_speed_pulls_back_along_the_normal():
    s = MdpState.zeros(3)
    s.target.targets_left[:] = 1
    s.target.time_to_hit[:] = torch.tensor([0.1, 0.2, 0.3])
    # n* = world +z (identity target quaternion): with lead 3 m/s the aim is 0.3/0.6/0.9 m below
    s.racket.pos_w[:, 2] = -3.0 * s.target.time_to_hit
    approx(hit.racket_approach(s, lead_speed=3.0), 1.0)
    approx(hit.racket_approach(s, lead_speed=0.0, sigma_p=0.25, sigma_r=2.0),
           torch.exp(-(3.0 * s.target.time_to_hit) ** 2 / 0.25))
    # the aim follows n*: a target normal along +x moves the aim along -x
    s.target.quat_w[:] = quat_from_z_axis(torch.tensor([1.0, 0.0, 0.0]))
    s.racket.quat_w[:] = s.target.quat_w
    s.racket.pos_w[:] = 0.0
    s.racket.pos_w[:, 0] = -3.0 * s.target.time_to_hit
    approx(hit.racket_approach(s, lead_speed=3.0), 1.0)


def test_hit_stance_pays_for_the_target_at_the_offset_in_the_pelvis_frame():
    s = MdpState.zeros(5)
    s.target.targets_left[:] = torch.tensor([1, 1, 1, 1, 0])
    s.target.time_to_hit[:] = torch.tensor([0.3, 0.3, 0.3, 0.9, 0.3])
    # target 0.15 m behind the pelvis (x) and 0.1 m left of it, pelvis facing the net (yaw 0)
    s.target.pos_w[:, 0] = -0.15
    s.target.pos_w[:, 1] = 0.1
    s.target.pos_w[:, 2] = 1.6  # height plays no part
    kw = {"offset": (-0.15, 0.1), "sigma": 0.2, "window_before": 0.6}
    # at the offset inside the window: 1; outside the window or with no target pending: 0
    approx(hit.hit_stance(s, **kw), [1.0, 1.0, 1.0, 0.0, 0.0])
    # 0.2 m off the offset: e^-1 (Gaussian in the distance, sigma in m)
    s.robot.base_pos_w[1, 0] = -0.2  # pelvis 0.2 m further back: the target is 0.05 m ahead
    approx(hit.hit_stance(s, **kw)[1], math.exp(-1.0))
    # the offset is read in the pelvis' yaw frame: a pelvis turned by +90 deg (facing +y) has
    # the target at offset (x, y) = (-0.15, 0.1) when it sits at world (-0.1, -0.15)
    s.robot.base_yaw[2] = math.pi / 2
    s.target.pos_w[2, 0], s.target.pos_w[2, 1] = -0.1, -0.15
    approx(hit.hit_stance(s, **kw)[2], 1.0)
    s.robot.base_yaw[2] = 0.0
    assert hit.hit_stance(s, **kw)[2] < 0.5  # not with the pelvis facing the net


def test_hit_stance_window_can_end_before_the_instant():
    s = MdpState.zeros(4)
    s.target.targets_left[:] = 1
    s.target.time_to_hit[:] = torch.tensor([1.4, 0.5, 0.39, 0.02])
    s.target.pos_w[:, 0] = -0.15  # at the default offset: 1 wherever the window is open
    # the default (window_end 0) pays up to the instant, as before
    approx(hit.hit_stance(s, window_before=1.5), [1.0, 1.0, 1.0, 1.0])
    # window_end 0.4: paid while 0.4 < time_to_hit <= 1.5, not in the backswing and strike
    approx(hit.hit_stance(s, window_before=1.5, window_end=0.4), [1.0, 1.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="window_end"):
        hit.hit_stance(s, window_before=0.5, window_end=0.5)


def test_hit_speed_pays_speed_along_the_normal_scaled_by_precision():
    s = MdpState.zeros(4)
    s.target.hit_now[:] = torch.tensor([True, True, True, False])
    s.racket.lin_vel_w[:, 2] = torch.tensor([2.75, 1e3, -3.0, 5.0])  # n* is world +z
    r = hit.hit_speed(s, speed_goal=5.5, sigma_p=0.01, sigma_r=0.5)
    approx(r, [0.5, 1.0, 0.0, 0.0])  # linear to the goal, capped at 1; against n* and off-instant: 0
    s.racket.pos_w[0, 0] = 0.1  # 0.1 m off: the speed is paid at exp(-0.01 / 0.01)
    s.racket.quat_w[1] = rot_x(0.25)  # 0.25 rad off: exp(-0.25 / 0.5)
    r = hit.hit_speed(s, speed_goal=5.5, sigma_p=0.01, sigma_r=0.5)
    approx(r, [0.5 * math.exp(-1.0), math.exp(-0.5), 0.0, 0.0])


def test_hit_speed_rises_with_speed_and_falls_with_error():
    s = MdpState.zeros(8)
    s.target.hit_now[:] = True
    s.racket.lin_vel_w[:, 2] = torch.linspace(0.5, 5.0, 8)
    r = hit.hit_speed(s)
    assert torch.all(r[1:] > r[:-1])
    s.racket.lin_vel_w[:, 2] = 4.0
    s.racket.pos_w[:, 1] = torch.linspace(0.0, 0.3, 8)
    r = hit.hit_speed(s)
    assert torch.all(r[1:] < r[:-1]) and torch.all(r > 0)


def test_hit_speed_rejects_a_non_positive_goal():
    with pytest.raises(ValueError, match="speed_goal"):
        hit.hit_speed(MdpState.zeros(1), speed_goal=0.0)
