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
