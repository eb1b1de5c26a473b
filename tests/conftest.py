"""Shared fixtures: a small target dataset and env builders on Warp's CPU device."""

from __future__ import annotations

import os

import pytest
import torch

os.environ.setdefault("WARP_QUIET", "1")


@pytest.fixture(scope="session")
def small_dataset_path(tmp_path_factory):
    """A real generated dataset (100 k raw flights, ~10 k kept), saved once per session."""
    from badminton_rl.shuttle.dataset import generate

    path = tmp_path_factory.mktemp("data") / "targets_small.pt"
    generate(n_raw=100_000, seed=0, progress=False).save(path)
    return path


@pytest.fixture(scope="session")
def make_env(small_dataset_path):
    from badminton_rl.envs.badminton import BadmintonEnv
    from badminton_rl.envs.config import env_config_from_hydra
    from badminton_rl.train import compose_config

    def _make(num_envs: int = 4, overrides: tuple[str, ...] = (), device: str = "cpu"):
        cfg = compose_config([f"num_envs={num_envs}", f"device={device}",
                             f"env.dataset.path={small_dataset_path}", "env.dataset.n_raw=100000", *overrides])
        torch.manual_seed(0)
        return BadmintonEnv(env_config_from_hydra(cfg))

    return _make
