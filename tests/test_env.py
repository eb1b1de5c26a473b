"""The badminton task env on Warp's CPU device (4 worlds): shapes, NaNs, resets, bad input."""

from __future__ import annotations

import math

import pytest
import torch

from badminton_rl.envs.badminton import OBS_GROUPS
from badminton_rl.mdp import observations as om


@pytest.fixture(scope="module")
def env(make_env):
    return make_env(4, ("stage=s2",))


def test_obs_groups_and_shapes_target_known(env):
    obs = env.get_observations()
    assert set(obs.keys()) == {g for groups in OBS_GROUPS.values() for g in groups}
    assert obs["policy"].shape == (4, 87 + 25 * 63)
    assert obs["critic"].shape == (4, sum(d for _, d in om.critic_layout()))
    assert sum(d for _, d in om.actor_layout(env.cfg.obs)) == obs["policy"].shape[1]
    # the 87-D current block matches the paper's count
    assert sum(om._TERMS[t][0] for t in om.TARGET_KNOWN) == 87


def test_prediction_free_shapes(make_env):
    env = make_env(2, ("obs=prediction_free", "obs.short_history=3", "obs.long_history=4"))
    obs = env.get_observations()
    assert obs["policy"].shape == (2, 77 + 18 + 7 * 63)
    o, *_ = env.step(torch.zeros(2, 21))
    # the shuttle history block is world positions of the active flight, newest first
    block = o["policy"][:, 77:95].reshape(2, 6, 3)
    hist = env.schedule.shuttle_history(env.episode_length_buf, 6)
    assert torch.allclose(block, hist)


def test_no_nans_over_200_random_steps_and_resets(env):
    g = torch.Generator().manual_seed(0)
    done_any = torch.zeros(4, dtype=torch.bool)
    for _ in range(200):
        a = torch.randn(4, 21, generator=g)
        obs, rew, dones, extras = env.step(a)
        assert torch.isfinite(obs["policy"]).all() and torch.isfinite(obs["critic"]).all()
        assert torch.isfinite(rew).all()
        assert extras["time_outs"].dtype == torch.bool
        done_any |= dones
    assert done_any.any(), "random actions should make some world fall within 4 s"


def test_a_fallen_world_is_reset_alone(env):
    env.step(torch.zeros(4, 21))
    steps_before = env.episode_length_buf.clone()
    env.sim.qpos[2, 2] = 0.2  # world 2's pelvis on the floor: a fall
    _, _, dones, extras = env.step(torch.zeros(4, 21))
    assert dones.tolist() == [False, False, True, False]
    assert not extras["time_outs"][2]
    # S2's cost per fall is paid by the fallen world alone, once, in its last step (the env's
    # fall test feeds the term)
    cost = env.rewards.last_terms["termination"]
    w = env.rewards.scaled_weights["termination"]
    assert w < 0 and cost.tolist() == pytest.approx([0.0, 0.0, w, 0.0])
    assert env.episode_length_buf[2] == 0
    assert torch.equal(env.episode_length_buf[[0, 1, 3]], steps_before[[0, 1, 3]] + 1)
    assert env.sim.qpos[2, 2] > 0.5  # back on its feet


def test_nan_actions_name_the_worlds(env):
    a = torch.zeros(4, 21)
    a[1, 3] = float("nan")
    a[3, 0] = float("inf")
    with pytest.raises(ValueError, match=r"world\(s\) \[1, 3\]"):
        env.step(a)


def test_wrong_action_shape(env):
    with pytest.raises(ValueError, match=r"shape \(4, 21\)"):
        env.step(torch.zeros(4, 20))


def test_randomized_parameters_fresh_and_in_range(make_env):
    env = make_env(4, ("stage=s3",))
    c = env.cfg.domain_rand
    cur = {k: v.clone() for k, v in env.rand.current().items()}
    lo, hi = c.friction_range
    assert ((cur["friction"] >= lo) & (cur["friction"] <= hi)).all()
    lo, hi = c.base_com_range
    assert ((cur["base_com_offset"] >= lo - 1e-6) & (cur["base_com_offset"] <= hi + 1e-6)).all()
    lo, hi = c.joint_friction_range
    assert ((cur["joint_friction"] >= lo) & (cur["joint_friction"] <= hi)).all()
    lo, hi = c.added_inertia_range
    assert ((cur["added_inertia"] >= lo - 1e-6) & (cur["added_inertia"] <= hi + 1e-6)).all()
    # worlds differ from each other
    assert cur["friction"][:, 0].unique().numel() == 4
    mask = torch.tensor([True, False, False, False])
    env._reset(mask)
    new = env.rand.current()
    assert not torch.allclose(new["friction"][0], cur["friction"][0])
    assert torch.equal(new["friction"][1:], cur["friction"][1:])
    assert not torch.allclose(new["joint_friction"][0], cur["joint_friction"][0])


