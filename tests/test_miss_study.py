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


def test_a_missing_policy_file_is_a_clear_error(load_tool, tmp_path):
    with pytest.raises(SystemExit, match="policy file not found"):
        load_tool("miss_study").main(["--policy", str(tmp_path / "none.pt")])
