"""Physics and control steps/s of the simulator layer against raw ``mujoco_warp.step``.

    python tools/bench_sim.py --nworld 4096 --device cuda --out outputs/bench_sim.json

Both run on the same model and device in one process: (1) raw ``mjw.step`` captured as a CUDA
graph of one physics step (as mujoco_warp's testspeed does) and launched repeatedly; (2) the
layer's decimated control step (``BatchedSim.step``: ``decimation`` physics steps, plus the
sensor refresh when ``refresh`` is on, one CUDA graph). Prints a table and writes JSON.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import torch
import warp as wp

from badminton_rl.sim.simulator import BatchedSim, SimConfig


def bench_layer(sim: BatchedSim, control_steps: int) -> float:
    """Control steps per second (all worlds) of the layer's decimated step."""
    for _ in range(3):
        sim.step()
    sim.synchronize()
    t0 = time.perf_counter()
    for _ in range(control_steps):
        sim.step()
    sim.synchronize()
    return control_steps * sim.nworld / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nworld", type=int, default=4096)
    ap.add_argument("--device", default="cuda" if wp.is_cuda_available() else "cpu")
    ap.add_argument("--control-steps", type=int, default=200)
    ap.add_argument("--nconmax", type=int, default=SimConfig.nconmax)
    ap.add_argument("--njmax", type=int, default=SimConfig.njmax)
    ap.add_argument("--no-refresh", action="store_true", help="no sensor refresh per control step")
    ap.add_argument("--out", default="outputs/bench_sim.json")
    a = ap.parse_args()
    cfg = SimConfig(nworld=a.nworld, device=a.device, nconmax=a.nconmax, njmax=a.njmax,
                    refresh=not a.no_refresh)
    t0 = time.perf_counter()
    sim = BatchedSim(cfg)
    setup_s = time.perf_counter() - t0
    dec = cfg.decimation
    layer_ctrl = bench_layer(sim, a.control_steps)
    raw_phys = sim.raw_steps_per_s(a.control_steps * dec)
    layer_phys = layer_ctrl * dec
    res = {
        "nworld": a.nworld, "device": a.device,
        "gpu": torch.cuda.get_device_name() if sim.is_cuda else platform.processor() or "cpu",
        "decimation": dec, "refresh": cfg.refresh, "setup_s": setup_s,
        "raw_physics_steps_per_s": raw_phys,
        "layer_physics_steps_per_s": layer_phys,
        "layer_control_steps_per_s": layer_ctrl,
        "layer_overhead_vs_raw": 1.0 - layer_phys / raw_phys,
        "overflow": sim.overflow_report(),
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
    }
    print(f"{'nworld':>8} {'raw phys/s':>14} {'layer phys/s':>14} {'layer ctrl/s':>14} {'overhead':>9}")
    print(f"{a.nworld:>8} {raw_phys:>14,.0f} {layer_phys:>14,.0f} {layer_ctrl:>14,.0f} "
          f"{100 * res['layer_overhead_vs_raw']:>8.1f}%")
    print(f"device {res['gpu']}; overflow worlds by type: {res['overflow']}")
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps(res, indent=2))
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
