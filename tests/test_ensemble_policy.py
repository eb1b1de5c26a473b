"""tools/ensemble_policy.py: the mean of several exported actors' actions, as one TorchScript."""

import json

import pytest
import torch


def fake_export(folder, obs_dim: int, act_dim: int, iteration: int, seed: int):
    """An export folder as badminton_rl.export writes one: policy.pt and metadata.json."""
    torch.manual_seed(seed)
    folder.mkdir(parents=True)
    net = torch.nn.Sequential(torch.nn.Linear(obs_dim, 8), torch.nn.ELU(), torch.nn.Linear(8, act_dim))
    torch.jit.script(net).save(str(folder / "policy.pt"))
    (folder / "metadata.json").write_text(json.dumps(
        {"obs_sizes": {"policy": obs_dim}, "iteration": iteration, "action_scale": 0.25}))
    return folder


def test_the_ensemble_acts_as_the_mean_of_its_members(load_tool, tmp_path):
    tool = load_tool("ensemble_policy")
    members = [fake_export(tmp_path / f"m{i}", 6, 3, 100 + i, seed=i) for i in range(3)]
    path = tool.main([*map(str, members), "--out", str(tmp_path / "ens")])
    ens = torch.jit.load(str(path))
    nets = [torch.jit.load(str(m / "policy.pt")) for m in members]
    obs = torch.randn(5, 6)
    with torch.inference_mode():
        want = sum(n(obs) for n in nets) / 3
        got = ens(obs)
        assert torch.allclose(got, want, atol=1e-6)
        assert not torch.allclose(got, nets[0](obs), atol=1e-3)  # not just the first member
    meta = json.loads((tmp_path / "ens" / "metadata.json").read_text())
    assert meta["action_scale"] == 0.25 and meta["obs_sizes"] == {"policy": 6}
    assert [m["iteration"] for m in meta["ensemble"]["members"]] == [100, 101, 102]


def test_members_that_do_not_fit_together_are_clear_errors(load_tool, tmp_path):
    tool = load_tool("ensemble_policy")
    a = fake_export(tmp_path / "a", 6, 3, 1, seed=0)
    with pytest.raises(SystemExit, match="at least two"):
        tool.main([str(a), "--out", str(tmp_path / "o1")])
    b = fake_export(tmp_path / "b", 7, 3, 1, seed=1)
    with pytest.raises(SystemExit, match="different observations"):
        tool.main([str(a), str(b), "--out", str(tmp_path / "o2")])
    c = fake_export(tmp_path / "c", 6, 4, 1, seed=2)
    with pytest.raises(SystemExit, match="different action shapes"):
        tool.main([str(a), str(c), "--out", str(tmp_path / "o3")])
    (tmp_path / "bare").mkdir()
    torch.jit.script(torch.nn.Linear(6, 3)).save(str(tmp_path / "bare" / "policy.pt"))
    with pytest.raises(SystemExit, match="no metadata.json"):
        tool.main([str(a), str(tmp_path / "bare"), "--out", str(tmp_path / "o4")])
    for out in ("o1", "o2", "o3", "o4"):
        assert not (tmp_path / out).exists()  # nothing written on an error
