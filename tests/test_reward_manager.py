"""RewardManager validation, dt scaling, episode sums; SigmaCurriculum schedules and resume."""

import math

import pytest
import torch

from badminton_rl.cfgutil import ConfigError
from badminton_rl.mdp.state import MdpState
from badminton_rl.rewards import RewardManager, SigmaCurriculum, registered_terms
from badminton_rl.rewards.registry import reward_term

DT = 0.02


def manager(cfg, n=3):
    return RewardManager(cfg, n, "cpu", DT)


# -- validation ----------------------------------------------------------------------------------

def test_unknown_term_lists_valid_names():
    with pytest.raises(ConfigError, match="unknown term.*'feet_hieght'") as e:
        manager({"feet_hieght": {"weight": 1.0}})
    for name in registered_terms():
        assert name in str(e.value)


def test_missing_weight_names_the_term():
    with pytest.raises(ConfigError, match=r"rewards\.dof_vel: missing 'weight'"):
        manager({"dof_vel": {"params": {}}})


def test_unknown_param_lists_valid_params():
    with pytest.raises(ConfigError, match=r"unknown parameter.*'sigma'.*"
                                          r"\['offset', 'std'\]"):
        manager({"base_height": {"weight": 5.0, "params": {"sigma": 1.0}}})


def test_bad_entry_key_and_weight_type():
    with pytest.raises(ConfigError, match=r"unknown key.*'wieght'.*\['weight', 'params'\]"):
        manager({"dof_vel": {"wieght": -1.0}})
    with pytest.raises(ConfigError, match="finite number"):
        manager({"dof_vel": {"weight": "-1"}})


def test_null_weight_or_entry_drops_the_term():
    m = manager({"dof_vel": {"weight": None}, "dof_acc": None, "energy": {"weight": -0.01}})
    assert m.term_names == ["energy"]
    assert set(m.last_terms) == {"energy"}


def test_sign_typo_warns():
    with pytest.warns(UserWarning, match="cost term with weight 0.8"):
        manager({"action_rate": {"weight": 0.8}})


def test_defaults_filled_and_set_params_checked():
    m = manager({"swing": {"weight": 4000.0, "params": {"sigma_p": 1.0}}})
    assert m.params["swing"] == {"sigma_p": 1.0, "sigma_r": 8.0, "sigma_v": 3.0}
    m.set_params("swing", sigma_p=0.5, sigma_r=2.0)
    assert m.params["swing"] == {"sigma_p": 0.5, "sigma_r": 2.0, "sigma_v": 3.0}
    with pytest.raises(ConfigError, match="valid parameters are"):
        m.set_params("swing", sigma_q=1.0)
    with pytest.raises(ConfigError, match="not active"):
        m.set_params("hold", min_time_to_hit=1.0)


def test_registry_rejects_bad_signatures():
    with pytest.raises(TypeError, match="keyword-only"):
        @reward_term(kind="cost", name="_bad_term")
        def _bad(s, sigma: float = 1.0):
            return s
    with pytest.raises(ValueError, match="registered twice"):
        @reward_term(kind="cost", name="dof_vel")
        def _dup(s):
            return s


# -- computation ---------------------------------------------------------------------------------

def test_dt_scaling_applied_once():
    s = MdpState.zeros(3)
    s.robot.joint_vel[:, 0] = torch.tensor([1.0, 2.0, 0.0])  # dof_vel = 1, 4, 0
    s.robot.base_yaw[:] = 0.0  # face_the_net = 1
    m = manager({"dof_vel": {"weight": -2.0}, "face_the_net": {"weight": 8.0}})
    total = m.compute(s)
    torch.testing.assert_close(m.last_terms["dof_vel"], torch.tensor([-0.04, -0.16, 0.0]))
    torch.testing.assert_close(m.last_terms["face_the_net"], torch.full((3,), 0.16))
    torch.testing.assert_close(total, torch.tensor([0.12, 0.0, 0.16]))
    assert m.weights == {"dof_vel": -2.0, "face_the_net": 8.0}
    assert m.scaled_weights == pytest.approx({"dof_vel": -0.04, "face_the_net": 0.16})


def test_episode_sums_and_reset():
    s = MdpState.zeros(3)
    s.robot.joint_vel[:, 0] = torch.tensor([1.0, 2.0, 3.0])
    m = manager({"dof_vel": {"weight": -1.0}, "face_the_net": {"weight": 1.0}})
    for _ in range(5):
        m.compute(s)
    out = m.reset(torch.tensor([0, 2]))
    assert set(out) == {"Episode_Reward/dof_vel", "Episode_Reward/face_the_net"}
    # plain mean episode sum over the reset worlds: 5 steps * dt * term
    assert out["Episode_Reward/dof_vel"].item() == pytest.approx(-5 * DT * (1 + 9) / 2)
    assert out["Episode_Reward/face_the_net"].item() == pytest.approx(5 * DT)
    m.compute(s)
    out = m.reset()  # worlds 0, 2 restarted, world 1 kept its 6 steps
    assert out["Episode_Reward/dof_vel"].item() == pytest.approx(-DT * (1 + 6 * 4 + 9) / 3)
    assert m.reset([]) == {}
    assert m.reset()["Episode_Reward/face_the_net"].item() == 0.0


