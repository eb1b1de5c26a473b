"""tools/average_actors.py: the uniform mean of several checkpoints' actors."""

import pytest
import torch


def _ckpt(fill: float, it: int) -> dict:
    actor = {
        "obs_normalizer._mean": torch.full((1, 4), fill),
        "obs_normalizer.count": torch.tensor(it),
        "distribution.std_param": torch.full((2,), fill),
        "mlp.0.weight": torch.full((8, 4), fill), "mlp.0.bias": torch.full((8,), fill),
        "mlp.2.weight": torch.full((2, 8), fill), "mlp.2.bias": torch.full((2,), fill),
    }
    return {"actor_state_dict": actor, "critic_state_dict": {"w": torch.full((3,), fill)},
            "iter": it, "infos": {"stages": [{"name": f"s{it}"}]}}


def test_float_tensors_are_the_mean_the_rest_the_newest(load_tool):
    avg = load_tool("average_actors")
    cks = [_ckpt(1.0, 10), _ckpt(4.0, 30), _ckpt(7.0, 20)]
    out = avg.mean_of(cks)
    for k in ("obs_normalizer._mean", "distribution.std_param", "mlp.0.weight", "mlp.2.bias"):
        want = torch.full_like(cks[0]["actor_state_dict"][k], 4.0)
        assert torch.allclose(out["actor_state_dict"][k], want), k
    assert int(out["actor_state_dict"]["obs_normalizer.count"]) == 30  # the newest's
    assert out["iter"] == 30 and torch.equal(out["critic_state_dict"]["w"], torch.full((3,), 4.0))
    g = out["infos"]["graft"]
    assert g["iters"] == [10, 30, 20] and g["mean_of"] == 3 and g["base_iter"] == 30
    assert g["member_stages"] == [[{"name": "s10"}], [{"name": "s20"}]]
    # the inputs are left as they were
    assert torch.equal(cks[0]["actor_state_dict"]["mlp.0.weight"], torch.ones(8, 4))


def test_two_equal_the_graft_tools_half_blend(load_tool):
    avg, graft = load_tool("average_actors"), load_tool("graft_actor")
    a, b = _ckpt(1.0, 10), _ckpt(2.0, 20)
    gen = torch.Generator().manual_seed(0)
    a["actor_state_dict"]["mlp.0.weight"] = torch.randn(8, 4, generator=gen)
    mine = avg.mean_of([a, b])["actor_state_dict"]
    theirs = graft.graft(b, a, ["all"], blend=0.5)[0]["actor_state_dict"]
    for k, v in mine.items():
        # not the sample count: the graft takes its donor's, this tool the newest's
        if v.is_floating_point():
            assert torch.allclose(v, theirs[k], atol=1e-6), k


def test_mismatched_actors_and_too_few_are_refused(load_tool):
    avg = load_tool("average_actors")
    a, b = _ckpt(1.0, 1), _ckpt(2.0, 2)
    b["actor_state_dict"]["mlp.2.weight"] = torch.zeros(3, 8)
    with pytest.raises(ValueError, match="shape"):
        avg.mean_of([a, b])
    del b["actor_state_dict"]["mlp.2.weight"]
    with pytest.raises(ValueError, match="keys"):
        avg.mean_of([a, b])
    with pytest.raises(ValueError, match="at least two"):
        avg.mean_of([a])


def test_cli_run_dir_takes_from_iter_on_and_a_newer_last(load_tool, tmp_path, capsys):
    avg = load_tool("average_actors")
    run = tmp_path / "run"
    run.mkdir()
    for it, fill in ((20, 1.0), (40, 2.0), (60, 3.0)):
        torch.save(_ckpt(fill, it), run / f"model_{it}.pt")
    torch.save(_ckpt(6.0, 65), run / "model_last.pt")
    out = tmp_path / "mean.pt"
    assert avg.main(["--run-dir", str(run), "--from-iter", "40", "--out", str(out)]) == 0
    got = torch.load(out, weights_only=True)
    assert got["iter"] == 65 and got["infos"]["graft"]["iters"] == [40, 60, 65]
    assert torch.allclose(got["actor_state_dict"]["mlp.0.weight"], torch.full((8, 4), 11.0 / 3))
    assert "mean of 3 actors" in capsys.readouterr().out
    with pytest.raises(SystemExit):  # a run folder with one checkpoint in range: refused
        avg.main(["--run-dir", str(run), "--from-iter", "61", "--out", str(out)])


def test_cli_last_keeps_the_newest_of_the_run(load_tool, tmp_path, capsys):
    avg = load_tool("average_actors")
    run = tmp_path / "run"
    run.mkdir()
    for it, fill in ((20, 1.0), (40, 2.0), (60, 3.0), (80, 4.0)):
        torch.save(_ckpt(fill, it), run / f"model_{it}.pt")
    out = tmp_path / "mean.pt"
    assert avg.main(["--run-dir", str(run), "--last", "2", "--out", str(out)]) == 0
    got = torch.load(out, weights_only=True)
    assert got["infos"]["graft"]["iters"] == [60, 80]
    assert torch.allclose(got["actor_state_dict"]["mlp.0.weight"], torch.full((8, 4), 3.5))
    # a newer model_last.pt is the newest of the window; --from-iter still bounds it below
    torch.save(_ckpt(9.0, 85), run / "model_last.pt")
    assert avg.main(["--run-dir", str(run), "--last", "3", "--out", str(out)]) == 0
    assert torch.load(out, weights_only=True)["infos"]["graft"]["iters"] == [60, 80, 85]
    assert avg.main(["--run-dir", str(run), "--from-iter", "70", "--last", "3",
                     "--out", str(out)]) == 0
    assert torch.load(out, weights_only=True)["infos"]["graft"]["iters"] == [80, 85]
    capsys.readouterr()
    for bad in (["--run-dir", str(run), "--last", "1"], ["a.pt", "b.pt", "--last", "2"]):
        with pytest.raises(SystemExit):
            avg.main([*bad, "--out", str(out)])
    assert "--last" in capsys.readouterr().err
