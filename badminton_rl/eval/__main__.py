"""``python -m badminton_rl.eval``: a policy on N held-out targets, JSON report.

    python -m badminton_rl.eval --policy policies/target_known/policy.pt --targets 1000 \\
        --device cuda --num-envs 1024 --out outputs/eval_target_known.json [hydra overrides]

Defaults: stage s3's conditions (domain randomisation and observation noise on), targets from a
dataset made with another seed than training (``--dataset-seed 1``, cached in data/).
Extra arguments are Hydra overrides of ``conf/train.yaml`` (e.g. ``stage=s2`` or
``env.domain_rand.push=false``).

Each episode ends ``--recovery-s`` (default 2.0) after its last instant, a fixed time (training
draws it from ``env.schedule.recovery_s``, 1-2 s): the falls counted include a robot that does
not stay up for the whole of that time, and a fixed time draws no random numbers, so the
targets are the same for every value.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch

from badminton_rl.eval import held_out_overrides
from badminton_rl.rl.export import last_stage, policy_file, read_metadata
from badminton_rl.sim.robot_spec import robot_files_sha256
from badminton_rl.train import compose_config


def robot_mismatch(meta: dict) -> str | None:
    """A warning when the policy's last training stage ran on other robot files than today's
    (``robot_sha256`` of its stage record); None when they match or the policy predates the
    record."""
    trained = last_stage(meta).get("robot_sha256")
    if trained is None or trained == robot_files_sha256():
        return None
    return (f"the policy was trained on robot files {trained}, these are {robot_files_sha256()} "
            "(robots/humanoid21 changed since: see its README); its numbers here are not its "
            "training robot's")


def eval_overrides(a: argparse.Namespace, n_envs: int, obs_variant: str | None) -> list[str]:
    """The Hydra overrides of an eval: its conditions first, the user's own last (they win)."""
    if a.recovery_s < 0:
        raise SystemExit(f"--recovery-s must be >= 0, got {a.recovery_s}")
    out = [f"stage={a.stage}", f"num_envs={n_envs}", f"device={a.device}",
           *held_out_overrides(a.dataset_seed, a.dataset_raw),
           f"env.schedule.recovery_s={a.recovery_s}"]
    if obs_variant:
        out.append(f"obs={obs_variant}")
    return out + list(a.overrides)


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--policy", default="policies/target_known/policy.pt",
                    help="a TorchScript export, or the folder export wrote")
    ap.add_argument("--targets", type=int, default=1000)
    ap.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    ap.add_argument("--num-envs", type=int, default=None)
    ap.add_argument("--dataset-seed", type=int, default=1)
    ap.add_argument("--dataset-raw", type=int, default=2_000_000)
    ap.add_argument("--stage", default="s3")
    ap.add_argument("--recovery-s", type=float, default=2.0,
                    help="s each episode goes on after its last instant (fixed)")
    ap.add_argument("--action-noise", type=float, default=0.0,
                    help="std of Gaussian noise added to each action (action units; training "
                         "explores with the actor's Policy/mean_std); 0: the deterministic actor")
    ap.add_argument("--out", default="outputs/eval.json")
    ap.add_argument("overrides", nargs="*")
    a = ap.parse_args(argv)
    if a.action_noise < 0:
        raise SystemExit(f"--action-noise must be >= 0, got {a.action_noise}")

    from badminton_rl.envs.badminton import BadmintonEnv
    from badminton_rl.envs.config import env_config_from_hydra

    path = policy_file(a.policy)
    meta = read_metadata(path)
    mismatch = robot_mismatch(meta)
    if mismatch:
        print(f"[eval] warning: {mismatch}", flush=True)
    n_envs = a.num_envs or (1024 if a.device.startswith("cuda") else 16)
    cfg = compose_config(eval_overrides(a, n_envs, meta.get("obs_variant")))
    env = BadmintonEnv(env_config_from_hydra(cfg))
    fast_share = env.cfg.schedule.fast_move_share
    if fast_share > 0:
        print(f"[eval] warning: env.schedule.fast_move_share={fast_share} draws fast moves more "
              "often than the dataset does: these are not the held-out targets' own mix", flush=True)
    want = (meta.get("obs_sizes") or {}).get("policy")
    have = int(env.get_observations()["policy"].shape[-1])
    if want is not None and int(want) != have:
        raise SystemExit(f"policy expects a {want}-D observation, this env gives {have}-D")
    policy = torch.jit.load(str(path), map_location=env.device).eval()
    from badminton_rl.eval.hits import evaluate, with_action_noise

    report = evaluate(env, with_action_noise(policy, a.action_noise, device=env.device),
                      a.targets)
    report.update({"policy": str(path), "device": a.device, "num_envs": n_envs,
                   "stage_conditions": a.stage, "dataset_seed": a.dataset_seed,
                   "action_noise": a.action_noise,
                   "recovery_s": env.cfg.schedule.recovery_s, "fast_move_share": fast_share,
                   "robot_sha256": robot_files_sha256(), "robot_mismatch": mismatch,
                   "gpu": torch.cuda.get_device_name() if a.device.startswith("cuda") else "cpu"})
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps(report, indent=2))
    mean = lambda key: (report[key] or {}).get("mean", float("nan"))
    print(f"[eval] {report['targets']} targets: success {report['success_rate']:.1%}, "
          f"position error {mean('position_error_m'):.3f} m, normal error "
          f"{mean('normal_error_rad'):.3f} rad, swing speed {mean('swing_speed_mps'):.2f} m/s, "
          f"falls per episode {report['falls_per_episode']:.3f} "
          f"({report['falls']}/{report['episodes_ended']}, "
          f"{report['falls_after_last_instant']} after the last instant), energy per hit "
          f"{report['energy_per_hit_J']:.1f} J ("
          + ", ".join(f"{g.replace('_', ' ')} {v:.1f}"
                      for g, v in report["energy_per_hit_by_group_J"].items()) + ")"
          + (f", action noise {a.action_noise:g}" if a.action_noise else "")
          + f" -> {a.out}", flush=True)
    return report


if __name__ == "__main__":
    main()
