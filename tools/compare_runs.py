"""Do two training runs log the same curves? Compares every tensorboard scalar two run folders
share, step by step (``Perf/*`` timings excluded), and prints the largest differences.

    python tools/compare_runs.py /tmp/cmp/before /tmp/cmp/after [--atol 0] [--show 10]

Timings (``Perf/*``) and rsl-rl's ``*/time`` tags (logged against wall-clock seconds) are left
out. Use it for "no correctness lost" checks: the same stage, seed and world count on the CPU device
before and after a change must log identical values (bit-identical on CPU; exit code 1 when a
difference exceeds ``--atol``). On a GPU, physics is not bit-reproducible (atomics in contact
sums), so compare curves with a tolerance there instead.
"""

from __future__ import annotations

import argparse
import sys

from plot_curves import read_scalars


def compare(a: dict, b: dict, skip: tuple[str, ...] = ("Perf/",)) -> tuple[list, list, int]:
    """``(diffs, missing, n)``: ``(|d|, tag, step, a, b)`` sorted largest first, the tags only
    one run has, and the number of values compared. Tags starting with ``skip`` (timings) and
    rsl-rl's ``.../time`` tags (their step is the wall clock) are not compared."""
    tags = sorted(t for t in set(a) & set(b)
                  if not t.startswith(skip) and not t.endswith("/time"))
    missing = sorted(set(a) ^ set(b))
    diffs, n = [], 0
    for t in tags:
        va, vb = dict(a[t]), dict(b[t])
        for step in sorted(set(va) & set(vb)):
            n += 1
            diffs.append((abs(va[step] - vb[step]), t, step, va[step], vb[step]))
    diffs.sort(key=lambda d: (-d[0], d[1], d[2]))
    return diffs, missing, n


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_a")
    ap.add_argument("run_b")
    ap.add_argument("--atol", type=float, default=0.0)
    ap.add_argument("--show", type=int, default=10)
    args = ap.parse_args()
    diffs, missing, n = compare(read_scalars([args.run_a]), read_scalars([args.run_b]))
    if n == 0:
        print("no common scalars to compare", file=sys.stderr)
        return 2
    worst = diffs[0][0]
    steps = sorted({d[2] for d in diffs})
    print(f"{n} values compared ({len({d[1] for d in diffs})} tags, steps {steps[0]}..{steps[-1]});"
          f" largest |difference| {worst:.3g}; tags in one run only: {missing or 'none'}")
    for d, tag, step, va, vb in diffs[:args.show]:
        print(f"  {tag} @ {step}: {va:.6g} vs {vb:.6g} (|d| {d:.3g})")
    return 0 if worst <= args.atol else 1


if __name__ == "__main__":
    sys.exit(main())
