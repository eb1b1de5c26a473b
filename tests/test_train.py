"""Training end to end on Warp's CPU device: S1 two iterations, S2 resumed from it, checkpoints,
export; safe and clear checkpoint loading."""

from __future__ import annotations

import glob
import pickle
from pathlib import Path

import pytest
import torch

from badminton_rl.rl.checkpoint import CheckpointError, load_checkpoint
from badminton_rl.sim.robot_spec import robot_files_sha256
from badminton_rl.train import compose_config as compose_train


def _tags(log_dir: Path) -> set[str]:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    ev = EventAccumulator(str(log_dir))
    ev.Reload()
    return set(ev.Tags()["scalars"])


@pytest.fixture(scope="module")
def s1_run(tmp_path_factory, small_dataset_path):
    from badminton_rl.train import run

    out = tmp_path_factory.mktemp("s1")
    cfg = compose_train(["stage=s1", "num_envs=8", "device=cpu", "max_iterations=2",
                         f"env.dataset.path={small_dataset_path}", "env.dataset.n_raw=100000", "agent.num_steps_per_env=8"])
    summary = run(cfg, str(out))
    return out, summary


def test_s1_trains_and_logs_every_term(s1_run):
    out, summary = s1_run
    assert summary["iteration"] == 2
    assert (out / "model_last.pt").is_file()
    tags = _tags(out)
    from badminton_rl.envs.stage import build_stage

    stage = compose_train(["stage=s1"]).stage
    manager, _ = build_stage(stage, 1, "cpu", 0.02)
    for term in manager.term_names:
        assert f"Reward_step/{term}" in tags, term
    assert "Perf/env_steps_per_s" in tags and "Hit/count" in tags


def test_s2_resumes_from_s1(s1_run, tmp_path, small_dataset_path):
    from badminton_rl.train import run

    out, _ = s1_run
    cfg = compose_train(["stage=s2", "num_envs=8", "device=cpu", "max_iterations=1",
                         f"env.dataset.path={small_dataset_path}", "env.dataset.n_raw=100000", "agent.num_steps_per_env=8",
                         f"resume={out / 'model_last.pt'}"])
    summary = run(cfg, str(tmp_path))
    assert summary["iteration"] == 3
    data = load_checkpoint(tmp_path / "model_last.pt")
    stages = data["infos"]["stages"]
    assert [s["stage"] for s in stages] == ["s1", "s2"]
    assert [s["iterations"] for s in stages] == [2, 1]
    assert stages[-1]["robot_sha256"] == robot_files_sha256()  # the robot it trained on
    assert data["infos"]["env"]["curriculum"] is not None
    assert "Curriculum/sigma_p" in _tags(tmp_path)


def test_the_loop_wall_clock_is_counted_and_continued_on_resume(s1_run, tmp_path,
                                                                small_dataset_path):
    """wall_seconds holds the loop's whole wall clock (train_seconds leaves logging, checkpoint
    writes and a shared card's waits out), summed over resumes; a checkpoint from before the
    count starts it at its own iteration, its past counted by the loop's timers."""
    from badminton_rl.rl.checkpoint import save_atomic
    from badminton_rl.train import run

    out, summary = s1_run
    first = load_checkpoint(out / "model_last.pt")["infos"]
    assert first["wall_from_iter"] == 0
    assert first["wall_seconds"] >= first["train_seconds"] > 0.0
    assert summary["wall_seconds"] == pytest.approx(first["wall_seconds"])
    base = ["stage=s1", "num_envs=8", "device=cpu", "max_iterations=1",
            f"env.dataset.path={small_dataset_path}", "env.dataset.n_raw=100000",
            "agent.num_steps_per_env=8"]
    run(compose_train(base + [f"resume={out / 'model_last.pt'}"]), str(tmp_path / "a"))
    resumed = load_checkpoint(tmp_path / "a" / "model_last.pt")["infos"]
    assert resumed["wall_from_iter"] == 0
    assert resumed["wall_seconds"] > first["wall_seconds"]
    assert resumed["wall_seconds"] - first["wall_seconds"] >= (
        resumed["train_seconds"] - first["train_seconds"])
    old = load_checkpoint(out / "model_last.pt")  # as written before the count existed
    del old["infos"]["wall_seconds"], old["infos"]["wall_from_iter"]
    save_atomic(old, tmp_path / "old.pt")
    run(compose_train(base + [f"resume={tmp_path / 'old.pt'}"]), str(tmp_path / "b"))
    fromold = load_checkpoint(tmp_path / "b" / "model_last.pt")["infos"]
    assert fromold["wall_from_iter"] == 2
    assert fromold["wall_seconds"] - first["train_seconds"] >= (
        fromold["train_seconds"] - first["train_seconds"]) > 0.0


