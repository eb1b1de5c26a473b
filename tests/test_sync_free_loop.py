"""The rollout without per-step host syncs: the device-side episode bookkeeping equals rsl-rl's
Logger, the NaN check raises at the end of the rollout, the env's deferred action check."""

from __future__ import annotations

import pytest
import torch
from rsl_rl.utils.logger import Logger

from badminton_rl.rl.episode_stats import EpisodeStats, NanFlags
from badminton_rl.train import agent_cfg
from badminton_rl.train import compose_config as compose_train


class _Writer:  # any writer that is not None turns the Logger's bookkeeping on
    pass


def _logger(num_envs: int, writer: bool = True) -> Logger:
    lg = Logger(log_dir=None, cfg={"algorithm": {}}, env_cfg={}, num_envs=num_envs,
                is_distributed=False, gpu_world_size=1, gpu_global_rank=0, device="cpu")
    lg.writer = _Writer() if writer else None
    return lg


def _assert_same(ref: Logger, ours: Logger) -> None:
    assert list(ours.rewbuffer) == list(ref.rewbuffer)
    assert list(ours.lenbuffer) == list(ref.lenbuffer)
    assert torch.equal(ours.cur_reward_sum, ref.cur_reward_sum)
    assert torch.equal(ours.cur_episode_length, ref.cur_episode_length)
    assert len(ours.ep_extras) == len(ref.ep_extras)
    assert all(a is b for a, b in zip(ours.ep_extras, ref.ep_extras))


# 5 worlds, 3 iterations of 6 steps. World 3 ends at step 1 and world 0 at step 2 of the first
# iteration (step order != world order); several worlds end together; world 1 runs from the
# first iteration into the third; world 4 ends on the last step of one iteration and the first
# of the next; one iteration's last steps end nothing.
_SCRIPT = [
    [[], [3], [0], [0, 2, 4], [], [4]],
    [[4], [], [0, 2, 3], [], [3, 4], []],
    [[0, 1, 2, 3, 4], [], [2], [1, 2], [], [0]],
]


def _scripted(float_dones: bool):
    g = torch.Generator().manual_seed(1)
    for steps in _SCRIPT:
        it = []
        for ended in steps:
            d = torch.zeros(5, dtype=torch.bool)
            d[ended] = True
            it.append((torch.randn(5, generator=g), d.float() if float_dones else d))
        yield it


def _random(num_envs: int, iters: int, steps: int, p: float):
    g = torch.Generator().manual_seed(2)
    for _ in range(iters):
        yield [(torch.randn(num_envs, generator=g) * 3.0,
                torch.rand(num_envs, generator=g) < p) for _ in range(steps)]


@pytest.mark.parametrize("case", ["scripted_bool", "scripted_float", "random_many"])
def test_episode_stats_match_rsl_rl_logger(case):
    if case == "random_many":  # > 100 episodes per iteration: the deques' maxlen matters
        num_envs, data = 64, list(_random(64, 4, 8, 0.3))
    else:
        num_envs, data = 5, list(_scripted(case == "scripted_float"))
    ref, ours = _logger(num_envs), _logger(num_envs)
    stats = EpisodeStats(ours, num_steps=len(data[0]))
    for it, rollout in enumerate(data):
        for step, (rew, dones) in enumerate(rollout):
            extras = {"time_outs": torch.zeros(num_envs, dtype=torch.bool),
                      "log": {"Hit/count": float(it * 100 + step)}}
            ref.process_env_step(rew, dones, extras, None)
            with torch.inference_mode():  # as in the runner
                stats.process_env_step(rew, dones, extras)
        with torch.inference_mode():
            stats.flush()
        _assert_same(ref, ours)
        assert len(ref.rewbuffer) > 0
    if case == "random_many":
        assert len(ours.rewbuffer) == ours.rewbuffer.maxlen == 100
    else:  # spot check against the script: the first iteration's episodes, in step order
        # worlds 3, 0, then 0 (its second episode), 2, 4 together, then 4 again
        assert list(ours.lenbuffer)[:6] == [2.0, 3.0, 1.0, 4.0, 4.0, 2.0]


def test_episode_stats_more_steps_than_buffer_and_no_writer():
    data = [step for it in _scripted(False) for step in it]  # 18 steps, buffer of 4
    ref, ours = _logger(5), _logger(5)
    stats = EpisodeStats(ours, num_steps=4)
    for rew, dones in data:
        ref.process_env_step(rew, dones, {}, None)
        stats.process_env_step(rew, dones, {})
    stats.flush()
    _assert_same(ref, ours)
    # no writer (rank != 0, no log dir): nothing is counted, as in rsl-rl
    ours = _logger(5, writer=False)
    stats = EpisodeStats(ours, num_steps=4)
    for rew, dones in data:
        stats.process_env_step(rew, dones, {"log": {}})
    stats.flush()
    assert not ours.rewbuffer and not ours.ep_extras and not ours.cur_episode_length.any()


def test_nan_flags_order_and_reset():
    from tensordict import TensorDict

    flags = NanFlags(["policy", "critic"], "cpu")
    obs = TensorDict({"policy": torch.zeros(3, 2), "critic": torch.zeros(3, 4)}, batch_size=[3])
    ok_r, ok_d = torch.zeros(3), torch.zeros(3, dtype=torch.bool)
    flags.update(obs, ok_r, ok_d)
    flags.check()  # nothing
    bad_r = ok_r.clone()
    bad_r[2] = float("nan")
    flags.update(obs, bad_r, ok_d)
    bad = obs.clone()
    bad["critic"][0, 1] = float("nan")
    flags.update(bad, ok_r, ok_d)  # a later step: the flags stay set
    flags.update(obs, ok_r, ok_d)
    with pytest.raises(ValueError, match="observation group 'critic'.*\\(at the end\\)"):
        flags.check("at the end")  # the obs groups come first, as in rsl-rl's check_nan
    flags.check()  # cleared by the check


