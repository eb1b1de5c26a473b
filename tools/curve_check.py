"""Do two configurations learn the same curve, within the seed-to-seed noise? (issue 8's
"no correctness lost" check on a GPU, where physics is not bit-reproducible.)

    python tools/curve_check.py --a runs/base_1 runs/base_2 --b runs/mp_1 runs/mp_2 \\
        [--tag Train/mean_reward] [--block 10]

Each run folder holds one training run's tensorboard events (same stage, world count and
iterations; different seeds within a group). The tag is averaged over blocks of ``--block``
iterations; in each block the difference of the two groups' means is compared with the noise,
the larger of the two groups' seed spreads (max - min of the runs' block means). Prints one row
per block; exit code 1 when more than half the blocks differ by more than the noise. With two
seeds per group the noise estimate is crude: read the rows, not only the verdict.
"""

from __future__ import annotations

import argparse
import sys

from plot_curves import read_scalars


def block_means(series: list[tuple[int, float]], block: int) -> dict[int, float]:
    """``{block index: mean value}`` of ``(step, value)`` pairs, steps grouped by ``step // block``."""
    sums: dict[int, list[float]] = {}
    for step, v in series:
        sums.setdefault(step // block, []).append(v)
    return {k: sum(v) / len(v) for k, v in sorted(sums.items())}


def compare_groups(a: list[dict[int, float]], b: list[dict[int, float]]) -> list[dict]:
    """One row per block every run has: both groups' means, their difference (b - a), the noise
    (the larger seed spread) and whether the difference is within it."""
    if len(a) < 2 or len(b) < 2:
        raise ValueError("each group needs at least two runs (seeds) to estimate the noise")
    blocks = sorted(set.intersection(*(set(r) for r in a + b)))
    rows = []
    for k in blocks:
        va, vb = [r[k] for r in a], [r[k] for r in b]
        ma, mb = sum(va) / len(va), sum(vb) / len(vb)
        noise = max(max(va) - min(va), max(vb) - min(vb))
        rows.append({"block": k, "a": ma, "b": mb, "diff": mb - ma, "noise": noise,
                     "within": abs(mb - ma) <= noise})
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--a", nargs="+", required=True, help="run folders of the baseline")
    ap.add_argument("--b", nargs="+", required=True, help="run folders of the variant")
    ap.add_argument("--tag", default="Train/mean_reward")
    ap.add_argument("--block", type=int, default=10, help="iterations per block")
    args = ap.parse_args()
    groups = []
    for paths in (args.a, args.b):
        runs = []
        for p in paths:
            series = read_scalars([p], [args.tag])[args.tag]
            if not series:
                raise SystemExit(f"no {args.tag} in {p}")
            runs.append(block_means(series, args.block))
        groups.append(runs)
    rows = compare_groups(*groups)
    print(f"{args.tag}, blocks of {args.block} iterations; a: {len(args.a)} runs, b: {len(args.b)} runs")
    print("iterations     a mean     b mean   b - a   noise  within")
    for r in rows:
        lo = r["block"] * args.block
        print(f"{lo:4d}-{lo + args.block - 1:<4d} {r['a']:10.3f} {r['b']:10.3f} {r['diff']:7.3f} "
              f"{r['noise']:7.3f}  {'yes' if r['within'] else 'NO'}")
    n_out = sum(not r["within"] for r in rows)
    print(f"{len(rows) - n_out} of {len(rows)} blocks within the seed noise")
    return 1 if n_out > len(rows) / 2 else 0


if __name__ == "__main__":
    sys.exit(main())
