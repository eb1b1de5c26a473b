"""Latency of ShuttleEKF on one CPU core: one ``update`` plus one ``predict_intercept``.

Feeds simulated mocap flights (same generator as ``tools/eval_ekf.py``: paper launch ranges,
interception in the hitting zone, 2 mm noise at 100 Hz) frame by frame, as the deploy loop
would, and times each call with ``time.perf_counter_ns``. The hot path is a frame after
activation (0.36 s): update + intercept search. Pinned to one core (``--core``), one torch /
BLAS thread, garbage collector left on (as in deployment). Other jobs sharing the machine
inflate the tail: the load average before and after is reported with the numbers.

    .venv/bin/python tools/bench_ekf.py                        # 200 flights, ~15k hot calls
    .venv/bin/python tools/bench_ekf.py --flights 50 --core -1 # no pinning
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np
import torch
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from eval_ekf import ROOT, sample_flights, truth

from badminton_rl.shuttle.ekf import ShuttleEKF


def stats_us(ns: list[int]) -> dict[str, float]:
    a = np.asarray(ns, dtype=float) / 1e3
    return {"n": int(a.size), "p50_us": round(float(np.percentile(a, 50)), 1),
            "p90_us": round(float(np.percentile(a, 90)), 1),
            "p99_us": round(float(np.percentile(a, 99)), 1),
            "max_us": round(float(a.max()), 1), "mean_us": round(float(a.mean()), 1)}


HOT = "update + predict_intercept (active)"


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def run_round(ekf: ShuttleEKF, meas: np.ndarray, t_hit: np.ndarray, rate: float,
              flights: int) -> dict:
    """Time every call over all flights (flight 0 warms up and is not recorded)."""
    clock = time.perf_counter_ns
    upd_init, upd_hot, pred_hot, both_hot = [], [], [], []
    load0 = os.getloadavg()
    cpu0, wall0 = time.process_time(), time.perf_counter()
    for i in range(flights + 1):
        ekf.reset()
        n = int(np.floor(t_hit[i] * rate - 1e-9)) + 1
        for j in range(n):
            t, p = j / rate, meas[i, j]
            c0 = clock()
            ekf.update(t, p)
            c1 = clock()
            hit = ekf.predict_intercept(t)
            c2 = clock()
            if i == 0:
                continue
            if hit.status.name == "NOT_ACTIVE":
                upd_init.append(c1 - c0)
            else:
                upd_hot.append(c1 - c0)
                pred_hot.append(c2 - c1)
                both_hot.append(c2 - c0)
    cpu_s, wall_s = time.process_time() - cpu0, time.perf_counter() - wall0
    return {"rows": {HOT: stats_us(both_hot), "update (active)": stats_us(upd_hot),
                     "predict_intercept (active)": stats_us(pred_hot),
                     "update (before activation)": stats_us(upd_init)},
            "load_avg_before": load0,
            "load_avg_after": os.getloadavg(), "cpu_over_wall": round(cpu_s / wall_s, 3)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--flights", type=int, default=200)
    ap.add_argument("--rate", type=float, default=100.0, help="mocap rate (Hz)")
    ap.add_argument("--noise", type=float, default=0.002, help="position noise std (m)")
    ap.add_argument("--core", type=int, default=0, help="CPU core to pin to; -1: no pinning")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--rounds", type=int, default=3, help="repeat, report each and the "
                    "least contended")
    ap.add_argument("--config", type=Path, default=ROOT / "conf/ekf/default.yaml")
    ap.add_argument("--out", type=Path, default=ROOT / "outputs/ekf/bench_ekf.json")
    args = ap.parse_args()
    torch.set_num_threads(1)
    if args.core >= 0:
        os.sched_setaffinity(0, {args.core})
    cfg = yaml.safe_load(args.config.read_text())
    cfg["meas_std"], cfg["frame_period"] = args.noise, 1.0 / args.rate

    gen = torch.Generator().manual_seed(args.seed)
    fl = sample_flights(args.flights + 1, gen, None, float(cfg["band"][1]))
    frames, t_hit, _ = truth(fl, args.rate, 10, float(cfg["band"][1]))
    meas = (frames + args.noise * torch.randn(frames.shape, generator=gen,
                                              dtype=torch.float64)).numpy()
    t_hit = t_hit.numpy()

    ekf = ShuttleEKF(cfg)
    rounds = []
    for _ in range(args.rounds):
        rounds.append(run_round(ekf, meas, t_hit, args.rate, args.flights))
    best = max(range(args.rounds), key=lambda r: rounds[r]["cpu_over_wall"])
    print(f"ShuttleEKF latency, {args.flights} flights at {args.rate:g} Hz, "
          f"{'core ' + str(args.core) if args.core >= 0 else 'unpinned'}, "
          f"1/L estimated: {cfg['estimate_inv_length']}, {os.cpu_count()} cores shared with "
          f"other jobs")
    print(f"{'round':>5s} {'load avg':>9s} {'cpu/wall':>9s} {'p50 us':>8s} {'p99 us':>8s}  "
          f"(update + predict_intercept, active)")
    for i, r in enumerate(rounds):
        hot = r["rows"][HOT]
        print(f"{i:5d} {r['load_avg_before'][0]:9.2f} {r['cpu_over_wall']:9.2f} "
              f"{hot['p50_us']:8.1f} {hot['p99_us']:8.1f}" + ("  <- least contended" if
                                                             i == best else ""))
    print(f"\nleast contended round ({best}; cpu/wall below 1 = this process waited for the core):")
    print(f"{'call':40s} {'n':>6s} {'p50 us':>8s} {'p90 us':>8s} {'p99 us':>8s} {'max us':>8s}")
    for name, r in rounds[best]["rows"].items():
        print(f"{name:40s} {r['n']:6d} {r['p50_us']:8.1f} {r['p90_us']:8.1f} {r['p99_us']:8.1f} "
              f"{r['max_us']:8.1f}")
    goal = rounds[best]["rows"][HOT]["p99_us"] < 1000.0
    worst = max(r["rows"][HOT]["p99_us"] for r in rounds)
    print(f"goal p99 < 1 ms: {'met' if goal else 'NOT met'} (least contended round); "
          f"worst round p99 {worst:.0f} us")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({
        "rows": rounds[best]["rows"], "goal_p99_below_1ms": goal, "best_round": best,
        "rounds": rounds,
        "setup": {"flights": args.flights, "rate_hz": args.rate, "noise_m": args.noise,
                  "core": args.core, "torch_threads": torch.get_num_threads(),
                  "estimate_inv_length": cfg["estimate_inv_length"]},
        "machine": {"cpu_count": os.cpu_count(), "platform": platform.platform(),
                    "python": platform.python_version(), "cpu_model": cpu_model()},
    }, indent=1))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
