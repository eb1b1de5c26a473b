"""Generate the training-target dataset (the paper's 2 M sampled flights, filtered to the box).

    .venv/bin/python tools/gen_trajectories.py                          # -> data/targets_seed0.pt
    .venv/bin/python tools/gen_trajectories.py --seed 1 --alpha-range 0.8 1.2
    .venv/bin/python tools/gen_trajectories.py --count 200000 --vx -22 -13 --out /tmp/t.pt

See docs/shuttle.md for the model, the interception rule and the file format.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from badminton_rl.shuttle.dataset import PAPER_BAND, PAPER_RANGES, generate

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--count", type=int, default=2_000_000, help="raw flights to sample")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=None,
                    help="output .pt (default data/targets_seed<SEED>.pt)")
    for key, (lo, hi) in PAPER_RANGES.items():
        unit = "m" if key.startswith("p") else "m/s"
        ap.add_argument(f"--{key}", type=float, nargs=2, metavar=("LO", "HI"),
                        help=f"launch {key} range, {unit} (paper: {lo} {hi})")
    ap.add_argument("--box-x", type=float, nargs=2, metavar=("LO", "HI"), help="m (-0.8 0.8)")
    ap.add_argument("--box-y", type=float, nargs=2, metavar=("LO", "HI"), help="m (-1.0 0.2)")
    ap.add_argument("--band", type=float, nargs=2, metavar=("LO", "HI"), default=PAPER_BAND,
                    help="hitting band, m (1.5 1.6)")
    ap.add_argument("--hit-height", choices=("entry", "uniform"), default="entry",
                    help="cross the band's top (entry) or a height drawn in the band (uniform)")
    ap.add_argument("--min-time", type=float, default=0.8, help="s, shortest interception time")
    ap.add_argument("--L", type=float, default=3.4, help="aerodynamic length, m")
    ap.add_argument("--alpha-range", type=float, nargs=2, metavar=("LO", "HI"), default=None,
                    help="per-flight L' = alpha L, alpha ~ U(LO, HI) (e.g. 0.8 1.2)")
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--workers", type=int, default=None, help="CPU threads (default: torch's)")
    ap.add_argument("--no-progress", action="store_true")
    a = ap.parse_args(argv)

    ranges = {k: tuple(getattr(a, k)) for k in PAPER_RANGES if getattr(a, k) is not None}
    box = {k: tuple(v) for k, v in (("x", a.box_x), ("y", a.box_y)) if v is not None}
    out = a.out if a.out is not None else ROOT / "data" / f"targets_seed{a.seed}.pt"
    try:
        t0 = time.perf_counter()
        ds = generate(n_raw=a.count, seed=a.seed, ranges=ranges, L=a.L,
                      alpha_range=None if a.alpha_range is None else tuple(a.alpha_range),
                      box=box, band=tuple(a.band), min_time=a.min_time, device=a.device,
                      progress=not a.no_progress, hit_height=a.hit_height, workers=a.workers)
        elapsed = time.perf_counter() - t0
    except ValueError as e:
        ap.error(str(e))
    ds.save(out)
    t = ds.hit_time
    print(f"kept {len(ds):,} of {a.count:,} raw flights ({100 * len(ds) / a.count:.2f} %; "
          f"paper: 196,940 of 2,000,000 = 9.85 %) in {elapsed:.2f} s")
    if len(ds):
        share = ((t >= 0.8) & (t <= 1.4)).float().mean().item()
        print(f"interception time: mean {t.mean():.3f} s, range [{t.min():.3f}, {t.max():.3f}] s, "
              f"{100 * share:.1f} % in [0.8, 1.4] s; flight samples {tuple(ds.flight_pos.shape)}")
    print(f"wrote {out} ({out.stat().st_size / 2**20:.0f} MiB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
