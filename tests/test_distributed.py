"""torchrun with 2 gloo processes on CPU: the multi-GPU code path, tested without GPUs."""

from __future__ import annotations

import os
import subprocess
import sys

import torch


def test_two_gloo_processes_keep_identical_weights(tmp_path, small_dataset_path):
    dump = tmp_path / "weights"
    env = dict(os.environ, BADMINTON_RL_DUMP_WEIGHTS=str(dump), OMP_NUM_THREADS="1")
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node=2",
           "-m", "badminton_rl.train", "stage=s1", "device=cpu", "num_envs=2",
           "max_iterations=2", "agent.num_steps_per_env=4", f"env.dataset.path={small_dataset_path}", "env.dataset.n_raw=100000",
           f"hydra.run.dir={tmp_path / 'run'}"]
    proc = subprocess.run(cmd, check=False, env=env, capture_output=True, text=True,
                          timeout=900)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    for it in (1, 2):
        w0 = torch.load(dump / f"rank0_it{it}.pt", weights_only=True)
        w1 = torch.load(dump / f"rank1_it{it}.pt", weights_only=True)
        assert w0.keys() == w1.keys()
        for k in w0:
            assert torch.equal(w0[k], w1[k]), f"iteration {it}: {k} differs between ranks"
    # the weights did change between updates (a real update happened on both ranks)
    a = torch.load(dump / "rank0_it1.pt", weights_only=True)
    b = torch.load(dump / "rank0_it2.pt", weights_only=True)
    assert any(not torch.equal(a[k], b[k]) for k in a)
    # rank 0 alone writes checkpoints
    assert (tmp_path / "run" / "model_last.pt").is_file()
