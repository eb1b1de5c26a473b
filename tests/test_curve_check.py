"""tools/curve_check.py: issue 8's "same reward curve within noise" on a nondeterministic GPU."""

import pytest


def test_block_means_average_each_block_of_iterations(load_tool):
    cc = load_tool("curve_check")
    series = [(i, float(i)) for i in range(25)]
    assert cc.block_means(series, 10) == {0: 4.5, 1: 14.5, 2: 22.0}


def test_a_shift_beyond_the_seed_spread_is_flagged(load_tool):
    cc = load_tool("curve_check")
    a = [{0: 1.0, 1: 2.0}, {0: 1.2, 1: 2.2}]          # spread 0.2 per block
    same = [{0: 1.1, 1: 2.05}, {0: 1.15, 1: 2.1}]     # inside it
    moved = [{0: 1.1, 1: 3.0}, {0: 1.15, 1: 3.1}]     # block 1 far outside
    rows = cc.compare_groups(a, same)
    assert [r["within"] for r in rows] == [True, True]
    rows = cc.compare_groups(a, moved)
    assert [r["within"] for r in rows] == [True, False]
    assert rows[1]["diff"] == pytest.approx(3.05 - 2.1)
    assert rows[1]["noise"] == pytest.approx(0.2)


def test_one_run_per_group_has_no_noise_estimate(load_tool):
    cc = load_tool("curve_check")
    with pytest.raises(ValueError, match="two runs"):
        cc.compare_groups([{0: 1.0}], [{0: 1.0}, {0: 2.0}])
