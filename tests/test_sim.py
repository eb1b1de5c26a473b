"""The simulator layer on Warp's CPU device: stepping, masked reset, views, bad input."""

from __future__ import annotations

import pytest
import torch

from badminton_rl.cfgutil import ConfigError, from_mapping
from badminton_rl.sim.simulator import BatchedSim, SimConfig

TWO_LINK = "tests/assets/two_link.xml"


@pytest.fixture(scope="module")
def sim() -> BatchedSim:
    return BatchedSim(SimConfig(scene=TWO_LINK, nworld=4, nconmax=8, njmax=32))


def test_views_are_zero_copy_and_step_moves_state(sim):
    sim.reset(torch.ones(4, dtype=torch.bool))
    q0 = sim.qpos.clone()
    sim.ctrl[:, 0] = torch.tensor([0.0, 0.5, -0.5, 0.9])
    for _ in range(10):
        sim.step()
    # hinge follows its PD target, differently per world
    assert not torch.allclose(sim.qpos[:, 7], q0[:, 7])
    assert sim.qpos[1, 7] > sim.qpos[0, 7] > sim.qpos[2, 7]
    # sensors refreshed: tip position agrees with the forward-kinematics site position
    tip = sim.site_xpos[:, sim.site_id("tip")]
    assert torch.allclose(sim.sensor("tip_pos"), tip, atol=1e-5)
    assert abs(sim.time[0].item() - 10 * sim.cfg.control_dt) < 1e-6


def test_masked_reset_resets_only_masked_worlds(sim):
    sim.ctrl[:, 0] = 0.8
    for _ in range(5):
        sim.step()
    before = sim.qpos.clone()
    mask = torch.tensor([False, True, False, True])
    sim.reset(mask)
    assert torch.allclose(sim.qpos[mask], sim.home_qpos.expand(2, -1))
    assert torch.allclose(sim.qpos[~mask], before[~mask])
    assert torch.all(sim.qvel[mask] == 0)
    assert torch.allclose(sim.ctrl[mask], sim.home_ctrl.expand(2, -1))
    assert sim.time[1].item() == 0.0 and sim.time[0].item() > 0.0


def test_reset_to_given_qpos(sim):
    q = sim.home_qpos.expand(4, -1).clone()
    q[:, 0] = torch.arange(4.0)
    sim.reset(torch.ones(4, dtype=torch.bool), qpos=q)
    assert torch.allclose(sim.qpos[:, 0], torch.arange(4.0))
    # derived quantities refreshed at once
    assert torch.allclose(sim.xpos[:, sim.body_id("base"), 0], torch.arange(4.0), atol=1e-6)


def test_invalid_world_detected(sim):
    sim.reset(torch.ones(4, dtype=torch.bool))
    assert not sim.invalid_worlds().any()
    sim.qvel[2, 0] = float("nan")
    bad = sim.invalid_worlds()
    assert bad.tolist() == [False, False, True, False]
    sim.reset(bad)
    assert not sim.invalid_worlds().any()


def test_solver_caps_are_not_invalid_but_buffer_overflows_are(sim):
    """The solver's and the line search's iteration caps leave a valid state (the best iterate
    is applied); a constraint-buffer overflow does not."""
    import mujoco_warp as mjw

    flags = mjw._src.types.OverflowType
    sim.reset(torch.ones(4, dtype=torch.bool))
    sim.overflow.copy_(torch.tensor([int(flags.ITERATIONS), int(flags.LS_ITERATIONS),
                                     int(flags.NEFC), int(flags.LS_ITERATIONS | flags.NEFC)],
                                    dtype=sim.overflow.dtype))
    assert sim.invalid_worlds().tolist() == [False, False, True, True]
    rep = sim.overflow_report()
    assert rep["ITERATIONS"] == 1 and rep["LS_ITERATIONS"] == 2 and rep["NEFC"] == 2
    assert sum(rep.values()) == 5
    sim.overflow.zero_()


def test_run_qacc_smooth_false_gives_the_same_robot_physics():
    """``sim.run_qacc_smooth=false`` (an issue-8 candidate: MuJoCo-Warp skips qacc_smooth and the
    factorisation of M) takes effect, and on our robot under random PD targets the states agree
    with the default's over 10 control steps (on Warp's CPU device they are bit-identical: Newton
    starts from the warm start either way)."""
    import warp as wp

    traj = {}
    for flag in (True, False):
        sim = BatchedSim(SimConfig(nworld=2, run_qacc_smooth=flag))
        sim.reset(torch.ones(2, dtype=torch.bool))
        smooth = wp.to_torch(sim.d.qacc_smooth)
        smooth.fill_(float("inf"))
        g = torch.Generator().manual_seed(0)
        states = []
        for _ in range(10):
            sim.ctrl.copy_(sim.home_ctrl + 0.2 * torch.randn(sim.ctrl.shape, generator=g))
            sim.step()
            states.append(torch.cat([sim.qpos, sim.qvel], -1).clone())
        assert bool(torch.isfinite(smooth).all()) == flag  # computed only by the default
        traj[flag] = torch.stack(states)
    torch.testing.assert_close(traj[False], traj[True], rtol=0, atol=1e-6)
    assert (traj[True][-1] - traj[True][0]).abs().max() > 1e-2  # the robot did move


def test_per_world_model_fields():
    sim = BatchedSim(SimConfig(scene=TWO_LINK, nworld=3, nconmax=8, njmax=32,
                               randomize_fields=["geom_friction", "dof_frictionloss"]))
    fr = sim.model_field("geom_friction")
    assert fr.shape[0] == 3
    fr[1, :, 0] = 0.2
    assert fr[0, 0, 0].item() != pytest.approx(0.2)


@pytest.mark.parametrize("bad, msg", [
    ({"nworld": 0}, "nworld"),
    ({"nworld": -3}, "nworld"),
    ({"decimation": 0}, "decimation"),
    ({"device": "tpu"}, "device"),
    ({"randomize_fields": ["geom_color"]}, "randomize_fields"),
])
def test_bad_config_fails_clearly(bad, msg):
    with pytest.raises(ConfigError, match=msg):
        from_mapping(SimConfig, bad, "sim")


def test_unknown_key_lists_valid_keys():
    with pytest.raises(ConfigError, match="unknown key.*nworlds.*valid keys.*nworld"):
        from_mapping(SimConfig, {"nworlds": 4}, "sim")


def test_missing_mjcf_fails_clearly(tmp_path):
    with pytest.raises(FileNotFoundError, match="not found"):
        BatchedSim(SimConfig(scene=str(tmp_path / "nope.xml"), nworld=1))


def test_broken_mjcf_fails_clearly(tmp_path):
    p = tmp_path / "broken.xml"
    p.write_text("<mujoco><worldbody><body><geom type='sphere'/></body>")
    with pytest.raises(ValueError, match="does not compile"):
        BatchedSim(SimConfig(scene=str(p), nworld=1))


def test_missing_keyframe_fails_clearly():
    with pytest.raises(ValueError, match="keyframe"):
        BatchedSim(SimConfig(scene=TWO_LINK, nworld=1, keyframe="ready"))


def test_robot_stands_2s_on_warp_cpu():
    """Issue 2 acceptance: PD targets at `home`, 2 s of simulated time, base height within 5 cm."""
    from badminton_rl.demo import stance

    res = stance(nworld=2, seconds=2.0)
    assert res["max_height_drift_m"] < 0.05
    assert res["invalid_worlds"] == 0
    assert abs(res["base_height_start_m"] - 0.68) < 0.02
