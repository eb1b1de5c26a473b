"""RolloutTimer: sections of a rollout, summed per name; off by default."""

import time

from badminton_rl.rl.rollout_timer import RolloutTimer


def test_sections_are_summed_per_name_and_match_the_wall_time():
    t = RolloutTimer("cpu", enabled=True)
    t0 = time.perf_counter()
    t.start()
    for _ in range(3):
        time.sleep(0.01)
        t.mark("a")
        time.sleep(0.02)
        t.mark("b")
    wall = time.perf_counter() - t0
    out = t.flush()
    assert set(out) == {"a", "b"}
    assert 0.03 <= out["a"] < out["b"]
    assert abs(out["a"] + out["b"] - wall) < 0.01
    t.start()
    t.mark("a")
    t.flush()
    assert t.totals["a"] >= out["a"] and t.totals["b"] == out["b"]  # summed over rollouts


def test_disabled_timer_records_nothing():
    t = RolloutTimer("cpu")
    t.start()
    t.mark("a")
    assert t.flush() == {} and t.totals == {}