def test_nominal_parameters_when_randomization_off(env):
    assert not env.randomize
    assert env.rand.fields == {} or all(
        torch.equal(v[0], v[1]) for v, _ in env.rand.fields.values())


def test_unknown_obs_variant(make_env):
    with pytest.raises(ValueError, match="unknown observation variant"):
        make_env(2, ("obs.variant=blind",))


def test_unknown_env_key(make_env):
    from badminton_rl.cfgutil import ConfigError

    with pytest.raises(ConfigError, match="unknown key.*termination"):
        make_env(2, ("+env.terminaton.max_tilt=1.0",))


def test_obs_groups_must_exist(env):
    from rsl_rl.utils import resolve_obs_groups

    with pytest.raises(ValueError):
        resolve_obs_groups(env.get_observations(), {"actor": ["proprio"], "critic": ["critic"]},
                           ["actor", "critic"])


def test_dataset_missing_fields(small_dataset_path):
    from badminton_rl.mdp.targets import ScheduleConfig, TargetSchedule
    from badminton_rl.shuttle.dataset import TargetDataset

    ds = TargetDataset.load(small_dataset_path)
    ds.flight_pos = None
    with pytest.raises(ValueError, match="flight_pos"):
        TargetSchedule(ds, 2, 0.02, ScheduleConfig(), "cpu", need_flights=True)


def test_dataset_file_of_other_settings_is_refused(small_dataset_path):
    from badminton_rl.envs.config import DatasetConfig
    from badminton_rl.envs.datasets import load_or_generate

    ok = load_or_generate(DatasetConfig(path=str(small_dataset_path), n_raw=100_000, seed=0))
    assert len(ok) > 0
    with pytest.raises(ValueError, match="generated with"):
        load_or_generate(DatasetConfig(path=str(small_dataset_path), n_raw=2_000_000, seed=0))


def test_invalid_world_is_reset_and_does_not_poison_logs(env):
    env.step(torch.zeros(4, 21))
    env.sim.qvel[1, 7] = float("nan")  # world 1's physics goes invalid
    obs, rew, dones, _ = env.step(torch.zeros(4, 21))
    assert dones[1] and env.last_invalid[1] and not env.last_invalid[[0, 2, 3]].any()
    assert torch.isfinite(rew).all() and torch.isfinite(obs["policy"]).all()
    log = env.hitlog.flush()
    assert all(math.isfinite(v) for v in log.values()), log
    assert log["Episode/invalid_per_episode"] > 0


def test_error_curriculum_reads_the_flushed_hit_errors(make_env, monkeypatch):
    env = make_env(2, ("stage=s2", "stage.curriculum.mode=error", "stage.curriculum.patience=0"))
    assert env.curriculum.cfg.mode == "error" and env.curriculum.level == 0
    errors = {"Hit/pos_err": 0.05, "Hit/ori_err": 0.1, "Hit/count": 4.0}
    monkeypatch.setattr(env.hitlog, "flush", lambda: dict(errors))
    logs = []
    for _ in range(3 * env.cfg.log_interval):
        log = env._maybe_flush()
        if log:
            logs.append(log)
    assert len(logs) == 3 and env.curriculum.level == 3
    sig = env.curriculum.sigmas()
    assert logs[-1]["Curriculum/sigma_p"] == pytest.approx(sig["sigma_p"]) and sig["sigma_p"] < 2.0
    assert float(env.rewards.params["swing"]["sigma_p"]) == pytest.approx(sig["sigma_p"])
    # large errors: it loosens again, one level per flush here (patience 0)
    errors.update({"Hit/pos_err": 2.0, "Hit/ori_err": 3.0})
    for _ in range(env.cfg.log_interval):
        env._maybe_flush()
    assert env.curriculum.level == 2


