"""Checkpoint files: atomic writes and safe, clearly failing reads.

A checkpoint is a ``torch.save`` dict of tensors and plain containers only; it is read with
``torch.load(weights_only=True)``, so loading never executes code from the file. Writes go to a
temporary file in the same folder followed by ``os.replace``: a run killed mid-write leaves the
previous checkpoint intact, never a truncated one.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import torch

from badminton_rl.fileio import torch_save_atomic

FORMAT = "badminton_rl.checkpoint/1"
LAST_NAME = "model_last.pt"  # what a training run writes last into its folder


class CheckpointError(RuntimeError):
    """A checkpoint file is missing, truncated, corrupt, or does not fit this model."""


def save_atomic(obj: Any, path: str | os.PathLike) -> Path:
    return torch_save_atomic(obj, path)


def load_checkpoint(path: str | os.PathLike, map_location: str | torch.device = "cpu") -> dict:
    """Read a checkpoint with ``weights_only=True``; errors name the file and the problem.

    A run folder (``hydra.run.dir`` of a training run) stands for its ``LAST_NAME``."""
    path = Path(path)
    if path.is_dir():
        if not (path / LAST_NAME).is_file():
            raise CheckpointError(f"{path} is a folder without a {LAST_NAME} (not a run folder?)")
        path = path / LAST_NAME
    if not path.is_file():
        raise CheckpointError(f"checkpoint not found: {path}")
    if path.stat().st_size == 0:
        raise CheckpointError(f"checkpoint {path} is empty (0 bytes): truncated write?")
    try:
        data = torch.load(path, map_location=map_location, weights_only=True)
    except Exception as exc:  # noqa: BLE001 - any failure here means an unusable file
        raise CheckpointError(
            f"checkpoint {path} is truncated or corrupt, or holds objects other than tensors "
            f"and plain containers ({type(exc).__name__}: {str(exc).splitlines()[0][:200]})"
        ) from None
    if not isinstance(data, dict) or "actor_state_dict" not in data:
        raise CheckpointError(f"{path} is not a policy checkpoint (no actor_state_dict)")
    return data


def check_obs_sizes(data: dict, sizes: dict[str, int], path: str | os.PathLike) -> None:
    """Refuse a checkpoint whose observation sizes differ from this env's, naming both."""
    saved = (data.get("infos") or {}).get("obs_sizes")
    if saved is None:
        return
    for group, n in sizes.items():
        if group in saved and int(saved[group]) != int(n):
            raise CheckpointError(
                f"checkpoint {path} was trained with a {group!r} observation of size "
                f"{int(saved[group])}, but this env produces size {int(n)} "
                "(different obs variant or history lengths?)")