def test_reset_with_a_mask_and_the_sums_buffer():
    s = MdpState.zeros(3)
    s.robot.joint_vel[:, 0] = torch.tensor([1.0, 2.0, 3.0])
    m = manager({"dof_vel": {"weight": -1.0}, "face_the_net": {"weight": 1.0}})
    m.compute(s)
    m.compute(s)
    assert m.episode_sums.shape == (3, 2)  # columns in term_names order
    torch.testing.assert_close(m.episode_sums[:, 0], -2 * DT * torch.tensor([1.0, 4.0, 9.0]))
    out = m.reset(torch.tensor([False, True, True]))  # the env's done mask
    assert out["Episode_Reward/dof_vel"].item() == pytest.approx(-2 * DT * (4 + 9) / 2)
    torch.testing.assert_close(m.episode_sums[1:], torch.zeros(2, 2))
    assert m.episode_sums[0, 1].item() == pytest.approx(2 * DT)  # world 0 keeps its episode
    nothing = m.reset(torch.zeros(3, dtype=torch.bool))
    assert nothing["Episode_Reward/face_the_net"].item() == 0.0
    assert m.episode_sums[0, 1].item() == pytest.approx(2 * DT)


def test_compute_checks_worlds_and_dt():
    m = manager({"dof_vel": {"weight": -1.0}}, n=3)
    with pytest.raises(ValueError, match="built for 3 worlds"):
        m.compute(MdpState.zeros(2))
    sim_dt = RewardManager({"dof_vel": {"weight": -1.0}}, 3, "cpu", 0.002)  # physics dt by mistake
    with pytest.raises(ValueError, match="control_dt is 0.02"):
        sim_dt.compute(MdpState.zeros(3))


# -- sigma curriculum ----------------------------------------------------------------------------

def test_iteration_schedule_geometric_and_linear():
    c = SigmaCurriculum({"mode": "iteration", "schedule": "geometric", "start": 100, "end": 300})
    assert c.update(1000) == {"sigma_p": 2.0, "sigma_r": 8.0}  # stage starts at iteration 1000
    assert c.update(1100) == {"sigma_p": 2.0, "sigma_r": 8.0}
    mid = c.update(1200)
    assert mid["sigma_p"] == pytest.approx(math.sqrt(2.0 * 0.1))
    assert mid["sigma_r"] == pytest.approx(math.sqrt(8.0))
    assert c.update(5000) == pytest.approx({"sigma_p": 0.1, "sigma_r": 1.0})
    lin = SigmaCurriculum({"schedule": "linear", "start": 0, "end": 100})
    lin.update(0)
    assert lin.update(50) == pytest.approx({"sigma_p": 1.05, "sigma_r": 4.5})


def test_success_mode_steps_with_threshold_and_patience():
    c = SigmaCurriculum({"mode": "success", "schedule": "linear", "threshold": 0.5,
                         "num_levels": 2, "patience": 10})
    assert c.update(0, 0.9) == {"sigma_p": 2.0, "sigma_r": 8.0}  # patience not yet met
    assert c.update(5, 0.9)["sigma_p"] == 2.0
    assert c.update(10, 0.4)["sigma_p"] == 2.0  # below threshold
    assert c.update(10, None)["sigma_p"] == 2.0
    assert c.update(10, 0.6) == pytest.approx({"sigma_p": 1.05, "sigma_r": 4.5})
    assert c.update(15, 0.9)["sigma_p"] == pytest.approx(1.05)  # patience again
    assert c.update(20, 0.9) == pytest.approx({"sigma_p": 0.1, "sigma_r": 1.0})
    assert c.update(40, 1.0) == pytest.approx({"sigma_p": 0.1, "sigma_r": 1.0})  # stays tight


def test_state_dict_round_trip_continues_schedule():
    cfg = {"start": 0, "end": 100}
    a = SigmaCurriculum(cfg)
    a.update(500)
    a.update(550)
    b = SigmaCurriculum(cfg)
    b.load_state_dict(a.state_dict())
    assert b.update(575) == a.update(575)  # resumes relative to the stage start (500)
    assert b.progress == pytest.approx(0.75)
    s = SigmaCurriculum({"mode": "success"})
    with pytest.raises(ConfigError, match="mode 'iteration'"):
        s.load_state_dict(a.state_dict())


