"""The env step replayed as CUDA graphs equals the eager step (GPU only), and the plan's
pieces are what the eager step runs (CPU)."""

from __future__ import annotations

import pytest
import torch

from badminton_rl.envs.step_graph import StepGraphs

# deterministic spawn: the two envs start from the same state without sharing a generator
DETERMINISTIC = ("env.init.pos_x=[-0.3,-0.3]", "env.init.pos_y=[0.1,0.1]", "env.init.yaw=[0,0]",
                 "env.init.joint_noise=0.0")


def test_plan_kinds_and_bad_kind():
    with pytest.raises(ValueError, match="segment kind"):
        StepGraphs([("python", lambda: None)], stream=None)
    calls = []
    StepGraphs.run_eager([("torch", lambda: calls.append(1)), ("warp", lambda: calls.append(2))])
    assert calls == [1, 2]


def test_cpu_env_never_captures(make_env):
    env = make_env(2, ("stage=s2",))
    assert not env.use_graph
    for _ in range(4):
        obs, *_ = env.step(torch.zeros(2, 21))
    assert env._graphs is None and torch.isfinite(obs["policy"]).all()


def _copy_schedule(src, dst):
    for name in ("idx", "hit_step", "launch_step", "active", "end_step"):
        getattr(dst.schedule, name).copy_(getattr(src.schedule, name))


def _envs(make_env, n, graph_flags, extra=()):
    over = ("stage=s2", *DETERMINISTIC, *extra)
    envs = [make_env(n, (*over, f"env.cuda_graph={str(g).lower()}"), device="cuda")
            for g in graph_flags]
    for e in envs[1:]:
        _copy_schedule(envs[0], e)
    # the first observation was built before the copy: rebuild all from the same state
    for e in envs:
        e._state = e._read_state()
        pol, cri = e._observe(e._state, torch.ones(n, dtype=torch.bool, device="cuda"))
        e._out.update(policy=pol, critic=cri)
        e._obs = e._collect_obs(clone=True)
    return envs


def _pair(make_env, n, extra=()):
    return _envs(make_env, n, (False, True), extra)


def _maxdiff(a, b):
    return max((a[k] - b[k]).abs().max().item() for k in ("policy", "critic"))


@pytest.mark.gpu
def test_graph_step_equals_eager_step(make_env):
    # mujoco_warp on a GPU is not bit-deterministic (contact forces are summed with atomics),
    # and a random-action rollout amplifies that: the first GPU run of this test saw 36 of
    # 106,368 actor inputs (joint velocities) differ by up to 0.024 at step 11. So a second
    # eager env measures the eager-vs-eager spread, and the graph env must stay within it
    # (or within the tolerance where the spread is zero). A stale buffer in a captured segment
    # would show as a difference from step 3 (the capture) on, far above either.
    eager, eager2, graph = _envs(make_env, 64, (False, False, True))
    assert graph.use_graph and not eager.use_graph
    g = torch.Generator(device="cuda").manual_seed(0)
    for t in range(25):
        a = 0.3 * torch.randn(64, 21, device="cuda", generator=g)
        oe, re, de, xe = eager.step(a)
        o2, *_ = eager2.step(a)
        og, rg, dg, xg = graph.step(a)
        spread, diff = _maxdiff(o2, oe), _maxdiff(og, oe)
        assert diff <= max(2e-3, 4.0 * spread), f"step {t}: graph-eager {diff}, eager-eager {spread}"
        if spread == 0.0:
            torch.testing.assert_close(rg, re, atol=1e-4, rtol=1e-3)
            assert torch.equal(dg, de) and torch.equal(xg["time_outs"], xe["time_outs"])
    assert graph._graphs is not None and len(graph._graphs.graphs) == 4
    # outputs are fresh tensors: the next step does not overwrite what the runner stored
    kept = og["policy"].clone()
    graph.step(torch.zeros(64, 21, device="cuda"))
    assert torch.equal(og["policy"], kept)


