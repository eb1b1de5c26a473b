"""Training throughput against the engine's own ceiling, in one run on one device.

    python tools/bench_train.py --nworld 1024 2048 4096 8192 --device cuda --out outputs/bench_train.json

For each world count:
  (a) raw mujoco_warp physics steps/s of our model (one-step CUDA graph, as testspeed does),
      and the same converted to control steps/s (a / decimation);
  (b) env control steps/s with a zero policy: physics x decimation + state + rewards +
      terminations + resets + observations (``BadmintonEnv.step``);
  (c) full PPO iterations (our runner's training loop, logging included): collection and
      learning time per iteration and env steps/s end to end;
plus peak GPU memory. Ratios: (b) / (a converted), (c) / (b). Prints a table, writes JSON.

``--ppo-variant "" --ppo-variant "agent.algorithm.use_mixed_precision=true" ...`` times (c) once
per variant (agent overrides only, space-separated in one argument; "" is the baseline) on the same env and
(a)/(b), so that each extra variant costs its PPO iterations, not another env setup (~95 s on
the GPU); one table row per variant.

Multi-GPU mode (issue 9): ``--nproc 1 2 4 8 --nworld 4096 --ppo-iters 20`` runs the training
through torchrun with N processes instead (one GPU and 4096 worlds each; gloo with ``--device
cpu``) and prints env steps/s of all ranks and the scaling efficiency (tools/bench_multigpu.py).
"""

from __future__ import annotations

import argparse
import copy
import json
import time
from pathlib import Path

import torch
import warp as wp


def _sync(env) -> None:
    wp.synchronize_device(env.sim.wp_device)
    if env.sim.is_cuda:
        torch.cuda.synchronize()


def raw_physics(env, steps: int) -> float:
    raw = env.sim.raw_steps_per_s(steps)
    env.sim.reset(torch.ones(env.num_envs, dtype=torch.bool, device=env.device))
    return raw


@torch.inference_mode()
def env_zero_policy(env, steps: int) -> float:
    a = torch.zeros(env.num_envs, env.num_actions, device=env.device)
    for _ in range(5):
        env.step(a)
    _sync(env)
    t0 = time.perf_counter()
    for _ in range(steps):
        env.step(a)
    _sync(env)
    return steps * env.num_envs / (time.perf_counter() - t0)


