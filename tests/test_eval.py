"""``badminton_rl.eval``: the hit report on a few CPU worlds (structure, counting, bad input)."""

from __future__ import annotations

import pytest
import torch

from badminton_rl.eval.hits import evaluate, success_split


class _Zero(torch.nn.Module):
    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return torch.zeros(obs.shape[0], 21)


def test_report_counts_whole_episodes(make_env):
    # the home PD targets alone do not hold the robot up: every world falls within ~2 s, so
    # the run goes on until each world has ended an episode
    env = make_env(3, ("stage=s3",))
    rep = evaluate(env, torch.jit.script(_Zero()), n_targets=1, max_steps=400, progress=False)
    assert rep["worlds_with_an_ended_episode"] == 3
    assert rep["episodes_ended"] >= 3 and rep["falls"] <= rep["episodes_ended"]
    assert 0.0 <= rep["falls_per_episode"] <= 1.0
    assert 0 <= rep["falls_after_last_instant"] <= rep["falls"]
    assert rep["env_steps"] % 3 == 0 and rep["env_steps"] <= 400 * 3
    assert 0.0 <= rep["success_rate"] <= 1.0
    # the energy split: every joint once, the four groups cover all 21, and they add up
    by_joint, by_group = rep["energy_per_hit_by_joint_J"], rep["energy_per_hit_by_group_J"]
    assert list(by_joint) == list(env.info.joint_names) and len(by_joint) == 21
    assert sorted(by_group) == ["left_arm", "legs", "racket_arm", "waist"]
    assert rep["energy_per_hit_J"] > 0.0 and min(by_joint.values()) >= 0.0
    assert sum(by_group.values()) == pytest.approx(rep["energy_per_hit_J"], rel=1e-5)
    assert sum(by_joint.values()) == pytest.approx(rep["energy_per_hit_J"], rel=1e-5)
    assert by_group["racket_arm"] == pytest.approx(
        sum(v for k, v in by_joint.items() if k.startswith("right_") and "knee" not in k
            and not k.startswith(("right_hip", "right_ankle"))))
    if rep["targets"]:
        assert rep["position_error_m"]["mean"] >= 0.0
        assert 0.0 <= rep["normal_error_rad"]["max"] <= torch.pi + 1e-6


def test_missing_policy_file_is_a_clear_error(tmp_path):
    from badminton_rl.eval.__main__ import main

    with pytest.raises(SystemExit, match="policy file not found"):
        main(["--policy", str(tmp_path / "none.pt"), "--device", "cpu"])


def test_policy_file_takes_an_export_folder(tmp_path):
    from badminton_rl.rl.export import POLICY_NAME, policy_file

    with pytest.raises(SystemExit, match="policy file not found"):
        policy_file(tmp_path)  # a folder without a policy in it
    (tmp_path / POLICY_NAME).write_bytes(b"")
    assert policy_file(tmp_path) == tmp_path / POLICY_NAME
    assert policy_file(tmp_path / POLICY_NAME) == tmp_path / POLICY_NAME


def test_action_noise_is_seeded_and_zero_is_the_policy_itself():
    from badminton_rl.eval.hits import with_action_noise

    policy = lambda obs: torch.zeros(obs.shape[0], 21)
    assert with_action_noise(policy, 0.0) is policy
    obs = torch.zeros(4000, 5)
    a, b = with_action_noise(policy, 0.5, seed=3), with_action_noise(policy, 0.5, seed=3)
    first = a(obs)
    assert torch.equal(first, b(obs))  # the same seed: the same noise
    assert not torch.equal(first, a(obs))  # a new draw each step
    assert first.std().item() == pytest.approx(0.5, rel=0.02) and abs(first.mean().item()) < 0.01
    with pytest.raises(ValueError, match=">= 0"):
        with_action_noise(policy, -0.1)


def test_negative_action_noise_is_a_clear_error():
    from badminton_rl.eval.__main__ import main

    with pytest.raises(SystemExit, match="action-noise"):
        main(["--action-noise", "-1", "--device", "cpu"])


def test_robot_mismatch_warns_only_for_another_robot():
    from badminton_rl.eval.__main__ import robot_mismatch
    from badminton_rl.sim.robot_spec import robot_files_sha256

    assert robot_mismatch({}) is None  # no stage record: nothing to compare
    assert robot_mismatch({"stages": [{"stage": "s2"}]}) is None  # predates the record
    assert robot_mismatch({"stages": [{"robot_sha256": robot_files_sha256()}]}) is None
    msg = robot_mismatch({"stages": [{"robot_sha256": "0123456789abcdef"}]})
    assert msg is not None and "0123456789abcdef" in msg and robot_files_sha256() in msg


def test_success_split_names_the_bound_a_hit_misses():
    # hit 0 meets both bounds, 1 misses the position, 2 the normal, 3 both; the bounds are strict
    pe = torch.tensor([0.05, 0.12, 0.09, 0.30])
    oe = torch.tensor([0.10, 0.05, 0.25, 0.40])
    assert success_split(pe, oe) == {"success_rate": 0.25, "position_ok_rate": 0.5,
                                     "normal_ok_rate": 0.5}
    assert success_split(torch.tensor([0.10]), torch.tensor([0.0]))["success_rate"] == 0.0
    assert success_split(torch.zeros(0), torch.zeros(0))["success_rate"] == 0.0


def test_eval_holds_a_fixed_recovery_and_the_dataset_mix_that_the_user_can_override():
    import argparse

    from badminton_rl.eval.__main__ import eval_overrides
    from badminton_rl.train import compose_config

    a = argparse.Namespace(stage="s2", device="cpu", dataset_seed=1, dataset_raw=1000,
                           recovery_s=2.0, overrides=[])
    cfg = compose_config(eval_overrides(a, 4, "target_known"))
    assert cfg.env.schedule.recovery_s == 2.0 and cfg.obs.variant == "target_known"
    # the held-out targets come in their own mix, even after a config that favours fast moves
    from badminton_rl.eval import held_out_overrides
    trained = compose_config(["env.schedule.fast_move_share=0.3", *held_out_overrides()])
    assert cfg.env.schedule.fast_move_share == 0.0 == trained.env.schedule.fast_move_share
    a.overrides = ["env.schedule.recovery_s=1.0", "env.schedule.fast_move_share=0.3"]
    cfg = compose_config(eval_overrides(a, 4, None))
    assert cfg.env.schedule.recovery_s == 1.0 and cfg.env.schedule.fast_move_share == 0.3
    a.recovery_s = -1.0
    with pytest.raises(SystemExit, match="recovery-s"):
        eval_overrides(a, 4, None)
