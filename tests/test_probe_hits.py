"""tools/probe_hits.py: the racket's offset from the target split along the target normal."""

import torch


def test_error_along_normal_splits_the_offset(load_tool):
    probe = load_tool("probe_hits")
    n = torch.tensor([[0.0, 0.0, 1.0], [0.6, 0.0, 0.8]])
    # 5 cm short along the normal plus 3 cm across it; then 2 cm past it, nothing across
    d = torch.tensor([[0.03, 0.0, -0.05], [0.012, 0.0, 0.016]])
    v = torch.tensor([[1.0, 0.0, 2.0], [3.0, 0.0, 4.0]])
    along, across, v_n = probe.error_along_normal(d, n, v)
    torch.testing.assert_close(along, torch.tensor([-0.05, 0.02]))
    torch.testing.assert_close(across, torch.tensor([0.03, 0.0]), atol=1e-7, rtol=0)
    torch.testing.assert_close(v_n, torch.tensor([2.0, 5.0]))
    # the parts recombine into the offset's length
    torch.testing.assert_close(along**2 + across**2, (d**2).sum(-1))


def test_stance_split_bins_by_the_targets_offset(load_tool):
    probe = load_tool("probe_hits")
    # two instants behind the pelvis and left-centre (one hit), one far ahead (a miss)
    t = torch.tensor([[-0.3, 0.0, 0.9], [-0.25, 0.05, 0.9], [0.5, 0.0, 0.9]])
    ok = torch.tensor([True, False, False])
    ori = torch.tensor([0.1, 0.3, 0.6])
    rows = probe.stance_split(t, ok, ori)
    assert [(r["x"], r["y"], r["n"]) for r in rows] == [(0, 2, 2), (3, 2, 1)]
    assert rows[0]["success"] == 0.5 and abs(rows[0]["ori_err"] - 0.2) < 1e-6
    assert rows[1]["success"] == 0.0
