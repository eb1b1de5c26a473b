"""tools/compare_runs.py: the before/after check of issue 8 finds any logged difference."""


def test_compare_reports_the_largest_difference_and_skips_timings(load_tool):
    cmp = load_tool("compare_runs")
    a = {"Train/mean_reward": [(0, 1.0), (1, 2.0)], "Perf/total_fps": [(0, 10.0)],
         "Loss/value": [(0, 0.5)], "Train/mean_reward/time": [(3, 1.0)]}
    b = {"Train/mean_reward": [(0, 1.0), (1, 2.5)], "Perf/total_fps": [(0, 99.0)],
         "Hit/count": [(0, 3.0)], "Train/mean_reward/time": [(3, 7.0)]}
    diffs, missing, n = cmp.compare(a, b)
    assert n == 2  # two shared mean_reward steps; Perf and /time skipped; one-sided not compared
    assert diffs[0][:3] == (0.5, "Train/mean_reward", 1)
    assert diffs[1][0] == 0.0
    assert missing == ["Hit/count", "Loss/value"]
