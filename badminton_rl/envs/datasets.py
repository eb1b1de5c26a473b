"""Where the env's hit targets come from: a saved dataset file, or one generated on first use."""

from __future__ import annotations

from pathlib import Path

from badminton_rl.envs.config import DatasetConfig
from badminton_rl.shuttle.dataset import TargetDataset, generate
from badminton_rl.sim.simulator import resolve_path


def load_or_generate(cfg: DatasetConfig) -> TargetDataset:
    """Load ``cfg.path`` if it exists; otherwise generate with ``cfg`` and save it there."""
    path = resolve_path(cfg.path) if cfg.path else None
    if path is not None and path.exists():
        ds = TargetDataset.load(path)
        want = {"seed": cfg.seed, "raw_count": cfg.n_raw,
                "alpha_range": list(cfg.alpha_range) if cfg.alpha_range else None}
        have = {k: ds.meta.get(k) for k in want}
        if have["alpha_range"] is not None:
            have["alpha_range"] = list(have["alpha_range"])
        if have != want:
            raise ValueError(f"dataset file {path} was generated with {have}, but the config "
                             f"asks for {want}: delete the file to regenerate it, or point "
                             "env.dataset.path elsewhere")
        return ds
    print(f"[badminton_rl] generating hit targets: {cfg.n_raw:,} raw flights, seed {cfg.seed}"
          + (f" -> {path}" if path else ""), flush=True)
    ds = generate(n_raw=cfg.n_raw, seed=cfg.seed, alpha_range=cfg.alpha_range, progress=True)
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        ds.save(path)
    return ds
