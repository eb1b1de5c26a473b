"""The env's log counts MuJoCo-Warp overflow events per bit, including the fatal ones whose
worlds the same step resets (which clears the bits before any later read could see them)."""

import mujoco_warp as mjw
import torch

FLAGS = mjw._src.types.OverflowType


def test_overflow_events_are_logged_once_per_event(make_env):
    env = make_env(overrides=("env.log_interval=3",))
    env.get_observations()
    zero = torch.zeros(env.num_envs, env.num_actions)
    ov = env.sim.overflow
    # world 0: a fatal buffer overflow (invalid, reset in this step); world 1: the line
    # search's cap, which stays set while its episode goes on
    ov[0] = int(FLAGS.NEFC)
    ov[1] = int(FLAGS.LS_ITERATIONS)
    _, _, dones, extras = env.step(zero)
    assert bool(dones[0]) and bool(env.last_invalid[0]) and not bool(env.last_invalid[1])
    assert int(ov[0]) == 0 and int(ov[1]) & int(FLAGS.LS_ITERATIONS)  # reset cleared world 0
    for _ in range(2):
        _, _, _, extras = env.step(zero)
    log = extras["log"]
    assert log["Sim/overflow_events_NEFC"] == 1.0
    assert log["Sim/overflow_events_LS_ITERATIONS"] == 1.0  # sticky, counted once
    # the next interval: nothing new, no tags (the cap bit is still set on world 1)
    ov[2] = int(FLAGS.ITERATIONS)
    for _ in range(3):
        _, _, _, extras = env.step(zero)
    assert not any(k.startswith("Sim/overflow_events_") and k != "Sim/overflow_events_ITERATIONS"
                   for k in extras["log"])
    assert extras["log"]["Sim/overflow_events_ITERATIONS"] == 1.0
