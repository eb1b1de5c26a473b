"""Two `badminton_rl.eval` reports side by side: the S3-against-S1+S2 check of issue 6.

    python tools/compare_evals.py outputs/eval_s12.json outputs/eval_s3.json [--out cmp.json]
    python tools/compare_evals.py a_seed1.json,a_seed2.json b_seed1.json,b_seed2.json

Prints each metric of report A (e.g. the S1+S2 policy, `stage=s12_only`) and B (the S3 policy) with
B's change relative to A: success, the means of the position and normal errors, swing speed, falls
per episode, and the energy and squared torque per hit (the acceptance asks B's energy and torque
per hit to be lower; the paper reports about 20 % less), the energy also by group of joints where
the reports have it (reports made before session 52 do not: "-"). Refuses reports that were not made
on the same targets (dataset seed, target count, stage conditions), since their numbers would not
compare. A comma-separated list on a side pools its reports (e.g. one policy on two held-out
datasets, `--dataset-seed 1` and `2`): counts add up, rates and means are weighted by the targets
(falls by the episodes); the two sides must list the same datasets in the same order. The success
difference is printed with its standard error (the two sides counted as independent samples; they
share the targets, and where that makes their hits correlate, as hard targets do, the true error is
smaller), and the falls as counts.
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
    ("  legs", ("energy_per_hit_by_group_J", "legs"), "J", True),
    ("  waist", ("energy_per_hit_by_group_J", "waist"), "J", True),
    ("  left arm", ("energy_per_hit_by_group_J", "left_arm"), "J", True),
    ("  racket arm", ("energy_per_hit_by_group_J", "racket_arm"), "J", True),
    ("torque^2 per hit", ("torque_sq_per_hit",), "(N m)^2", True),
)
SAME = ("dataset_seed", "targets", "stage_conditions")
#: metrics a pooled report averages over its reports' targets (the falls go by episodes)
BY_TARGETS = [path for _, path, _, _ in METRICS if path != ("falls_per_episode",)]


def _get(report: dict, path: tuple[str, ...]):
    v = report
    for k in path:
        v = v.get(k) if isinstance(v, dict) else None
    return v


def pool(reports: list[dict]) -> dict:
    """One report from several of the same policy and stage conditions on other targets: the
    target and fall counts add up, ``dataset_seed`` lists the reports' seeds, and each metric is
    the target-weighted mean (``falls_per_episode``: falls over episodes). Percentiles are not
    pooled. One report is returned as it is."""
    if len(reports) == 1:
        return reports[0]
    stages = {r.get("stage_conditions") for r in reports}
    if len(stages) > 1:
        raise ValueError(f"pooled reports differ in stage conditions: {sorted(map(str, stages))}")
    noises = {r.get("action_noise", 0.0) for r in reports}
    if len(noises) > 1:
        raise ValueError(f"pooled reports differ in action noise: {sorted(noises)}")
    n = [r["targets"] for r in reports]
    out: dict = {"policy": ", ".join(dict.fromkeys(str(r.get("policy")) for r in reports)),
                 "dataset_seed": [r.get("dataset_seed") for r in reports], "targets": sum(n),
                 "stage_conditions": stages.pop(), "action_noise": noises.pop()}
    for path in BY_TARGETS:
        vals = [_get(r, path) for r in reports]
        if any(v is None for v in vals):
            continue
        mean = sum(v * k for v, k in zip(vals, n)) / sum(n)
        if len(path) == 1:
            out[path[0]] = mean
        else:
            out.setdefault(path[0], {})[path[1]] = mean
    out["falls"] = sum(r["falls"] for r in reports)
    out["episodes_ended"] = sum(r["episodes_ended"] for r in reports)
    out["falls_per_episode"] = out["falls"] / max(out["episodes_ended"], 1)
    return out


def success_gap(a: dict, b: dict) -> tuple[float, float]:
    """B's success minus A's, and the standard error of that difference with the two counted as
    independent binomial samples of their target counts."""
    pa, pb = a["success_rate"], b["success_rate"]
    se = (pa * (1 - pa) / a["targets"] + pb * (1 - pb) / b["targets"]) ** 0.5
    return pb - pa, se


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
    ap.add_argument("a", help="report A (the reference, e.g. S1+S2); a,b,... pools reports")
    ap.add_argument("b", help="report B (e.g. S3); a,b,... pools reports")
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    try:
        a, b = (pool([json.loads(Path(p).read_text()) for p in side.split(",")])
                for side in (args.a, args.b))
        rows = compare(a, b)
    except (ValueError, OSError) as e:
        sys.exit(f"compare_evals: {e}")
    except KeyError as e:
        sys.exit(f"compare_evals: a report lacks {e} (not a badminton_rl.eval report?)")
    print(f"A: {a.get('policy')}  B: {b.get('policy')}  ({a.get('targets')} targets, "
          f"dataset seed {a.get('dataset_seed')}, {a.get('stage_conditions')} conditions)")
    print(f"{'metric':<22}{'A':>12}{'B':>12}{'B vs A':>10}")
    for r in rows:
        fa = "-" if r["a"] is None else f"{r['a']:.4g}"
        fb = "-" if r["b"] is None else f"{r['b']:.4g}"
        rel = "-" if r["rel"] is None else f"{100 * r['rel']:+.1f} %"
        print(f"{r['label'] + (' (' + r['unit'] + ')' if r['unit'] else ''):<22}{fa:>12}{fb:>12}{rel:>10}")
    gap, se = success_gap(a, b)
    print(f"success B - A: {100 * gap:+.1f} points (standard error {100 * se:.1f}, the sides "
          "independent)")
    if "falls" in a and "falls" in b:
        print(f"falls: A {a['falls']} of {a.get('episodes_ended')} episodes, "
              f"B {b['falls']} of {b.get('episodes_ended')}")
    if args.out:
        Path(args.out).write_text(json.dumps(rows, indent=1))
    return rows


if __name__ == "__main__":
    main()
