"""Evaluation and experiments: hit statistics of a policy on held-out targets."""

from __future__ import annotations

import argparse

__all__ = ["held_out_env", "held_out_overrides", "study_env_and_policy", "study_parser"]


def held_out_overrides(seed: int = 1, n_raw: int = 2_000_000) -> list[str]:
    """Hydra overrides for the held-out hit targets: a dataset generated with another seed than
    training's (0), cached in ``data/`` under its own name, drawn in its own mix (no fast moves
    favoured, whatever the training config says)."""
    return [f"env.dataset.seed={seed}", f"env.dataset.n_raw={n_raw}",
            f"env.dataset.path=data/targets_seed{seed}_n{n_raw}.pt",
            "env.schedule.fast_move_share=0.0"]


def held_out_env(stage: str, num_envs: int, device: str, overrides=()):
    """A :class:`~badminton_rl.envs.badminton.BadmintonEnv` under ``stage``'s conditions on the
    held-out targets (``overrides``: more Hydra overrides of ``conf/train.yaml``, applied last)."""
    from badminton_rl.envs.badminton import BadmintonEnv
    from badminton_rl.envs.config import env_config_from_hydra
    from badminton_rl.train import compose_config

    cfg = compose_config([f"stage={stage}", f"num_envs={num_envs}", f"device={device}",
                          *held_out_overrides(), *overrides])
    return BadmintonEnv(env_config_from_hydra(cfg))


def study_parser(description: str, *, worlds: int, stage: str = "s2") -> argparse.ArgumentParser:
    """The command line that the held-out studies in ``tools/`` share: ``--policy`` (a TorchScript
    export), ``--worlds``, ``--device``, ``--stage`` (whose conditions) and Hydra overrides of
    ``conf/train.yaml`` (positional). A tool adds its own options, then parses."""
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--policy", default="policies/target_known/policy.pt",
                    help="a TorchScript export, or the folder export wrote")
    ap.add_argument("--worlds", type=int, default=worlds)
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--stage", default=stage)
    ap.add_argument("overrides", nargs="*", help="Hydra overrides of conf/train.yaml")
    return ap


def study_env_and_policy(a: argparse.Namespace):
    """The held-out env and the loaded policy (on the env's device) for a parsed
    :func:`study_parser` command line; a missing policy file is a clear error before the env
    is built."""
    import torch

    from badminton_rl.rl.export import policy_file

    path = policy_file(a.policy)
    env = held_out_env(a.stage, a.worlds, a.device, a.overrides)
    return env, torch.jit.load(str(path), map_location=env.device).eval()