def test_hold_pose_override(make_env):
    """The ``hold`` reward's pose is conf/robot's ready pose (four right-arm joints, the rest
    home); ``robot.hold_pose.<joint>=rad`` changes one joint, ``+robot.hold_pose.<joint>=rad``
    adds one, ``null`` is home for all; unknown joints are refused."""
    ready = {"right_shoulder_pitch": -1.68, "right_shoulder_roll": 0.34,
             "right_shoulder_yaw": 0.19, "right_elbow_pitch": 1.33}
    for overrides, want in (((), ready),
                            (("robot.hold_pose.right_elbow_pitch=1.0", "+robot.hold_pose.left_elbow_pitch=0.5"),
                             {**ready, "right_elbow_pitch": 1.0, "left_elbow_pitch": 0.5}),
                            (("robot.hold_pose=null",), {})):
        info = make_env(2, overrides).info
        hold, home = info.hold_joint_pos.cpu(), info.default_joint_pos.cpu()
        idx = {info.joint_names.index(j): v for j, v in want.items()}
        for i, v in idx.items():
            assert hold[i].item() == pytest.approx(v), (overrides, info.joint_names[i])
        rest = [j for j in range(len(hold)) if j not in idx]
        assert torch.equal(hold[rest], home[rest]), overrides
    with pytest.raises(ValueError, match="unknown joint"):
        make_env(2, ("+robot.hold_pose.right_wrist=0.1",))


def test_randomize_episode_phase_spreads_the_first_episodes(make_env):
    """Before the first step, each world starts at a random one of its six targets: the
    observations are made again for the new targets, the episodes then run their remaining
    targets, and the call is refused once the env has stepped."""
    env = make_env(8)
    obs0 = env.get_observations()["policy"].clone()
    env.randomize_episode_phase()
    first = env.schedule.active.clone()
    assert len(set(first.tolist())) > 1
    moved = first > 0
    obs1 = env.get_observations()["policy"]
    assert not torch.equal(obs1[moved], obs0[moved])
    torch.testing.assert_close(obs1[~moved], obs0[~moved])
    s = env.schedule.state(env.episode_length_buf)
    assert torch.equal(s.targets_left, 6 - first) and (s.time_to_hit > 0).all()
    zero = torch.zeros(env.num_envs, env.num_actions)
    for _ in range(3):
        env.step(zero)
    with pytest.raises(RuntimeError, match="before the first step"):
        env.randomize_episode_phase()


def test_falls_after_the_last_instant_are_counted_apart(make_env):
    from badminton_rl.envs.hitlog import EP_KEYS

    env = make_env(3, ("stage=s2",))
    env.step(torch.zeros(3, 21))
    sched = env.schedule
    # world 0: its last target active and its instant one step ago; world 1: mid-schedule
    sched.active[0] = sched.k_max - 1
    sched.hit_step[0, -1] = env.episode_length_buf[0]
    sched.active[1] = 0
    sched.hit_step[1, 0] = env.episode_length_buf[1] + 50
    before = env.hitlog.ep_sum.clone()
    env.sim.qpos[0, 2] = 0.2
    env.sim.qpos[1, 2] = 0.2
    _, _, dones, _ = env.step(torch.zeros(3, 21))
    assert dones.tolist() == [True, True, False]
    added = dict(zip(EP_KEYS, (env.hitlog.ep_sum - before).tolist()))
    assert added["falls"] == 2 and added["falls_after_last"] == 1


def test_actor_time_to_hit_is_held_after_the_last_instant(make_env):
    """After the last instant the actor's time_to_hit stops at ``obs.time_to_hit_floor`` (no
    countdown to the time-out), the critic's keeps running; before it both are the same."""
    from badminton_rl.mdp.observations import actor_layout, critic_layout

    def offset(layout):
        names = [n for n, _ in layout]
        return sum(d for _, d in layout[: names.index("time_to_hit")])

    for floor, want in (("-0.5", -0.5), ("null", -0.9)):
        env = make_env(2, ("stage=s2", f"obs.time_to_hit_floor={floor}"))
        sched = env.schedule
        env.step(torch.zeros(2, 21))
        step = env.episode_length_buf
        # world 0: its last instant was 0.9 s ago; world 1: its next instant in 0.5 s
        sched.active[0] = sched.k_max - 1
        sched.hit_step[0, -1] = step[0] - 44  # the step below is one more: 45 steps = 0.9 s
        sched.end_step[0] = step[0] + 100
        sched.hit_step[1, sched.active[1]] = step[1] + 26
        obs, *_ = env.step(torch.zeros(2, 21))
        ia, ic = offset(actor_layout(env.cfg.obs)), offset(critic_layout())
        torch.testing.assert_close(obs["policy"][:, ia], torch.tensor([want, 0.5]))
        torch.testing.assert_close(obs["critic"][:, ic], torch.tensor([-0.9, 0.5]))
