"""tools/graft_actor.py: an actor's parts taken from another checkpoint, the rest kept."""

import pytest
import torch


def _ckpt(fill: float) -> dict:
    actor = {
        "obs_normalizer._mean": torch.full((1, 4), fill),
        "obs_normalizer._var": torch.full((1, 4), fill),
        "obs_normalizer.count": torch.tensor(int(fill)),
        "distribution.std_param": torch.full((2,), fill),
        "mlp.0.weight": torch.full((8, 4), fill), "mlp.0.bias": torch.full((8,), fill),
        "mlp.2.weight": torch.full((8, 8), fill), "mlp.2.bias": torch.full((8,), fill),
        "mlp.10.weight": torch.full((2, 8), fill), "mlp.10.bias": torch.full((2,), fill),
    }
    return {"actor_state_dict": actor, "critic_state_dict": {"w": torch.full((3,), fill)},
            "iter": int(fill)}


@pytest.mark.parametrize("parts, from_donor", [
    (["normalizer"], {"obs_normalizer._mean", "obs_normalizer._var", "obs_normalizer.count"}),
    (["output"], {"mlp.10.weight", "mlp.10.bias"}),  # the last layer by index, not by name order
    (["hidden"], {"mlp.0.weight", "mlp.0.bias", "mlp.2.weight", "mlp.2.bias"}),
    (["std", "output"], {"distribution.std_param", "mlp.10.weight", "mlp.10.bias"}),
])
def test_takes_only_the_named_parts(load_tool, parts, from_donor):
    graft = load_tool("graft_actor")
    base, donor = _ckpt(1.0), _ckpt(2.0)
    out, taken = graft.graft(base, donor, parts)
    assert set(taken) == from_donor
    for k, v in out["actor_state_dict"].items():
        want = donor if k in from_donor else base
        assert torch.equal(v, want["actor_state_dict"][k]), k
    assert out["iter"] == 1 and torch.equal(out["critic_state_dict"]["w"], torch.ones(3))
    assert torch.equal(base["actor_state_dict"]["mlp.0.weight"], torch.ones(8, 4))  # base intact


def test_all_parts_give_the_donors_actor(load_tool):
    graft = load_tool("graft_actor")
    donor = _ckpt(2.0)
    out, _ = graft.graft(_ckpt(1.0), donor, list(graft.PARTS))
    assert all(torch.equal(v, donor["actor_state_dict"][k])
               for k, v in out["actor_state_dict"].items())


def test_refuses_other_actors_and_unknown_parts(load_tool):
    graft = load_tool("graft_actor")
    other = _ckpt(2.0)
    other["actor_state_dict"]["mlp.0.weight"] = torch.zeros(16, 4)
    with pytest.raises(ValueError, match="shape at \\['mlp.0.weight'\\]"):
        graft.graft(_ckpt(1.0), other, ["hidden"])
    with pytest.raises(ValueError, match="unknown part"):
        graft.graft(_ckpt(1.0), _ckpt(2.0), ["critic"])


def test_cli_writes_a_checkpoint_that_loads(load_tool, tmp_path):
    graft = load_tool("graft_actor")
    torch.save(_ckpt(1.0), tmp_path / "a.pt")
    torch.save(_ckpt(2.0), tmp_path / "b.pt")
    assert graft.main([str(tmp_path / "a.pt"), str(tmp_path / "b.pt"), "--parts", "normalizer",
                       "--out", str(tmp_path / "g.pt")]) == 0
    g = torch.load(tmp_path / "g.pt", weights_only=True)
    assert torch.equal(g["actor_state_dict"]["obs_normalizer._mean"], torch.full((1, 4), 2.0))
    assert torch.equal(g["actor_state_dict"]["mlp.0.weight"], torch.ones(8, 4))
    rec = g["infos"]["graft"]
    assert rec["base"] == str(tmp_path / "a.pt") and rec["donor"] == str(tmp_path / "b.pt")
    assert (rec["base_iter"], rec["donor_iter"], rec["parts"], rec["blend"]) == (
        1, 2, ["normalizer"], 1.0)


def test_a_graft_of_a_graft_keeps_both_records(load_tool):
    graft = load_tool("graft_actor")
    donor = _ckpt(3.0)
    donor["infos"] = {"stages": [{"stage": "s3", "iterations": 178, "seconds": 323.0}]}
    first, _ = graft.graft(_ckpt(1.0), donor, ["all"], blend=0.5)
    second, _ = graft.graft(first, _ckpt(2.0), ["all"], blend=1 / 3)
    rec = second["infos"]["graft"]
    assert rec["blend"] == pytest.approx(1 / 3) and rec["donor_iter"] == 2
    assert rec["base_graft"]["donor_stages"] == donor["infos"]["stages"]
    assert rec["base_graft"]["base_graft"] is None and rec["donor_graft"] is None


def test_blend_moves_along_the_change_and_keeps_counts_whole(load_tool):
    graft = load_tool("graft_actor")
    out, taken = graft.graft(_ckpt(1.0), _ckpt(3.0), ["all"], blend=0.5)
    actor = out["actor_state_dict"]
    assert len(taken) == len(actor)
    assert torch.equal(actor["mlp.0.weight"], torch.full((8, 4), 2.0))  # the average
    assert torch.equal(actor["obs_normalizer._mean"], torch.full((1, 4), 2.0))
    assert actor["obs_normalizer.count"].item() == 3  # an integer: the donor's
    out, _ = graft.graft(_ckpt(1.0), _ckpt(3.0), ["output"], blend=1.5)
    assert torch.equal(out["actor_state_dict"]["mlp.10.bias"], torch.full((2,), 4.0))  # past B
    assert torch.equal(out["actor_state_dict"]["mlp.0.bias"], torch.ones(8))


def test_cli_names_a_missing_checkpoint(load_tool, tmp_path, capsys):
    graft = load_tool("graft_actor")
    torch.save(_ckpt(1.0), tmp_path / "a.pt")
    with pytest.raises(SystemExit) as exc:
        graft.main([str(tmp_path / "a.pt"), str(tmp_path / "nope.pt"), "--parts", "all",
                    "--out", str(tmp_path / "g.pt")])
    assert exc.value.code == 2
    assert "checkpoint not found" in capsys.readouterr().err
    assert not (tmp_path / "g.pt").exists()
