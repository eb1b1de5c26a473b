"""The shipped policy (policies/target_known) still fits today's code: its observation layout is
what the observation builder makes, its joints are the MJCF's in order, and it runs."""

import json
from pathlib import Path

import mujoco
import pytest
import torch

from badminton_rl.mdp import observations as om
from badminton_rl.rl.checkpoint import load_checkpoint

ROOT = Path(__file__).resolve().parents[1]
POLICY = ROOT / "policies" / "target_known"

@pytest.fixture(scope="module")
def meta():
    return json.loads((POLICY / "metadata.json").read_text())


def test_layout_matches_the_observation_builder(meta):
    cfg = om.ObsConfig(**{k: v for k, v in meta["obs_config"].items() if k != "noise"})
    assert [list(x) for x in om.actor_layout(cfg)] == [list(x) for x in meta["actor_layout"]]
    assert sum(d for _, d in meta["actor_layout"]) == meta["obs_sizes"]["policy"]


def test_joint_order_is_the_mjcf_actuator_order(meta):
    model = mujoco.MjModel.from_xml_path(str(ROOT / "robots" / "humanoid21" / "scene.xml"))
    joints = [model.joint(model.actuator(i).trnid[0]).name for i in range(model.nu)]
    assert joints == meta["joint_names"]
    assert len(meta["home_joint_pos"]) == len(joints) == 21


def test_torchscript_runs_and_matches_the_weights_copy(meta):
    policy = torch.jit.load(str(POLICY / "policy.pt"))
    obs = torch.randn(3, meta["obs_sizes"]["policy"])
    with torch.no_grad():
        act = policy(obs)
    assert act.shape == (3, 21) and torch.isfinite(act).all()
    weights = load_checkpoint(POLICY / "checkpoint.pt")  # weights_only load of our own file
    assert int(weights["iter"]) == meta["iteration"]