def _with_last_stage(run_dir: Path, dest: Path, **fields) -> Path:
    """A copy of the run's checkpoint whose last stage record says ``fields`` (another robot,
    another card)."""
    from badminton_rl.rl.checkpoint import save_atomic

    data = load_checkpoint(run_dir / "model_last.pt")
    data["infos"]["stages"][-1].update(fields)
    save_atomic(data, dest)
    return dest


def test_resume_on_changed_robot_files_starts_a_new_stage_record(s1_run, tmp_path,
                                                                 small_dataset_path, capsys):
    from badminton_rl.train import run

    old = _with_last_stage(s1_run[0], tmp_path / "old_robot.pt", robot_sha256="0123456789abcdef")
    cfg = compose_train(["stage=s1", "num_envs=8", "device=cpu", "max_iterations=1",
                         f"env.dataset.path={small_dataset_path}", "env.dataset.n_raw=100000",
                         "agent.num_steps_per_env=8", f"resume={old}"])
    run(cfg, str(tmp_path / "run"))
    assert "trained on robot files 0123456789abcdef" in capsys.readouterr().out
    stages = load_checkpoint(tmp_path / "run" / "model_last.pt")["infos"]["stages"]
    assert [(s["stage"], s["iterations"]) for s in stages] == [("s1", 2), ("s1", 1)]
    assert [s["robot_sha256"] for s in stages] == ["0123456789abcdef", robot_files_sha256()]


def test_a_run_resumed_from_a_graft_passes_its_record_on(s1_run, tmp_path, small_dataset_path):
    from badminton_rl.train import run

    ck = load_checkpoint(s1_run[0] / "model_last.pt")
    assert ck["infos"]["graft"] is None  # trained, no graft upstream
    ck["infos"]["graft"] = {"blend": 0.5, "donor_stages": [{"stage": "s1", "seconds": 9.0}]}
    torch.save(ck, tmp_path / "soup.pt")
    run(compose_train(["stage=s1", "num_envs=8", "device=cpu", "max_iterations=1",
                       f"env.dataset.path={small_dataset_path}", "env.dataset.n_raw=100000",
                       "agent.num_steps_per_env=8", f"resume={tmp_path / 'soup.pt'}"]),
        str(tmp_path / "run"))
    infos = load_checkpoint(tmp_path / "run" / "model_last.pt")["infos"]
    assert infos["graft"] == ck["infos"]["graft"]


