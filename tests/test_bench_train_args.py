"""tools/bench_train.py --ppo-variant: variants share one env, so only agent.* overrides pass."""

import sys

import pytest


def test_a_variant_that_would_change_the_env_is_refused(load_tool, monkeypatch):
    bench = load_tool("bench_train")
    monkeypatch.setattr(sys, "argv", ["bench_train.py", "--nworld", "4", "--device", "cpu",
                                      "--ppo-variant", "", "--ppo-variant",
                                      "agent.algorithm.num_mini_batches=2 sim.njmax=128"])
    with pytest.raises(SystemExit, match=r"agent\.\* overrides only.*sim\.njmax=128"):
        bench.main()