# ------------------------------------------------------------------ the runner, on Warp's CPU
@pytest.fixture(scope="module")
def train_cfg(small_dataset_path):
    return compose_train(["stage=s1", "num_envs=4", "device=cpu", "agent.num_steps_per_env=6",
                          f"env.dataset.path={small_dataset_path}", "env.dataset.n_raw=100000"])


@pytest.fixture(scope="module")
def env(train_cfg):
    from badminton_rl.envs.badminton import BadmintonEnv
    from badminton_rl.envs.config import env_config_from_hydra

    ecfg = env_config_from_hydra(train_cfg)
    ecfg.log_interval = int(train_cfg.agent.num_steps_per_env)
    torch.manual_seed(0)
    return BadmintonEnv(ecfg)


def _runner(env, train_cfg, log_dir=None, **agent):
    from badminton_rl.rl.runner import BadmintonRunner

    cfg = agent_cfg(train_cfg)
    cfg.update(agent)
    return BadmintonRunner(env, cfg, log_dir=log_dir, device="cpu")


@pytest.mark.parametrize("what", ["critic", "rewards"])
def test_runner_raises_nan_at_the_end_of_the_rollout(env, train_cfg, monkeypatch, what):
    runner = _runner(env, train_cfg)
    before = {k: v.clone() for k, v in runner.alg.get_policy().state_dict().items()}
    real, calls = env.step, []

    def step(actions):
        obs, rew, dones, extras = real(actions)
        calls.append(1)
        if len(calls) == 2:  # one NaN in world 1 at the second step of the first rollout
            if what == "rewards":
                rew = rew.clone()
                rew[1] = float("nan")
            else:
                obs = obs.clone()
                obs[what][1, 0] = float("nan")
        return obs, rew, dones, extras

    monkeypatch.setattr(env, "step", step)
    match = "observation group 'critic'" if what == "critic" else "rewards .* contain NaN"
    with pytest.raises(ValueError, match=match + ".*iteration 0"):
        runner.learn(2)
    assert len(calls) == 6  # the whole first rollout ran; the check came at its end
    assert runner.current_learning_iteration == 0  # before the update
    after = runner.alg.get_policy().state_dict()
    assert all(torch.equal(before[k], after[k]) for k in before)


def test_runner_check_for_nan_off(env, train_cfg, monkeypatch):
    import badminton_rl.rl.runner as runner_mod

    def no_flags(*args, **kwargs):
        raise AssertionError("check_for_nan=false must not build the NaN flags")

    monkeypatch.setattr(runner_mod, "NanFlags", no_flags)
    assert _runner(env, train_cfg, check_for_nan=False).learn(1) == 1
    with pytest.raises(AssertionError, match="must not build"):
        _runner(env, train_cfg).learn(1)  # the default is on


def test_runner_episode_buffers_equal_rsl_rl_logger(env, train_cfg, monkeypatch, tmp_path):
    """Two iterations with episodes forced to end (for the runner only) on a schedule that
    crosses the iteration boundary; rsl-rl's Logger fed the same steps holds the same."""
    runner = _runner(env, train_cfg, log_dir=str(tmp_path), save_interval=1000)
    real, seen = env.step, []
    forced = {1: [2], 3: [0, 1, 3], 5: [2], 6: [0, 2], 9: [1, 3], 11: [0]}

    def step(actions):
        obs, rew, dones, extras = real(actions)
        dones = dones.clone()
        dones[forced.get(len(seen), [])] = True
        seen.append((rew.clone(), dones.clone(), extras))
        return obs, rew, dones, extras

    monkeypatch.setattr(env, "step", step)
    assert runner.learn(2) == 2
    ref = _logger(env.num_envs)
    for rew, dones, extras in seen:
        ref.process_env_step(rew, dones, extras, None)
    ref.ep_extras.clear()  # the runner's Logger.log cleared its own after each iteration
    assert len(ref.rewbuffer) >= 9
    _assert_same(ref, runner.logger)


def test_env_deferred_action_check(make_env, monkeypatch):
    """The GPU path of the non-finite action check, run on CPU: no raise at the bad step, the
    error at the next log flush names the world, and the mask is cleared after it."""
    env = make_env(4)
    monkeypatch.setattr(env, "_defer_action_check", True)
    env.cfg.log_interval = 3
    env._steps_since_flush = 0
    a = torch.zeros(4, 21)
    bad = a.clone()
    bad[2, 5] = float("nan")
    env.step(bad)  # step 1: recorded, not raised
    env.step(a)
    with pytest.raises(ValueError, match=r"non-finite actions in world\(s\) \[2\]$"):
        env.step(a)  # step 3: the log flush
    logs = [env.step(a)[3]["log"] for _ in range(4)]  # cleared: the next flush is clean
    assert any("Hit/count" in log for log in logs)
    with pytest.raises(ValueError, match=r"shape \(4, 21\)"):
        env.step(torch.zeros(4, 20))  # the shape is still checked at once