def test_resume_on_another_card_or_world_count_starts_a_new_stage_record(s1_run, tmp_path,
                                                                        small_dataset_path, capsys):
    from badminton_rl.train import run

    out, _ = s1_run
    other = _with_last_stage(out, tmp_path / "other_card.pt", device="NVIDIA H200")
    base = ["stage=s1", "device=cpu", "max_iterations=1", f"env.dataset.path={small_dataset_path}",
            "env.dataset.n_raw=100000", "agent.num_steps_per_env=8"]
    run(compose_train(base + ["num_envs=8", f"resume={other}"]), str(tmp_path / "card"))
    assert "ran on NVIDIA H200 with 8 worlds, this run on cpu with 8" in capsys.readouterr().out
    stages = load_checkpoint(tmp_path / "card" / "model_last.pt")["infos"]["stages"]
    assert [(s["stage"], s["device"], s["iterations"]) for s in stages] == [
        ("s1", "NVIDIA H200", 2), ("s1", "cpu", 1)]
    # the same card with another world count splits too; the same card and count continue
    run(compose_train(base + ["num_envs=4", f"resume={out / 'model_last.pt'}"]), str(tmp_path / "n"))
    stages = load_checkpoint(tmp_path / "n" / "model_last.pt")["infos"]["stages"]
    assert [(s["num_envs"], s["iterations"]) for s in stages] == [(8, 2), (4, 1)]
    run(compose_train(base + ["num_envs=8", f"resume={out / 'model_last.pt'}"]), str(tmp_path / "s"))
    stages = load_checkpoint(tmp_path / "s" / "model_last.pt")["infos"]["stages"]
    assert [(s["num_envs"], s["start_iteration"], s["iterations"]) for s in stages] == [(8, 0, 3)]


def test_resume_gives_identical_actions_and_iteration(s1_run, small_dataset_path):
    from badminton_rl.envs.badminton import BadmintonEnv
    from badminton_rl.envs.config import env_config_from_hydra
    from badminton_rl.rl.runner import BadmintonRunner
    from badminton_rl.train import agent_cfg

    out, _ = s1_run
    cfg = compose_train(["stage=s1", "num_envs=4", "device=cpu",
                         f"env.dataset.path={small_dataset_path}", "env.dataset.n_raw=100000"])
    env = BadmintonEnv(env_config_from_hydra(cfg))
    obs = env.get_observations()
    runners = []
    for _ in range(2):
        r = BadmintonRunner(env, agent_cfg(cfg), log_dir=None, device="cpu")
        r.load(str(out / "model_last.pt"))
        runners.append(r)
    a0 = runners[0].get_inference_policy()(obs)
    a1 = runners[1].get_inference_policy()(obs)
    assert torch.equal(a0, a1)
    assert runners[0].current_learning_iteration == runners[1].current_learning_iteration == 2
    saved = load_checkpoint(out / "model_last.pt")
    o0 = runners[0].alg.optimizer.state_dict()["state"]
    k = next(iter(o0))
    assert torch.equal(o0[k]["exp_avg"], saved["optimizer_state_dict"]["state"][k]["exp_avg"])


def test_export_matches_eager_actor(s1_run, tmp_path):
    from badminton_rl.rl.export import actor_from_checkpoint, export

    out, _ = s1_run
    meta = export(out / "model_last.pt", tmp_path)
    jit = torch.jit.load(str(tmp_path / "policy.pt"))
    actor = actor_from_checkpoint(load_checkpoint(out / "model_last.pt"))
    x = torch.randn(16, meta["obs_sizes"]["policy"])
    from tensordict import TensorDict

    eager = actor(TensorDict({"policy": x}, batch_size=[16]))
    assert torch.allclose(jit(x), eager, atol=1e-5)
    assert meta["joint_names"][0] == "left_hip_pitch" and len(meta["joint_names"]) == 21
    assert meta["action_scale"] == 0.25
    assert sum(d for _, d in meta["actor_layout"]) == meta["obs_sizes"]["policy"]
    assert meta["pd_gains"]["left_knee"] == [50.0, 10.0]
    assert (tmp_path / "checkpoint.pt").stat().st_size < 16 * 2**20


def test_truncated_checkpoint_clear_error(s1_run, tmp_path):
    out, _ = s1_run
    raw = (out / "model_last.pt").read_bytes()
    bad = tmp_path / "truncated.pt"
    bad.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(CheckpointError, match="truncated or corrupt"):
        load_checkpoint(bad)
    garbage = tmp_path / "garbage.pt"
    garbage.write_bytes(b"not a checkpoint at all")
    with pytest.raises(CheckpointError, match="truncated or corrupt"):
        load_checkpoint(garbage)
    with pytest.raises(CheckpointError, match="not found"):
        load_checkpoint(tmp_path / "missing.pt")
    with pytest.raises(CheckpointError, match="folder without a model_last.pt"):
        load_checkpoint(tmp_path)


