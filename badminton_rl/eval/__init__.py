"""Evaluation and experiments: hit statistics of a policy on held-out targets."""

from __future__ import annotations

__all__ = ["held_out_overrides"]


def held_out_overrides(seed: int = 1, n_raw: int = 2_000_000) -> list[str]:
    """Hydra overrides for the held-out hit targets: a dataset generated with another seed than
    training's (0), cached in ``data/`` under its own name."""
    return [f"env.dataset.seed={seed}", f"env.dataset.n_raw={n_raw}",
            f"env.dataset.path=data/targets_seed{seed}_n{n_raw}.pt"]
