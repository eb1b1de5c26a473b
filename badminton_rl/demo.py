"""``make demo``: the main job on a built-in default, on this CPU machine.

With a shipped policy (``policies/target_known/policy.pt``) it plays a short hitting session
and prints the hit metrics; without one it holds the robot's ready stance under the PD loop in a
few worlds on Warp's CPU device and prints what it measures.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import torch

from badminton_rl.sim.simulator import REPO_ROOT, BatchedSim, SimConfig

SHIPPED = REPO_ROOT / "policies" / "target_known" / "policy.pt"


def stance(nworld: int = 4, seconds: float = 2.0) -> dict:
    sim = BatchedSim(SimConfig(nworld=nworld, device="cpu"))
    h0 = sim.qpos[:, 2].clone()
    steps = round(seconds / sim.cfg.control_dt)
    t0 = time.perf_counter()
    worst = torch.zeros(nworld)
    for k in range(steps):
        sim.step()
        worst = torch.maximum(worst, (sim.qpos[:, 2] - h0).abs())
        if (k + 1) % 25 == 0:
            print(f"  t={sim.time[0].item():5.2f} s  base height {sim.qpos[:, 2].mean():.3f} m  "
                  f"max |dz| {worst.max():.3f} m", flush=True)
    wall = time.perf_counter() - t0
    res = {"worlds": nworld, "sim_seconds": seconds, "base_height_start_m": h0.mean().item(),
           "base_height_end_m": sim.qpos[:, 2].mean().item(), "max_height_drift_m":
           worst.max().item(), "invalid_worlds": int(sim.invalid_worlds().sum()),
           "control_steps_per_s": steps * nworld / wall}
    print("stance:", {k: round(v, 4) if isinstance(v, float) else v for k, v in res.items()})
    return res


def policy_stage(policy: Path, default: str = "s3") -> str:
    """The last stage the policy was trained in, from the ``metadata.json`` beside it (the
    export writes one), so the demo runs it under the conditions it learned; ``default`` when
    there is no metadata or no stage record."""
    from badminton_rl.rl.export import last_stage, read_metadata

    return last_stage(read_metadata(policy)).get("stage", default)


def hitting(policy: Path, worlds: int, targets: int, stage: str | None = None) -> dict:
    """A short hitting session with a shipped policy (held-out targets), under the conditions of
    ``stage`` (default: the policy's last training stage, see :func:`policy_stage`)."""
    from badminton_rl.eval.__main__ import main as eval_main

    stage = stage or policy_stage(policy)
    print(f"[demo] {worlds} worlds on Warp's CPU device, policy {policy}, {targets} targets, "
          f"stage {stage} conditions (first run compiles kernels and generates the held-out "
          "targets: ~1-2 min)")
    return eval_main(["--policy", str(policy), "--targets", str(targets), "--device", "cpu",
                      "--num-envs", str(worlds), "--stage", stage,
                      "--out", "outputs/demo_eval.json"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worlds", type=int, default=4)
    ap.add_argument("--seconds", type=float, default=2.0)
    ap.add_argument("--targets", type=int, default=8)
    ap.add_argument("--policy", default=str(SHIPPED))
    ap.add_argument("--stage", default=None,
                    help="conditions to play under (default: the policy's last training stage)")
    ap.add_argument("--stance", action="store_true", help="the stance demo even with a policy")
    a = ap.parse_args()
    if Path(a.policy).is_file() and not a.stance:
        hitting(Path(a.policy), a.worlds, a.targets, a.stage)
        return
    print(f"[demo] no shipped policy at {a.policy}: {a.worlds} worlds on Warp's CPU device "
          f"holding the home stance for {a.seconds} s under the 500 Hz PD loop "
          "(first run compiles kernels: ~1 min)")
    stance(a.worlds, a.seconds)


if __name__ == "__main__":
    main()
