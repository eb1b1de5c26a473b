"""Benchmark the target-dataset generator: 2 M raw flights generated and filtered, end to end.

Times ``badminton_rl.shuttle.dataset.generate`` (sampling, interception search, filtering, the
50 Hz samples of the kept flights, the quaternions; no file writing) for each worker count,
``--repeats`` times, and reports every run and the best. Other jobs on the machine slow it
down, so the load average before and after each run is printed with the numbers.
``--baseline`` also times the plain approach for comparison: ``dynamics.rk4_step`` on all
flights at a fixed 10 ms step with a masked crossing test (no compaction, no refinement).

    .venv/bin/python tools/bench_gen.py                    # workers 1 and 2, 3 repeats
    .venv/bin/python tools/bench_gen.py --workers 2 --repeats 5 --baseline
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import torch

from badminton_rl.shuttle import dataset as D
from badminton_rl.shuttle.dynamics import rk4_step


def load() -> str:
    return "/".join(f"{x:.2f}" for x in os.getloadavg())


def baseline(n_raw: int, seed: int, dt: float = 0.01, chunk: int = 1 << 18) -> int:
    """Plain fixed-step RK4 at ``dt`` over all flights; returns the kept count."""
    p0, v0, _, z = D._sample_launch(n_raw, seed, D.PAPER_RANGES, 3.4, None, D.PAPER_BAND, "cpu")
    kept = 0
    for a in range(0, n_raw, chunk):
        p, v, zc = p0[a:a + chunk], v0[a:a + chunk], z[a:a + chunk]
        t_hit = torch.full((p.shape[0],), float("nan"))
        x_hit, y_hit = torch.zeros_like(t_hit), torch.zeros_like(t_hit)
        for k in range(int(3.0 / dt)):
            p1, v1 = rk4_step(p, v, dt, 3.4)
            new = t_hit.isnan() & (p[:, 2] >= zc) & (p1[:, 2] < zc)
            f = (p[:, 2] - zc) / (p[:, 2] - p1[:, 2])
            t_hit = torch.where(new, (k + f) * dt, t_hit)
            x_hit = torch.where(new, p[:, 0] + f * (p1[:, 0] - p[:, 0]), x_hit)
            y_hit = torch.where(new, p[:, 1] + f * (p1[:, 1] - p[:, 1]), y_hit)
            p, v = p1, v1
        kept += int(((x_hit >= -0.8) & (x_hit <= 0.8) & (y_hit >= -1.0) & (y_hit <= 0.2)
                     & (t_hit >= 0.8)).sum())
    return kept


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--count", type=int, default=2_000_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--baseline", action="store_true", help="also time plain 10 ms RK4 (slow)")
    ap.add_argument("--baseline-threads", type=int, default=None,
                    help="torch threads for the baseline (default: torch's own)")
    ap.add_argument("--json", default=None, help="write the results to this file")
    a = ap.parse_args()

    print(f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, torch "
          f"{torch.__version__}, {a.count:,} raw flights, seed {a.seed}")
    D.generate(20_000, seed=a.seed, progress=False)  # warm-up (allocator, lazy init)
    results = {"count": a.count, "cpus": os.cpu_count(), "runs": {}}
    for w in a.workers:
        times = []
        for r in range(a.repeats):
            before = load()
            t0 = time.perf_counter()
            ds = D.generate(a.count, seed=a.seed, progress=False, workers=w)
            times.append(time.perf_counter() - t0)
            print(f"workers {w} run {r}: {times[-1]:.2f} s, kept {len(ds):,} "
                  f"({100 * len(ds) / a.count:.2f} %), load avg {before} -> {load()}", flush=True)
            del ds
        results["runs"][f"workers={w}"] = times
        print(f"workers {w}: best {min(times):.2f} s, median {sorted(times)[len(times) // 2]:.2f} s")
    if a.baseline:
        if a.baseline_threads is not None:
            torch.set_num_threads(a.baseline_threads)
        before = load()
        t0 = time.perf_counter()
        kept = baseline(a.count, a.seed)
        el = time.perf_counter() - t0
        results["baseline_s"] = el
        print(f"baseline (plain RK4, 10 ms, torch threads {torch.get_num_threads()}): {el:.2f} s, "
              f"kept {kept:,}, load avg {before} -> {load()}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(results, f, indent=1)


if __name__ == "__main__":
    main()
