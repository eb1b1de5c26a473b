"""tools/miss_study.py: binning of the hits, and the target in the pelvis's heading frame."""

import math

import pytest
import torch


def test_binned_counts_rates_and_open_outer_bins(load_tool):
    binned = load_tool("miss_study").binned
    v = torch.tensor([-1.0, 0.1, 0.4, 0.5, 9.0, math.nan])
    ok = torch.tensor([True, False, True, False, True, True])
    pe = torch.tensor([0.01, 0.30, 0.02, 0.20, 0.05, 0.0])
    rows = binned(v, ok, pe, [0.0, 0.5])
    assert [r["bin"] for r in rows] == ["[-inf, 0)", "[0, 0.5)", "[0.5, inf)"]
    # the NaN is left out; 0.5 falls in the upper bin (left-closed bins)
    assert [r["count"] for r in rows] == [1, 2, 2]
    assert [r["success"] for r in rows] == [1.0, 0.5, 0.5]
    assert abs(rows[1]["pos_err_mean"] - 0.16) < 1e-6
    empty = binned(torch.zeros(0), torch.zeros(0, dtype=torch.bool), torch.zeros(0), [0.0])
    assert [r["count"] for r in empty] == [0, 0] and math.isnan(empty[0]["success"])


def test_target_in_heading_frame_turns_by_the_pelvis_yaw(load_tool):
    f = load_tool("miss_study").target_in_heading_frame
    base = torch.tensor([[1.0, 2.0, 0.6], [0.0, 0.0, 0.6]])
    target = torch.tensor([[1.0, 3.0, 1.4], [0.5, 0.0, 1.1]])
    yaw = torch.tensor([math.pi / 2, 0.0])  # the first pelvis faces +y: the target is ahead
    rel = f(target, base, yaw)
    assert torch.allclose(rel, torch.tensor([[1.0, 0.0, 1.4], [0.5, 0.0, 1.1]]), atol=1e-6)


def test_main_runs_the_shipped_policy_and_its_tables_add_up(load_tool, small_dataset_path,
                                                           tmp_path):
    import json
    from pathlib import Path

    policy = Path(__file__).resolve().parents[1] / "policies" / "target_known" / "policy.pt"
    out = tmp_path / "miss.json"
    rep = load_tool("miss_study").main([
        "--policy", str(policy), "--worlds", "2", "--targets", "3", "--stage", "s2",
        "--out", str(out), f"env.dataset.path={small_dataset_path}", "env.dataset.n_raw=100000",
        "env.dataset.seed=0"])
    assert rep["instants"] == 3 and json.loads(out.read_text())["instants"] == 3
    for name, table in rep["tables"].items():
        # every instant lands in one bin, except the gaps (and speeds) before a first instant
        counted = sum(r["count"] for r in table)
        nan = sum(1 for v in rep["instants_data"][name] if math.isnan(v))
        assert counted + nan == 3, name
    assert rep["tables"]["index"][0]["count"] >= 1  # the first instant of an episode is index 0
    need = rep["instants_data"]["speed_needed"]
    counted = sum(r["hits"]["count"] + r["misses"]["count"] for r in rep["footwork"])
    assert counted == sum(1 for v in need if not math.isnan(v))


def test_a_missing_policy_file_is_a_clear_error(load_tool, tmp_path):
    with pytest.raises(SystemExit, match="policy file not found"):
        load_tool("miss_study").main(["--policy", str(tmp_path / "none.pt")])


def test_pelvis_tracker_keeps_the_top_speed_and_the_distance_per_interval(load_tool):
    tracker = load_tool("miss_study").PelvisTracker(2, "cpu")
    pos = torch.tensor([[0.0, 0.0, 0.6], [1.0, 1.0, 0.6]])
    everyone = torch.tensor([True, True])
    peak, moved = tracker.take(everyone, pos)  # the first instants: no previous one
    assert torch.isnan(peak).all() and torch.isnan(moved).all()
    tracker.update(torch.tensor([[0.3, 0.4, 5.0], [0.1, 0.0, 0.0]]))  # z is not counted
    tracker.update(torch.tensor([[0.0, 0.2, 0.0], [0.0, -0.6, 0.0]]))
    pos2 = torch.tensor([[3.0, 4.0, 0.7], [1.0, 1.0, 0.6]])
    peak, moved = tracker.take(torch.tensor([True, False]), pos2)
    assert torch.allclose(peak, torch.tensor([0.5])) and torch.allclose(moved, torch.tensor([5.0]))
    # world 1 had no instant: its interval goes on; world 0's starts again at pos2
    tracker.update(torch.tensor([[0.1, 0.0, 0.0], [0.0, 0.0, 0.0]]))
    peak, moved = tracker.take(everyone, torch.tensor([[4.0, 5.0, 0.6], [4.0, 5.0, 0.6]]))
    assert torch.allclose(peak, torch.tensor([0.1, 0.6]))
    assert torch.allclose(moved, torch.tensor([2 ** 0.5, 5.0]))  # from (3, 4) and from (1, 1)
    tracker.reset(torch.tensor([False, True]))  # a new episode in world 1
    peak, moved = tracker.take(everyone, pos2)
    assert not torch.isnan(moved[0]) and torch.isnan(moved[1]) and torch.isnan(peak[1])


def test_footwork_summary_splits_hits_from_misses_per_speed_bin(load_tool):
    summary = load_tool("miss_study").footwork_summary
    need = torch.tensor([0.2, 1.2, 1.1, math.nan])
    peak = torch.tensor([0.4, 1.0, 0.6, math.nan])
    pelvis_moved = torch.tensor([0.1, 0.9, 0.3, math.nan])
    moved = torch.tensor([0.2, 1.0, 1.0, math.nan])
    ok = torch.tensor([True, True, False, True])
    rows = summary(need, peak, pelvis_moved, moved, ok, edges=[0.5, 1.0])
    assert [r["bin"] for r in rows] == ["[-inf, 0.5)", "[0.5, 1)", "[1, inf)"]
    assert rows[0]["hits"]["count"] == 1 and rows[0]["misses"]["count"] == 0
    assert abs(rows[0]["hits"]["coverage"] - 0.5) < 1e-6
    assert math.isnan(rows[1]["hits"]["pelvis_peak_speed"])
    fast = rows[2]
    assert fast["hits"]["count"] == 1 and fast["misses"]["count"] == 1
    assert abs(fast["hits"]["pelvis_peak_speed"] - 1.0) < 1e-6
    assert abs(fast["misses"]["pelvis_peak_speed"] - 0.6) < 1e-6
    assert abs(fast["misses"]["coverage"] - 0.3) < 1e-6
