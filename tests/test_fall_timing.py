"""tools/fall_timing.py: where in the six-instant schedule a fall happened."""

import torch


def test_fall_phase_counts_instants_and_distances(load_tool):
    fall_phase = load_tool("fall_timing").fall_phase
    hits = torch.tensor([[10, 20, 30, 40, 50, 60],
                         [10, 20, 30, 40, 50, 60],
                         [15, 25, 35, 45, 55, 65]])
    end = torch.tensor([110, 110, 115])
    # before any instant; on the third instant itself; 30 steps after the last one
    step = torch.tensor([5, 30, 95])
    ph = fall_phase(step, hits, end)
    assert ph["passed"].tolist() == [0, 3, 6]
    assert ph["since_last"].tolist() == [-1, 0, 30]
    assert ph["to_end"].tolist() == [105, 80, 20]


def test_table_shares_sum_to_one(load_tool):
    ft = load_tool("fall_timing")
    rows = ft.table(torch.tensor([6, 6, 6, 2]), 6)
    assert [r["falls"] for r in rows] == [0, 0, 1, 0, 0, 0, 3]
    assert abs(sum(r["share"] for r in rows) - 1.0) < 1e-9
    assert all(r["share"] == 0.0 for r in ft.table(torch.zeros(0, dtype=torch.long), 6))
