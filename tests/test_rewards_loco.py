"""r_loco terms on hand-made states: sign and range, a known value, the zero point."""

import math

import pytest
import torch

from badminton_rl.math3d import quat_from_yaw
from badminton_rl.mdp.state import MdpState
from badminton_rl.rewards import get_term, loco


def state(n: int = 3) -> MdpState:
    return MdpState.zeros(n)


def approx(value: torch.Tensor, expected) -> None:
    torch.testing.assert_close(value, torch.as_tensor(expected, dtype=value.dtype).expand_as(value),
                               atol=1e-5, rtol=1e-5)


def axis_angle_quat(axis: tuple[float, float, float], angle: float) -> torch.Tensor:
    a = torch.tensor(axis, dtype=torch.float32)
    a = a / a.norm()
    return torch.cat((torch.tensor([math.cos(angle / 2)]), a * math.sin(angle / 2)))


def test_kinds_match_table_v_signs():
    rewards = {"base_height", "feet_orientation", "feet_height", "feet_distance",
               "sym_contact_forces", "face_the_net", "target_approach"}
    for name in loco.__all__:
        assert get_term(name).kind == ("reward" if name in rewards else "cost"), name
        assert get_term(name).group == "loco"


def test_base_height():
    s = state()
    approx(loco.base_height(s), 1.0)  # zero point: nominal height
    s.robot.base_pos_w[:, 2] = torch.tensor([0.72 - 0.1, 0.72 + 0.2, 0.0])
    r = loco.base_height(s, std=0.1)
    approx(r, [math.exp(-1.0), math.exp(-4.0), math.exp(-0.72**2 / 0.01)])
    approx(loco.base_height(s, offset=-0.1)[0], 1.0)


def test_base_ang_vel_xy():
    s = state()
    approx(loco.base_ang_vel_xy(s), 0.0)
    s.robot.base_ang_vel_b[:] = torch.tensor([1.0, 2.0, 5.0])  # yaw rate is free
    approx(loco.base_ang_vel_xy(s), 5.0)


def test_base_orientation():
    s = state()
    approx(loco.base_orientation(s), 0.0)
    tilt = 0.3
    s.robot.projected_gravity_b[:] = torch.tensor([math.sin(tilt), 0.0, -math.cos(tilt)])
    approx(loco.base_orientation(s), math.sin(tilt) ** 2)


def test_contact_no_vel():
    s = state()
    s.feet.lin_vel_w[:, 0] = torch.tensor([1.0, 0.0, -2.0])  # left foot sliding/landing
    s.feet.lin_vel_w[:, 1] = torch.tensor([3.0, 0.0, 0.0])
    s.feet.contact[:, 1] = False  # right foot in the air: free to move
    approx(loco.contact_no_vel(s), 5.0)
    s.feet.lin_vel_w.zero_()
    approx(loco.contact_no_vel(s), 0.0)


def test_feet_orientation():
    s = state()
    approx(loco.feet_orientation(s), 1.0)
    s.feet.quat_w[:, 0] = axis_angle_quat((1, 0, 0), 0.2)  # left sole rolled 0.2 rad
    r = loco.feet_orientation(s, std=0.2)
    approx(r, 0.5 * (1.0 + math.exp(-(math.sin(0.2) / 0.2) ** 2)))
    s.feet.quat_w[:, 1] = quat_from_yaw(torch.tensor(1.0))  # yaw does not count
    approx(loco.feet_orientation(s, std=0.2), r)
    assert torch.all((r > 0) & (r <= 1))


def test_feet_no_fly():
    s = state()
    approx(loco.feet_no_fly(s), 0.0)  # both feet down
    s.feet.contact[:] = False
    s.feet.air_time[:] = torch.tensor([[0.3, 0.05], [0.3, 0.2], [0.1, 0.1]])
    approx(loco.feet_no_fly(s, grace=0.1), [0.0, 1.0, 1.0])
    s.feet.contact[:, 0] = True
    approx(loco.feet_no_fly(s, grace=0.0), 0.0)


