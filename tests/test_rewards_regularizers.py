"""r_global terms on hand-made states: sign and range, a known value, the zero point."""

import math

import pytest
import torch

from badminton_rl.mdp.state import MdpState
from badminton_rl.rewards import get_term
from badminton_rl.rewards import regularizers as reg


def approx(value: torch.Tensor, expected) -> None:
    torch.testing.assert_close(value, torch.as_tensor(expected, dtype=value.dtype).expand_as(value),
                               atol=1e-5, rtol=1e-5)


def test_kinds():
    for name in reg.__all__:
        assert get_term(name).kind == ("reward" if name == "momentum_positive" else "cost"), name
        assert get_term(name).group == "global"


def test_action_rate():
    s = MdpState.zeros(2)
    approx(reg.action_rate(s), 0.0)
    s.robot.actions[:, :2] = torch.tensor([1.0, 2.0])
    s.robot.prev_actions[:, 0] = 0.5
    approx(reg.action_rate(s), 0.25 + 4.0)


def test_dof_pos_limit():
    s = MdpState.zeros(3)  # limits +-1.5 rad, soft 0.9 -> +-1.35
    approx(reg.dof_pos_limit(s), 0.0)
    s.robot.joint_pos[:, 0] = torch.tensor([1.4, -1.5, 1.3])
    s.robot.joint_pos[0, 1] = -2.0
    approx(reg.dof_pos_limit(s, soft_ratio=0.9), [0.05 + 0.65, 0.15, 0.0])


def test_dof_vel_limit():
    s = MdpState.zeros(3)  # 15 rad/s limits, soft 0.9 -> 13.5
    s.robot.joint_vel[:, 0] = torch.tensor([14.0, -20.0, 13.0])
    approx(reg.dof_vel_limit(s, soft_ratio=0.9, clip=1.0), [0.5, 1.0, 0.0])  # clipped at 1


def test_dof_torque_limit():
    s = MdpState.zeros(2)  # 96 N*m, soft 0.9 -> 86.4
    s.robot.joint_torque[:, 3] = torch.tensor([-100.0, 80.0])
    approx(reg.dof_torque_limit(s, soft_ratio=0.9), [13.6, 0.0])


def test_dof_acc_uses_control_dt():
    s = MdpState.zeros(2)
    approx(reg.dof_acc(s), 0.0)
    s.robot.joint_vel[:, 0] = 1.0
    s.robot.joint_vel_prev[:, 0] = 0.8  # 0.2 rad/s over 0.02 s = 10 rad/s^2
    approx(reg.dof_acc(s), 100.0)
    s.robot.joint_vel_prev[:, 0] = 1.0
    approx(reg.dof_acc(s), 0.0)  # constant velocity


def test_dof_vel_torque_energy():
    s = MdpState.zeros(2)
    for f in (reg.dof_vel, reg.dof_torque, reg.energy):
        approx(f(s), 0.0)
    s.robot.joint_vel[:, :2] = torch.tensor([2.0, -3.0])
    s.robot.joint_torque[:, :2] = torch.tensor([10.0, 4.0])
    approx(reg.dof_vel(s), 13.0)
    approx(reg.dof_torque(s), 116.0)
    approx(reg.energy(s), 20.0 + 12.0)  # negative work counts too
    s.robot.joint_vel[:, :2] = 0.0
    approx(reg.energy(s), 0.0)  # holding torque at rest costs no energy


def test_momentum_positive():
    s = MdpState.zeros(4)
    s.target.pos_w[:, 0] = torch.tensor([2.0, 2.0, 2.0, 0.2])  # the last is within the deadband
    s.robot.com_lin_vel_w[:] = torch.tensor([[0.5, 0.0, 0.0], [-1.0, 0.0, 0.0],
                                             [0.0, 3.0, 0.0], [1.0, 0.0, 0.0]])
    r = reg.momentum_positive(s, v_scale=0.5, deadband=0.3)
    approx(r, [1.0 - math.exp(-1.0), 0.0, 0.0, 0.0])
    s.robot.com_lin_vel_w[:, 0] = 100.0
    r = reg.momentum_positive(s)
    assert torch.all((r >= 0) & (r <= 1)) and r[0] > 0.99


def test_collision():
    s = MdpState.zeros(3)
    s.robot.collision_force[:] = torch.tensor([0.0, 0.5, 20.0])
    approx(reg.collision(s, threshold=1.0), [0.0, 0.0, 1.0])


@pytest.mark.parametrize("name", reg.__all__)
def test_pure_and_shaped(name):
    s = MdpState.zeros(3)
    s.robot.joint_vel.normal_()
    s.robot.joint_torque.normal_(std=50.0)
    before = s.robot.joint_vel.clone(), s.robot.joint_torque.clone()
    out = get_term(name)(s)
    assert out.shape == (3,) and torch.isfinite(out).all() and torch.all(out >= 0)
    assert torch.equal(before[0], s.robot.joint_vel) and torch.equal(before[1], s.robot.joint_torque)


def test_termination_prices_the_envs_falls():
    s = MdpState.zeros(3)
    approx(reg.termination(s), 0.0)  # no fall in a neutral state
    s.fell = torch.tensor([False, True, False])
    approx(reg.termination(s), [0.0, 1.0, 0.0])
