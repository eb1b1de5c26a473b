"""The deploy loop: same observation as the env, end-to-end replay against the simulator."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from badminton_rl.deploy.loop import DeployLoop
from badminton_rl.deploy.sim import MocapConfig, MocapShuttle, SimRobot


@pytest.fixture(scope="module")
def env(make_env):
    return make_env(1, ("stage=s2",))


def test_deploy_observation_equals_env(env):
    meta = env.deploy_metadata()
    reader = SimRobot.of_env(env)
    loop = DeployLoop(lambda o: torch.zeros(1, 21), meta, robot=reader, shuttle=None)
    g = torch.Generator().manual_seed(3)
    obs = env.get_observations()
    for k in range(12):
        st = env.step_state if k else env._state
        target = (st.target.pos_w[0].numpy(), st.target.quat_w[0].numpy(),
                  float(st.target.time_to_hit[0]))
        loop.actions = env.actions.clone()
        mine = loop.observe(loop.state(reader.read(), target))
        assert torch.allclose(mine, obs["policy"], atol=1e-5), f"step {k}"
        obs, _, dones, _ = env.step(0.1 * torch.randn(1, 21, generator=g))
        assert not dones.any()


def test_replay_end_to_end(env, tmp_path):
    from badminton_rl.rl.export import export
    from badminton_rl.rl.runner import BadmintonRunner
    from badminton_rl.train import agent_cfg, compose_config

    cfg = compose_config(["stage=s2", "num_envs=1", "device=cpu"])
    runner = BadmintonRunner(env, agent_cfg(cfg), log_dir=None, device="cpu")
    runner.run_config = {"agent": agent_cfg(cfg)}
    runner.save(str(tmp_path / "random.pt"))
    export(tmp_path / "random.pt", tmp_path / "policy")
    policy = torch.jit.load(str(tmp_path / "policy" / "policy.pt"))
    meta = json.loads((tmp_path / "policy" / "metadata.json").read_text())
    assert meta["graft"] is None  # a trained actor; a graft's record goes with its export:
    ck = torch.load(tmp_path / "random.pt", weights_only=True)
    ck["infos"]["graft"] = {"parts": ["all"], "blend": 0.5}
    torch.save(ck, tmp_path / "soup.pt")
    export(tmp_path / "soup.pt", tmp_path / "soup")
    assert json.loads((tmp_path / "soup" / "metadata.json").read_text())["graft"]["blend"] == 0.5
    weights = torch.load(tmp_path / "soup" / "checkpoint.pt", weights_only=True)
    assert weights["infos"]["graft"]["parts"] == ["all"]

    robot = SimRobot()
    shuttle = MocapShuttle([6.5, -0.3, 1.0], [-18.0, -0.5, 13.0], t_launch=0.1,
                           cfg=MocapConfig(rate_hz=120, latency_s=0.008, drop_prob=0.1))
    loop = DeployLoop(policy, meta, robot=robot, shuttle=shuttle)
    valid = []
    for _ in range(50):
        targets = loop.step()
        lo, hi = np.array(meta["joint_pos_limits"]).T
        assert np.all(targets >= lo - 1e-6) and np.all(targets <= hi + 1e-6)
        valid.append(loop.target is not None)
    assert loop.ekf.active and any(valid)
    pos, quat, t_hit = loop.target
    assert np.isclose(np.linalg.norm(quat), 1.0, atol=1e-5)
    assert 1.5 <= pos[2] <= 1.6 + 1e-6 and t_hit > 0.5
    assert loop.ekf.stats["dropped_frames"] > 0
    assert len(loop.timings) == 50


def test_deploy_refuses_bad_metadata(env):
    meta = env.deploy_metadata()
    meta["actor_layout"] = meta["actor_layout"][:-1]
    with pytest.raises(ValueError, match="layout mismatch"):
        DeployLoop(lambda o: o, meta, robot=SimRobot.of_env(env), shuttle=None)


def test_deploy_holds_time_to_hit_as_the_policy_was_trained(env):
    from badminton_rl.mdp.observations import actor_layout

    meta = env.deploy_metadata()
    assert meta["obs_config"]["time_to_hit_floor"] == -0.5
    names = [n for n, _ in meta["actor_layout"]]
    i = sum(d for _, d in meta["actor_layout"][: names.index("time_to_hit")])
    assert [list(x) for x in actor_layout(env.cfg.obs)] == [list(x) for x in meta["actor_layout"]]
    reader = SimRobot.of_env(env)
    st = env._state
    target = (st.target.pos_w[0].numpy(), st.target.quat_w[0].numpy(), -0.9)
    old = json.loads(json.dumps(meta))
    del old["obs_config"]["time_to_hit_floor"]  # exported before the floor existed
    for m, want in ((meta, -0.5), (old, -0.9)):
        loop = DeployLoop(lambda o: torch.zeros(1, 21), m, robot=reader, shuttle=None)
        obs = loop.observe(loop.state(reader.read(), target))
        assert float(obs[0, i]) == pytest.approx(want)
