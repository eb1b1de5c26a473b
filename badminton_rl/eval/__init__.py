"""Evaluation and experiments: hit statistics of a policy on held-out targets."""

from __future__ import annotations

__all__ = ["held_out_env", "held_out_overrides"]


def held_out_overrides(seed: int = 1, n_raw: int = 2_000_000) -> list[str]:
    """Hydra overrides for the held-out hit targets: a dataset generated with another seed than
    training's (0), cached in ``data/`` under its own name."""
    return [f"env.dataset.seed={seed}", f"env.dataset.n_raw={n_raw}",
            f"env.dataset.path=data/targets_seed{seed}_n{n_raw}.pt"]


def held_out_env(stage: str, num_envs: int, device: str, overrides=()):
    """A :class:`~badminton_rl.envs.badminton.BadmintonEnv` under ``stage``'s conditions on the
    held-out targets (``overrides``: more Hydra overrides of ``conf/train.yaml``, applied last)."""
    from badminton_rl.envs.badminton import BadmintonEnv
    from badminton_rl.envs.config import env_config_from_hydra
    from badminton_rl.train import compose_config

    cfg = compose_config([f"stage={stage}", f"num_envs={num_envs}", f"device={device}",
                          *held_out_overrides(), *overrides])
    return BadmintonEnv(env_config_from_hydra(cfg))
