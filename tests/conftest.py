"""Shared fixtures: a small target dataset and env builders on Warp's CPU device."""

from __future__ import annotations

import importlib.util
import os
import sys
from pathlib import Path

import pytest
import torch

os.environ.setdefault("WARP_QUIET", "1")

TOOLS = Path(__file__).resolve().parents[1] / "tools"


@pytest.fixture(scope="session")
def load_tool():
    """``load_tool("name")``: the script ``tools/name.py`` as a module (tools/ is on the path
    while it loads, so a tool may import another one)."""
    def load(name: str):
        sys.path.insert(0, str(TOOLS))
        try:
            spec = importlib.util.spec_from_file_location(name, TOOLS / f"{name}.py")
            mod = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(mod)
        finally:
            sys.path.remove(str(TOOLS))
        return mod
    return load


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
