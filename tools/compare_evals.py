"""Two `badminton_rl.eval` reports side by side: the S3-against-S1+S2 check of issue 6.

    python tools/compare_evals.py outputs/eval_s12.json outputs/eval_s3.json [--out cmp.json]

Prints each metric of report A (e.g. the S1+S2 policy, `stage=s12_only`) and B (the S3 policy)
with B's change relative to A: success, the means of the position and normal errors, swing
speed, falls per episode, and the energy and squared torque per hit (the acceptance asks B's
energy and torque per hit to be lower; the paper reports about 20 % less). Refuses reports that
were not made on the same targets (dataset seed, target count, stage conditions), since their
numbers would not compare.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

#: (label, key path in the report, unit, lower is better)
METRICS = (
    ("success", ("success_rate",), "", False),
    ("within 0.10 m", ("position_ok_rate",), "", False),
    ("within 0.2 rad", ("normal_ok_rate",), "", False),
    ("position error mean", ("position_error_m", "mean"), "m", True),
    ("normal error mean", ("normal_error_rad", "mean"), "rad", True),
    ("swing speed mean", ("swing_speed_mps", "mean"), "m/s", False),
    ("falls per episode", ("falls_per_episode",), "", True),
    ("energy per hit", ("energy_per_hit_J",), "J", True),
    ("torque^2 per hit", ("torque_sq_per_hit",), "(N m)^2", True),
)
SAME = ("dataset_seed", "targets", "stage_conditions")


def _get(report: dict, path: tuple[str, ...]):
    v = report
    for k in path:
        v = v.get(k) if isinstance(v, dict) else None
    return v


def compare(a: dict, b: dict) -> list[dict]:
    """One row per metric: ``label, unit, a, b, rel`` (B relative to A, None where A is 0 or a
    value is missing) and ``better`` (whether B improves on A)."""
    diff = [k for k in SAME if a.get(k) != b.get(k)]
    if diff:
        raise ValueError("the reports were not made on the same targets: "
                         + ", ".join(f"{k} {a.get(k)!r} vs {b.get(k)!r}" for k in diff))
    rows = []
    for label, path, unit, lower in METRICS:
        va, vb = _get(a, path), _get(b, path)
        rel = None if va in (None, 0) or vb is None else (vb - va) / abs(va)
        better = None if va is None or vb is None else (vb < va if lower else vb > va)
        rows.append({"label": label, "unit": unit, "a": va, "b": vb, "rel": rel, "better": better})
    return rows


def main(argv: list[str] | None = None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a", help="report A (the reference, e.g. S1+S2)")
    ap.add_argument("b", help="report B (e.g. S3)")
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    a, b = (json.loads(Path(p).read_text()) for p in (args.a, args.b))
    try:
        rows = compare(a, b)
    except ValueError as e:
        sys.exit(f"compare_evals: {e}")
    print(f"A: {a.get('policy')}  B: {b.get('policy')}  ({a.get('targets')} targets, "
          f"dataset seed {a.get('dataset_seed')}, {a.get('stage_conditions')} conditions)")
    print(f"{'metric':<22}{'A':>12}{'B':>12}{'B vs A':>10}")
    for r in rows:
        fa = "-" if r["a"] is None else f"{r['a']:.4g}"
        fb = "-" if r["b"] is None else f"{r['b']:.4g}"
        rel = "-" if r["rel"] is None else f"{100 * r['rel']:+.1f} %"
        print(f"{r['label'] + (' (' + r['unit'] + ')' if r['unit'] else ''):<22}{fa:>12}{fb:>12}{rel:>10}")
    if args.out:
        Path(args.out).write_text(json.dumps(rows, indent=1))
    return rows


if __name__ == "__main__":
    main()