def test_a_run_folder_loads_as_its_last_checkpoint(s1_run):
    out, summary = s1_run
    assert load_checkpoint(out)["iter"] == summary["iteration"] == 2


class _Evil:
    def __reduce__(self):
        return (Path.touch, (Path("/tmp/badminton_rl_pwned"),))


def test_checkpoint_never_executes_code(tmp_path):
    p = tmp_path / "evil.pt"
    torch.save({"actor_state_dict": {}, "payload": _Evil()}, p, pickle_module=pickle)
    Path("/tmp/badminton_rl_pwned").unlink(missing_ok=True)
    with pytest.raises(CheckpointError):
        load_checkpoint(p)
    assert not Path("/tmp/badminton_rl_pwned").exists()


def test_obs_size_mismatch_refused(s1_run, small_dataset_path):
    from badminton_rl.envs.badminton import BadmintonEnv
    from badminton_rl.envs.config import env_config_from_hydra
    from badminton_rl.rl.runner import BadmintonRunner
    from badminton_rl.train import agent_cfg

    out, _ = s1_run
    cfg = compose_train(["stage=s1", "num_envs=2", "device=cpu", "obs.long_history=10",
                         f"env.dataset.path={small_dataset_path}", "env.dataset.n_raw=100000"])
    env = BadmintonEnv(env_config_from_hydra(cfg))
    r = BadmintonRunner(env, agent_cfg(cfg), log_dir=None, device="cpu")
    with pytest.raises(CheckpointError, match=r"size 1662.*size 1032"):
        r.load(str(out / "model_last.pt"))


def test_no_stray_temp_files(s1_run):
    out, _ = s1_run
    assert not glob.glob(str(out / ".*.tmp"))


@pytest.mark.gpu
@pytest.mark.parametrize("stage", ["s2", "s3"])
def test_training_on_a_gpu_with_graphs_and_the_sync_free_loop(tmp_path, small_dataset_path, stage):
    """The GPU path end to end: captured env step, on-device NaN flags and episode stats, our
    Gaussian; S3 adds randomisation, pushes and observation noise (random numbers in graphs)."""
    from badminton_rl.train import run

    cfg = compose_train([f"stage={stage}", "num_envs=256", "device=cuda", "max_iterations=3",
                         f"env.dataset.path={small_dataset_path}", "env.dataset.n_raw=100000"])
    summary = run(cfg, str(tmp_path))
    assert summary["iteration"] == 3
    data = load_checkpoint(tmp_path / "model_last.pt")
    for v in data["actor_state_dict"].values():
        assert torch.isfinite(v).all()
    tags = _tags(tmp_path)
    # a fresh policy falls within the 72 steps, so finished episodes reach the logger's buffers
    assert {"Perf/env_steps_per_s", "Train/mean_reward", "Episode/falls_per_episode"} <= tags
    # a resumed run warms up and captures its PPO update graph again (session 4's H100 chunk
    # stopped here: the loaded optimizer flags were not capturable)
    cfg = compose_train([f"stage={stage}", "num_envs=256", "device=cuda", "max_iterations=3",
                         f"resume={tmp_path / 'model_last.pt'}",
                         f"env.dataset.path={small_dataset_path}", "env.dataset.n_raw=100000"])
    assert run(cfg, str(tmp_path / "resumed"))["iteration"] == 6


def test_tf32_switch_follows_the_config():
    from badminton_rl.train import apply_backend_flags

    try:
        apply_backend_flags(compose_train([]))  # the default: on
        assert torch.backends.cuda.matmul.allow_tf32 and torch.backends.cudnn.allow_tf32
        apply_backend_flags(compose_train(["tf32=false"]))
        assert not torch.backends.cuda.matmul.allow_tf32 and not torch.backends.cudnn.allow_tf32
    finally:  # torch's defaults
        torch.backends.cuda.matmul.allow_tf32 = False
        torch.backends.cudnn.allow_tf32 = True
