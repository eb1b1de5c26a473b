"""End-to-end training throughput on N GPUs of one host (torchrun, one process per GPU).

    python tools/bench_multigpu.py --nproc 1 2 4 8 --num-envs 4096 --iters 20 --out outputs/bench_multigpu.json
    python tools/bench_multigpu.py --nproc 1 2 --device cpu --num-envs 2 --iters 2   # gloo, CPU
    python tools/bench_train.py --nproc 1 2 4 8 --nworld 4096 --ppo-iters 20          # the same

For each N it runs ``torchrun --nproc_per_node=N -m badminton_rl.train`` (the real training
path: NCCL on GPUs, gloo on CPU; NVLink multicast off) for ``--iters`` iterations with
``num_envs`` worlds per process, parses rank 0's summary line and reports env steps/s of all
ranks together and the scaling efficiency throughput(N) / (N x throughput(1)). The first
iteration's compile and warm-up are inside the timed span; use enough iterations.
"""

from __future__ import annotations

import argparse
import ast
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def run_n(n: int, a) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone",
               f"--nproc_per_node={n}", "-m", "badminton_rl.train", f"stage={a.stage}",
               f"device={a.device}", f"num_envs={a.num_envs}", f"max_iterations={a.iters}",
               f"save_interval={10 ** 9}", f"hydra.run.dir={tmp}", *a.overrides]
        t0 = time.time()
        p = subprocess.run(cmd, check=False, capture_output=True, text=True)
        if p.returncode != 0:
            raise SystemExit(f"N={n} failed:\n{p.stdout[-2000:]}\n{p.stderr[-3000:]}")
        line = [ln for ln in p.stdout.splitlines() if "[badminton_rl] done:" in ln
                and "'rank': 0" in ln][-1]
        summary = ast.literal_eval(line.split("done:", 1)[1].strip())
        summary["process_wall_s"] = time.time() - t0
        return summary


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nproc", type=int, nargs="+", default=[1, 2, 4, 8])
    ap.add_argument("--num-envs", type=int, default=4096)
    ap.add_argument("--iters", type=int, default=20)
    ap.add_argument("--device", default="cuda")
    ap.add_argument("--stage", default="s1")
    ap.add_argument("--out", default="outputs/bench_multigpu.json")
    ap.add_argument("overrides", nargs="*")
    a = ap.parse_args(argv)
    os.environ.update({"NCCL_NVLS_ENABLE": "0", "TORCH_SYMM_MEM_DISABLE_MULTICAST": "1",
                       "NVSHMEM_DISABLE_NVLS": "1"})
    rows = []
    for n in a.nproc:
        s = run_n(n, a)
        rows.append({"nproc": n, "env_steps_per_s": s["env_steps_per_s_all_ranks"],
                     "wall_s": s["wall_s"], "iterations": s["iterations_run"]})
        print(json.dumps(rows[-1]), flush=True)
    base = next((r["env_steps_per_s"] for r in rows if r["nproc"] == 1), None)
    print(f"{'N':>3} {'env steps/s':>14} {'efficiency':>10}")
    for r in rows:
        r["scaling_efficiency"] = r["env_steps_per_s"] / (r["nproc"] * base) if base else None
        eff = f"{100 * r['scaling_efficiency']:.1f}%" if base else "-"
        print(f"{r['nproc']:>3} {r['env_steps_per_s']:>14,.0f} {eff:>10}")
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps({"device": a.device, "num_envs_per_process": a.num_envs,
                                       "date": time.strftime("%Y-%m-%d"), "rows": rows},
                                      indent=2))
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