@pytest.mark.gpu
def test_graph_resets_every_world_every_step(make_env):
    # a fall threshold above the robot: every world terminates and resets at every step
    eager, graph = _pair(make_env, 32, ("env.termination.min_base_height=5.0",))
    a = torch.zeros(32, 21, device="cuda")
    for _ in range(6):
        _, _, de, _ = eager.step(a)
        _, _, dg, _ = graph.step(a)
        assert dg.all() and de.all()
        assert (graph.episode_length_buf == 0).all()
        # spawn is deterministic: the reset physics state is the same in both
        torch.testing.assert_close(graph.sim.qpos, eager.sim.qpos, atol=1e-5, rtol=0)
        assert torch.isfinite(graph.get_observations()["policy"]).all()
    assert graph._graphs is not None
    log = graph.hitlog.flush()
    assert log["Episode/count"] > 0 and log["Episode/falls_per_episode"] == 1.0


# --- graph safety on the CPU: EmulatedGraphs replays recorded ops as a CUDA graph would -------

def test_emulator_catches_a_rebound_buffer_and_a_host_sync():
    from badminton_rl.envs.step_graph import EmulatedGraphs, GraphSafetyError

    class Box:
        def __init__(self):
            self.inplace = torch.zeros(3)
            self.rebound = torch.zeros(3)

        def seg(self):
            self.inplace += 1.0  # graph-safe
            self.rebound = self.rebound + 1.0  # stale in a graph: the input is the first tensor

    b = Box()
    g = EmulatedGraphs([("torch", b.seg)], stream=None)
    g.capture_and_run()
    for _ in range(3):
        g.replay()
    assert b.inplace.tolist() == [4.0] * 3
    assert b.rebound.tolist() == [1.0] * 3  # what a CUDA graph would give, not 4

    x = torch.ones(2)
    with pytest.raises(GraphSafetyError, match="cannot replay"):
        EmulatedGraphs([("torch", lambda: x.sum().item())], stream=None).capture_and_run()
    with pytest.raises(GraphSafetyError):
        EmulatedGraphs([("torch", lambda: x.nonzero())], stream=None).capture_and_run()


def _emulated(env):
    from badminton_rl.envs.step_graph import EmulatedGraphs

    env.use_graph = True
    env._graph_cls = EmulatedGraphs
    return env


@pytest.mark.parametrize("extra,phase", [((), False), (("env.termination.min_base_height=5.0",
                                          "env.schedule.recovery_s=[1.0,2.0]"), False),
                                         ((), True)],
                         ids=["random-actions", "reset-every-step", "random-episode-phase"])
def test_env_step_is_graph_safe_on_cpu(make_env, extra, phase):
    # stage s3: randomisation, pushes and observation noise on, i.e. every random draw of a step;
    # random-episode-phase: the runner's init_at_random_ep_len before the first step
    over = ("stage=s3", "env.domain_rand.push_interval_s=0.1", *extra)
    eager, graph = make_env(3, over), _emulated(make_env(3, over))
    if phase:
        for e in (eager, graph):
            e.randomize_episode_phase()
        assert torch.equal(eager.schedule.active, graph.schedule.active)
        assert (eager.schedule.active > 0).any()  # (the seeded draw moves at least one world)
    g = torch.Generator().manual_seed(0)
    for t in range(30):
        a = 0.5 * torch.randn(3, 21, generator=g)
        oe, re, de, xe = eager.step(a)
        og, rg, dg, xg = graph.step(a)
        for key in ("policy", "critic"):
            torch.testing.assert_close(og[key], oe[key], atol=1e-5, rtol=1e-5,
                                       msg=lambda m, t=t, key=key: f"step {t} {key}: {m}")
        torch.testing.assert_close(rg, re, atol=1e-5, rtol=1e-5)
        assert torch.equal(dg, de) and torch.equal(xg["time_outs"], xe["time_outs"])
        torch.testing.assert_close(graph.sim.qpos, eager.sim.qpos, atol=1e-6, rtol=0)
    assert graph._graphs is not None and len(graph._graphs.graphs) == 4
    le, lg = eager.hitlog.flush(), graph.hitlog.flush()
    assert le.keys() == lg.keys()
    for k in le:
        assert lg[k] == pytest.approx(le[k], rel=1e-5, abs=1e-6), k