def test_feet_height():
    s = state()
    approx(loco.feet_height(s), 0.0)  # double support
    s.feet.contact[:, 1] = False
    s.feet.swing_peak_height[:, 1] = torch.tensor([0.08, 0.05, 0.14])
    s.feet.swing_peak_height[:, 0] = 0.5  # stance foot's last swing does not count
    approx(loco.feet_height(s, target=0.08, std=0.03), [1.0, math.exp(-1.0), math.exp(-4.0)])
    s.feet.contact[:] = False  # double flight earns nothing
    approx(loco.feet_height(s), 0.0)


def test_feet_distance():
    s = state()
    s.feet.pos_w[:, 0, 1] = 0.2
    s.feet.pos_w[:, 1, 1] = torch.tensor([-0.2, -0.05, -0.6])  # d = 0.4, 0.25, 0.8
    r = loco.feet_distance(s, min_dist=0.3, max_dist=0.6, scale=100.0)
    approx(r, [1.0, 0.5 * (math.exp(-5.0) + 1.0), 0.5 * (1.0 + math.exp(-20.0))])
    s.feet.pos_w.zero_()  # crossed onto one spot: the min-distance half is lost
    approx(loco.feet_distance(s, min_dist=0.2), 0.5 + 0.5 * math.exp(-20.0))


def test_air_land_time():
    s = state()
    approx(loco.air_land_time(s), 0.0)
    s.feet.contact[:, 0] = False
    s.feet.air_time[:, 0] = torch.tensor([0.3, 0.7, 0.5])  # within, 0.2 s over, at threshold
    approx(loco.air_land_time(s, max_air_time=0.5), [0.0, 0.2, 0.0])
    s.feet.air_time.zero_()
    s.feet.first_contact[:, 1] = True  # right foot touches down after a too short stance
    s.feet.last_contact_time[:, 1] = torch.tensor([0.04, 0.1, 0.3])
    approx(loco.air_land_time(s, min_land_time=0.1), [0.06, 0.0, 0.0])
    s.feet.first_contact[:] = False  # only charged at the touchdown
    approx(loco.air_land_time(s), 0.0)


def test_sym_contact_forces():
    s = state()
    s.feet.contact_force[:] = torch.tensor([[150.0, 150.0], [225.0, 75.0], [300.0, 0.0]])
    approx(loco.sym_contact_forces(s, std=0.5), [1.0, math.exp(-1.0), math.exp(-4.0)])
    s.feet.contact[:, 0] = False
    approx(loco.sym_contact_forces(s), 0.0)  # single support


def test_sym_step():
    s = state()
    approx(loco.sym_step(s), 0.0)
    s.feet.last_air_time[:] = torch.tensor([0.3, 0.4])
    s.feet.last_contact_time[:] = torch.tensor([0.5, 0.2])
    approx(loco.sym_step(s), 0.4)


def test_face_the_net():
    s = state()
    approx(loco.face_the_net(s), 1.0)
    s.robot.base_yaw[:] = torch.tensor([0.5, -0.5, 2 * math.pi])  # wraps
    approx(loco.face_the_net(s, std=0.5), [math.exp(-1.0), math.exp(-1.0), 1.0])
    s.robot.base_yaw[:] = math.pi
    assert torch.all(loco.face_the_net(s) < 1e-10)


def test_target_approach():
    s = state()
    s.robot.base_pos_w[:, :2] = torch.tensor([1.0, 1.0])
    s.target.pos_w[:] = torch.tensor([[1.2, 1.0, 1.5], [2.0, 1.0, 0.0], [1.0, -1.0, 0.0]])
    r = loco.target_approach(s)  # paper: exp(-4 max(d - 0.3, 0)); the height is ignored
    approx(r, [1.0, math.exp(-4 * 0.7), math.exp(-4 * 1.7)])
    assert torch.all((r > 0) & (r <= 1))


@pytest.mark.parametrize("name", loco.__all__)
def test_pure_and_shaped(name):
    s = state(4)
    s.feet.contact[1:, 0] = False
    s.feet.air_time[1:, 0] = 0.7
    before = {k: v.clone() for k, v in vars(s.feet).items()}
    out = get_term(name)(s)
    assert out.shape == (4,) and torch.isfinite(out).all()
    if get_term(name).kind == "cost":
        assert torch.all(out >= 0)
    for k, v in vars(s.feet).items():
        assert torch.equal(v, before[k]), f"{name} mutated feet.{k}"