def test_curriculum_config_errors_and_manager_hand_off():
    with pytest.raises(ConfigError, match="valid keys"):
        SigmaCurriculum({"sigmap": [2.0, 0.1]})
    with pytest.raises(ConfigError, match="valid modes"):
        SigmaCurriculum({"mode": "reward"})
    m = manager({"swing": {"weight": 4000.0}})
    c = SigmaCurriculum({"start": 0, "end": 10})
    c.update(0)
    m.set_params(c.term, **c.update(10))
    assert m.params["swing"]["sigma_p"] == pytest.approx(0.1)


def test_error_mode_follows_the_measured_hit_errors():
    # geometric, 4 levels: sigma_p 2.0, 0.946, 0.447, 0.211, 0.1; sigma_r 8, 4.76, 2.83, 1.68, 1
    c = SigmaCurriculum({"mode": "error", "num_levels": 4, "patience": 10, "error_ratio": 0.5})
    assert c.update(100, pos_err=1.5, ori_err=1.0)["sigma_p"] == 2.0  # 1.5^2 > 0.5 * 2.0
    assert c.level == 0
    assert c.update(105, pos_err=0.5, ori_err=0.5)["sigma_p"] == 2.0  # patience not yet met
    # 0.5^2 = 0.25 <= 0.5 * sigma_p for sigma_p >= 0.5: target level 1 (0.946), not 2 (0.447)
    assert c.update(110, pos_err=0.5, ori_err=0.5)["sigma_p"] == pytest.approx(2.0 * 0.05 ** 0.25)
    assert c.update(120, pos_err=0.5, ori_err=0.5)["sigma_p"] == pytest.approx(2.0 * 0.05 ** 0.25)
    # small errors: one level per patience up to the tight end, and no further
    for it in (130, 140, 150, 160):
        c.update(it, pos_err=0.05, ori_err=0.1)
    assert c.level == 4 and c.sigmas() == pytest.approx({"sigma_p": 0.1, "sigma_r": 1.0})
    # the orientation error alone holds it back, and worse errors loosen it again, one step
    c.update(170, pos_err=0.05, ori_err=1.2)  # 1.2 <= 0.5 * sigma_r needs sigma_r >= 2.4
    assert c.level == 3
    c.update(175, pos_err=0.05, ori_err=1.2)
    assert c.level == 3  # patience
    c.update(180, pos_err=0.05, ori_err=1.2)
    assert c.level == 2
    c.update(190, pos_err=None, ori_err=None)
    assert c.level == 2  # nothing measured: unchanged


def test_error_mode_resumes_at_the_same_sigmas_on_an_extended_schedule():
    """10 levels to the paper's tight end, then 18 levels with the same per-level ratio: the
    resumed curriculum starts at the sigmas it had, and can tighten past the old end."""
    a = SigmaCurriculum({"mode": "error", "num_levels": 10, "patience": 0})
    for it in range(12):
        a.update(it, pos_err=0.01, ori_err=0.01)
    assert a.level == 10 and a.sigmas() == pytest.approx({"sigma_p": 0.1, "sigma_r": 1.0})
    ext = {"mode": "error", "num_levels": 18, "patience": 0,
           "sigma_p": [2.0, 2.0 * 0.05 ** 1.8], "sigma_r": [8.0, 8.0 * 0.125 ** 1.8]}
    b = SigmaCurriculum(ext)
    b.load_state_dict(a.state_dict())
    assert b.level == 10 and b.sigmas() == pytest.approx({"sigma_p": 0.1, "sigma_r": 1.0})
    assert b.update(20, pos_err=0.01, ori_err=0.01)["sigma_p"] == pytest.approx(0.1 * 0.05 ** 0.1)
    # a saved level beyond a shorter schedule's end is clamped to its tight end
    c = SigmaCurriculum({"mode": "error", "num_levels": 4})
    c.load_state_dict(a.state_dict())
    assert c.level == 4 and c.sigmas() == pytest.approx({"sigma_p": 0.1, "sigma_r": 1.0})


def test_error_mode_resumes_from_an_iteration_mode_checkpoint():
    a = SigmaCurriculum({"start": 0, "end": 100})
    a.update(0)
    a.update(75)
    b = SigmaCurriculum({"mode": "error", "num_levels": 4, "patience": 50})
    b.load_state_dict(a.state_dict())
    assert b.level == 3 and b.progress == pytest.approx(0.75)
    b.update(76, pos_err=None, ori_err=None)
    assert b.level == 3  # nothing measured yet
    # the first measurement moves it straight to the level the errors call for (0.8 m: level 0)
    assert b.update(77, pos_err=0.8, ori_err=1.0) == {"sigma_p": 2.0, "sigma_r": 8.0}
    assert b.level == 0
    b.update(78, pos_err=0.05, ori_err=0.1)
    assert b.level == 0  # from then on one step per patience
    b.update(127, pos_err=0.05, ori_err=0.1)
    assert b.level == 1
