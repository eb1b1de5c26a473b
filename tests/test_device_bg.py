"""tools/device_bg.sh on this machine (Warp's CPU device): a detached run outlives the shell that
started it, collect brings back its newest checkpoint, events and log, stop ends it."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "tools" / "device_bg.sh"


def _bg(*args: str, env: dict) -> str:
    out = subprocess.run(["bash", str(SCRIPT), *args], check=False, cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stdout + out.stderr
    return out.stdout


@pytest.fixture
def bg_env(tmp_path, small_dataset_path):
    env = dict(os.environ, RUNS_DIR=str(tmp_path / "runs"), OUT=str(tmp_path / "out"),
               DEVICE="cpu", PYTHON=sys.executable, NUM_ENVS="4", SAVE_INTERVAL="1")
    # no $OUT folder made here: collect makes it (the device machine's exists, a dry run's may not)
    return env, [f"env.dataset.path={small_dataset_path}", "env.dataset.n_raw=100000",
                 "agent.num_steps_per_env=4"]


def test_a_detached_run_is_collected_after_its_shell_has_gone(bg_env, tmp_path, load_tool):
    env, data = bg_env
    # start returns at once; the run goes on in its own process session
    said = _bg("start", "A", "s1", "10", "", *data, "max_iterations=3", env=env)
    assert "started A" in said
    # returns as soon as the run has ended; AVERAGE_FROM adds the mean of its actors from 2 on
    said = _bg("collect", "300", "A", env=dict(env, AVERAGE_FROM="2"))
    assert "A: ended, rc 0" in said, said
    out = tmp_path / "out"
    ck = torch.load(out / "A_model_last.pt", map_location="cpu", weights_only=True)
    assert ck["iter"] == 3
    mean = torch.load(out / "A_mean.pt", map_location="cpu", weights_only=True)
    assert "mean of 2 actors" in said and mean["infos"]["graft"]["iters"] == [2, 3]
    runs = tmp_path / "runs" / "A"
    two = [torch.load(runs / f, map_location="cpu", weights_only=True)["actor_state_dict"]
           for f in ("model_2.pt", "model_last.pt")]
    w = "mlp.0.weight"
    assert torch.allclose(mean["actor_state_dict"][w], (two[0][w] + two[1][w]) / 2)
    # AVERAGE_LAST=K: the newest K of the run's checkpoints (a window that moves with the run)
    said = _bg("collect", "10", "A", env=dict(env, OUT=str(tmp_path / "last"), AVERAGE_LAST="3"))
    last3 = torch.load(tmp_path / "last" / "A_mean.pt", map_location="cpu", weights_only=True)
    assert "mean of 3 actors" in said and last3["infos"]["graft"]["iters"] == [1, 2, 3], said
    assert list(out.glob("A_events.out.tfevents.*")) and (out / "train_A.log").is_file()
    # the log holds what the events hold (tools/plot_curves.py reads it when events are lost)
    pc = load_tool("plot_curves")
    from_log = pc.read_scalars([str(out / "train_A.log")])
    from_events = pc.read_scalars([str(p) for p in out.glob("A_events.out.tfevents.*")])
    unprinted = {"Loss/learning_rate", "Perf/collection_time", "Perf/learning_time",
                 "Train/mean_reward/time", "Train/mean_episode_length/time"}
    assert set(from_events) - set(from_log) <= unprinted and set(from_log) <= set(from_events)
    assert sum(bool(v) for v in from_log.values()) > 20
    for t in from_log:
        assert [s for s, _ in from_log[t]] == [s for s, _ in from_events[t]], t
        for (_, a), (_, b) in zip(from_log[t], from_events[t]):
            assert a == pytest.approx(b, abs=0.006, rel=1e-3), t  # printed to 2-4 decimals
    # KEEP_ITER copies one iteration's checkpoint; PACK_LOGS puts logs and events in one file
    packed_out = tmp_path / "packed"
    said = _bg("collect", "10", "A", env=dict(env, OUT=str(packed_out), KEEP_ITER="2",
                                              PACK_LOGS="1"))
    assert "packed 2 logs and event files" in said, said
    assert torch.load(packed_out / "A_model_2.pt", map_location="cpu",
                      weights_only=True)["iter"] == 2
    assert sorted(p.name for p in packed_out.iterdir()) == ["A_model_2.pt", "A_model_last.pt",
                                                            "logs.tgz"]
    import tarfile
    with tarfile.open(packed_out / "logs.tgz") as tar:
        names = tar.getnames()
    assert "train_A.log" in names and any(n.startswith("A_events.out.tfevents.") for n in names)
    # a log or events file over GZIP_OVER bytes comes back gzipped (the tool's 16 MiB limit)
    gz_out = tmp_path / "gz"
    said = _bg("collect", "10", "A", env=dict(env, OUT=str(gz_out), GZIP_OVER="1"))
    assert "gzipped train_A.log" in said and "gzipped A_events.out.tfevents." in said, said
    assert not list(gz_out.glob("*.log")) and not list(gz_out.glob("*tfevents*[0-9]"))
    import gzip
    log_text = gzip.decompress((gz_out / "train_A.log.gz").read_bytes())
    assert log_text == (tmp_path / "runs" / "A.log").read_bytes()
    (ev,) = (tmp_path / "runs" / "A").glob("events.out.tfevents.*")
    assert gzip.decompress((gz_out / f"A_{ev.name}.gz").read_bytes()) == ev.read_bytes()
    # the folder is the label's: a second start with the same label is refused
    again = subprocess.run(["bash", str(SCRIPT), "start", "A", "s1", "1"], check=False, cwd=ROOT,
                           env=env, capture_output=True, text=True, timeout=60)
    assert again.returncode == 2 and "exists" in again.stdout


def test_collect_while_running_takes_the_newest_checkpoint_and_stop_ends_the_run(bg_env, tmp_path):
    env, data = bg_env
    _bg("start", "B", "s1", "10", "", *data, env=env)
    runs = tmp_path / "runs" / "B"
    deadline = time.time() + 300
    while len(list(runs.glob("model_[0-9]*.pt"))) < 2 and time.time() < deadline:
        time.sleep(2)
    said = _bg("collect", "1", "B", env=env)
    assert "B: running" in said, said
    newest = max(int(p.stem.split("_")[1]) for p in runs.glob("model_[0-9]*.pt"))
    ck = torch.load(tmp_path / "out" / "B_model_last.pt", map_location="cpu", weights_only=True)
    assert ck["iter"] >= 2 and ck["iter"] <= newest
    assert "stopped B" in _bg("stop", "B", env=env)
    deadline = time.time() + 60
    while "running" in (said := _bg("collect", "1", "B", env=env)) and time.time() < deadline:
        time.sleep(1)
    assert "B: gone" in said, said


def test_a_run_that_fails_before_its_first_iteration_is_still_reported(bg_env, tmp_path):
    env, _ = bg_env
    _bg("start", "C", "no_such_stage", "1", env=env)  # Hydra fails at once: no iteration logged
    said = _bg("collect", "120", "C", "D", env=env)  # every label reported, the unknown one too
    assert "C: ended, rc 1; at iteration ?; checkpoint none yet" in said, said
    assert "D: no such run" in said
    assert (tmp_path / "out" / "train_C.log").is_file()


def test_a_run_started_after_another_resumes_from_its_end(bg_env, tmp_path):
    env, data = bg_env
    _bg("start", "F", "s1", "10", "", *data, "max_iterations=2", env=env)
    said = _bg("start", "G", "s2", "10", "", *data, "max_iterations=1",
               env=dict(env, AFTER="F"))
    assert "waits for F to end" in said, said
    said = _bg("collect", "400", "F", "G", env=env)
    assert "F: ended, rc 0" in said and "G: ended, rc 0" in said, said
    g = torch.load(tmp_path / "out" / "G_model_last.pt", map_location="cpu", weights_only=True)
    f = torch.load(tmp_path / "runs" / "F" / "model_last.pt", map_location="cpu",
                   weights_only=True)
    assert f["iter"] == 2 and g["iter"] == 3  # G went on from F's end, one more iteration
    assert [s["stage"] for s in g["infos"]["stages"]] == ["s1", "s2"]
    # a run after one that failed trains nothing and says why; AFTER with RESUME is refused
    _bg("start", "H", "no_such_stage", "1", env=env)
    _bg("start", "I", "s1", "1", "", *data, env=dict(env, AFTER="H"))
    said = _bg("collect", "120", "H", "I", env=env)
    assert "H: ended, rc 1" in said and "I: ended, rc 3" in said, said
    assert "nothing trained" in (tmp_path / "runs" / "I.log").read_text()
    assert "AFTER: " in said and "nothing trained" in said  # collect prints the reason
    # a run stopped (no exit status) ends the wait too, and a start AFTER it is refused
    _bg("start", "K", "s1", "10", "", *data, env=env)
    _bg("start", "M", "s1", "1", "", *data, env=dict(env, AFTER="K"))
    assert "stopped K" in _bg("stop", "K", env=env)
    said = _bg("collect", "120", "M", env=env)
    assert "M: ended, rc 3" in said and "gone without an exit status" in said, said
    late = subprocess.run(["bash", str(SCRIPT), "start", "N", "s1", "1", ""], check=False,
                          cwd=ROOT, env=dict(env, AFTER="K"), capture_output=True, text=True,
                          timeout=60)
    assert late.returncode == 2 and "gone without an exit status" in late.stdout
    both = subprocess.run(["bash", str(SCRIPT), "start", "J", "s1", "1", "x.pt"], check=False,
                          cwd=ROOT, env=dict(env, AFTER="F"), capture_output=True, text=True,
                          timeout=60)
    assert both.returncode == 2 and "give no RESUME" in both.stdout


def test_a_missing_resume_checkpoint_is_refused_before_anything_starts(bg_env, tmp_path):
    env, _ = bg_env
    out = subprocess.run(["bash", str(SCRIPT), "start", "E", "s3", "1", "no/such/model.pt"],
                         check=False, cwd=ROOT, env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "resume checkpoint not found: no/such/model.pt" in out.stdout
    assert not (tmp_path / "runs" / "E").exists()