def ppo_iterations(env, agent: dict, iters: int, resume: str | None = None) -> dict:
    """The training loop itself (``BadmintonRunner.learn``, logging to a temporary folder as a
    training run does), one warm-up iteration, then ``iters`` timed ones; from the weights of
    ``resume`` if given (a trained policy stands and moves less than a fresh one, which the
    solver's cost depends on)."""
    import tempfile

    from badminton_rl.rl.rollout_timer import RolloutTimer
    from badminton_rl.rl.runner import BadmintonRunner

    with tempfile.TemporaryDirectory() as log_dir:
        runner = BadmintonRunner(env, copy.deepcopy(agent), log_dir=log_dir, device=str(env.device))
        if resume:
            runner.load(resume)
        runner.learn(1)  # warm-up: allocations, autotuning, the env's graph capture
        runner.iteration_times.clear()
        runner.rollout_timer = RolloutTimer(runner.device, enabled=True)
        runner.learn(iters)
        times = list(runner.iteration_times)
        sections = dict(runner.rollout_timer.totals)
    c = sum(t[0] for t in times) / len(times)
    lt = sum(t[1] for t in times) / len(times)
    steps = agent["num_steps_per_env"] * env.num_envs
    out = {"collect_s": c, "learn_s": lt, "env_steps_per_s": steps / (c + lt),
           "collect_env_steps_per_s": steps / c}
    # the rollout's breakdown, ms per env step (GPU timeline on CUDA): the policy's act, the
    # env step under the policy's actions (compare with (b), which steps zero actions), and
    # rsl-rl's storage plus our NaN flags and episode stats
    per_step = len(times) * agent["num_steps_per_env"]
    out.update({f"rollout_{k}_ms": 1000.0 * v / per_step for k, v in sections.items()})
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nworld", type=int, nargs="+", default=[1024, 2048, 4096, 8192])
    ap.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    ap.add_argument("--raw-steps", type=int, default=500)
    ap.add_argument("--env-steps", type=int, default=100)
    ap.add_argument("--ppo-iters", type=int, default=3)
    ap.add_argument("--skip-ppo", action="store_true")
    ap.add_argument("--resume", default=None,
                    help="(c) from this checkpoint's weights instead of a fresh policy (the "
                         "stage must match it, e.g. stage=s2 for checkpoints/s2_it4304_h100.pt)")
    ap.add_argument("--nproc", type=int, nargs="+", default=None,
                    help="multi-GPU mode: end-to-end env steps/s with N = these processes "
                         "(torchrun, one GPU and the first --nworld worlds each, --ppo-iters "
                         "iterations; tools/bench_multigpu.py does the work)")
    ap.add_argument("--ppo-variant", action="append", dest="ppo_variants",
                    help="repeatable; (c) once per variant: agent.* overrides, space-separated "
                         "in one argument; \"\" is the configuration itself (the default)")
    ap.add_argument("--out", default="outputs/bench_train.json")
    ap.add_argument("overrides", nargs="*", help="Hydra overrides of conf/train.yaml")
    a = ap.parse_args()
    if a.nproc:
        import sys

        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from bench_multigpu import main as multigpu_main

        out = a.out if a.out != "outputs/bench_train.json" else "outputs/bench_multigpu.json"
        multigpu_main(["--nproc", *map(str, a.nproc), "--num-envs", str(a.nworld[0]),
                       "--iters", str(a.ppo_iters), "--device", a.device, "--out", out,
                       *a.overrides])
        return

    from badminton_rl.envs.badminton import BadmintonEnv
    from badminton_rl.envs.config import env_config_from_hydra
    from badminton_rl.train import agent_cfg, apply_backend_flags, compose_config

    a.ppo_variants = a.ppo_variants or [""]
    for v in a.ppo_variants:
        bad = [o for o in v.split() if not o.lstrip("+~").startswith("agent.")]
        if bad:
            raise SystemExit(f"--ppo-variant takes agent.* overrides only (the env is shared): {bad}")
    rows = []
    for n in a.nworld:
        cfg = compose_config([f"num_envs={n}", f"device={a.device}"] + list(a.overrides))
        apply_backend_flags(cfg)
        if torch.cuda.is_available():
            torch.cuda.reset_peak_memory_stats()
        t0 = time.perf_counter()
        ecfg = env_config_from_hydra(cfg)
        ecfg.log_interval = int(cfg.agent.num_steps_per_env)
        env = BadmintonEnv(ecfg)
        setup = time.perf_counter() - t0
        dec = env.sim.cfg.decimation
        raw = raw_physics(env, a.raw_steps)
        zero = env_zero_policy(env, a.env_steps)
        base = {"nworld": n, "setup_s": setup, "raw_physics_steps_per_s": raw,
                "raw_control_steps_per_s": raw / dec, "env_zero_policy_steps_per_s": zero,
                "env_over_raw": zero / (raw / dec)}
        for variant in [""] if a.skip_ppo else a.ppo_variants:  # one row without (c)
            row = dict(base, variant=variant)
            if not a.skip_ppo:
                vcfg = compose_config([f"num_envs={n}", f"device={a.device}"] + list(a.overrides)
                                      + variant.split()) if variant else cfg
                try:
                    ppo = ppo_iterations(env, agent_cfg(vcfg), a.ppo_iters, a.resume)
                except Exception as e:  # one failing variant must not lose the others' numbers
                    if len(a.ppo_variants) == 1:
                        raise
                    print(f"variant {variant!r} failed: {type(e).__name__}: {e}", flush=True)
                    continue
                row.update({f"ppo_{k}": v for k, v in ppo.items()})
                row["ppo_over_env"] = ppo["env_steps_per_s"] / zero
                row["ppo_over_raw"] = ppo["env_steps_per_s"] / (raw / dec)
            if torch.cuda.is_available():
                row["gpu_mem_peak_gib"] = torch.cuda.max_memory_allocated() / 2**30
            row["overflow"] = env.sim.overflow_report()
            rows.append(row)
            print(json.dumps({k: (round(v, 3) if isinstance(v, float) else v)
                              for k, v in row.items()}), flush=True)
        del env
    gpu = torch.cuda.get_device_name() if torch.cuda.is_available() else "cpu"
    print(f"\ndevice: {gpu}, decimation {dec}; (a) raw physics, (a') = (a)/decimation, "
          "(b) env zero policy, (c) PPO end to end; all in env (control) steps/s except (a)")
    print(f"{'nworld':>7} {'(a) phys/s':>13} {'(a`) ctrl/s':>12} {'(b) env/s':>11} {'b/a`':>6} "
          f"{'(c) ppo/s':>11} {'c/b':>6} {'collect s':>9} {'learn s':>8} {'GiB':>5}")
    for r in rows:
        print(f"{r['nworld']:>7} {r['raw_physics_steps_per_s']:>13,.0f} "
              f"{r['raw_control_steps_per_s']:>12,.0f} {r['env_zero_policy_steps_per_s']:>11,.0f} "
              f"{r['env_over_raw']:>6.2f} {r.get('ppo_env_steps_per_s', float('nan')):>11,.0f} "
              f"{r.get('ppo_over_env', float('nan')):>6.2f} {r.get('ppo_collect_s', 0):>9.2f} "
              f"{r.get('ppo_learn_s', 0):>8.2f} {r.get('gpu_mem_peak_gib', 0):>5.1f}"
              f"  {r['variant'] or '(as configured)'}")
    for r in rows:
        parts = {k[len("ppo_rollout_"):-3]: v for k, v in r.items()
                 if k.startswith("ppo_rollout_") and k.endswith("_ms")}
        if parts:
            zero_ms = 1000.0 * r["nworld"] / r["env_zero_policy_steps_per_s"]
            print(f"{r['nworld']:>7} rollout ms per env step: "
                  + ", ".join(f"{k} {v:.2f}" for k, v in parts.items())
                  + f" (the env with zero actions, (b): {zero_ms:.2f})  {r['variant']}")
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps({"device": gpu, "date": time.strftime("%Y-%m-%d"),
                                       "resume": a.resume, "rows": rows}, indent=2))
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
