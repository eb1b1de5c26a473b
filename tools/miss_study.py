"""Which hits a policy misses: success and errors at the scheduled instants, binned by where the
target lies from the robot, by the instant's place in the episode and by the footwork it asked.

    python tools/miss_study.py --policy policies/target_known/policy.pt --worlds 170 \
        --targets 1000 --stage s3 --out outputs/miss_study.json

The held-out targets of ``python -m badminton_rl.eval`` (dataset seed 1) under ``--stage``'s
conditions, with the episode going on after its last instant as in training (1-2 s drawn; the eval
holds 2 s), so the success differs from the eval's by about a point. At every scheduled instant it
records the hit log's errors and, in the pelvis's heading frame at that instant, where the target is
(ahead ``x``, left ``y``, height ``z`` above the floor), how far in the plane the pelvis is from it,
how far the target moved from the previous one (the footwork asked), the time since the previous
instant, the mean speed in the plane that moving between the two asks (m/s, the distance over the
time), the racket's speed at the instant, the pelvis's top planar speed since the previous instant
and how far it moved in the plane, and the instant's index in the episode (0 = first). It prints one
table per quantity (success, mean position error and count per bin), a footwork summary (per bin of
the speed the move asks, for hits and misses apart: the pelvis's mean top speed and the share of the
target's move it covered) and writes every instant's numbers as JSON. A diagnostic: it says where
the errors' tail comes from, not why.
"""

from __future__ import annotations

import itertools
import json
import math

import torch

from badminton_rl.eval.hits import POS_TOL, hit_success
from badminton_rl.math3d import to_yaw_frame

#: bin edges (the outermost bins are open) per recorded quantity
BINS: dict[str, list[float]] = {
    "index": [0.5, 1.5, 2.5, 3.5, 4.5],
    "gap_s": [0.6, 0.8, 1.0, 1.2, 1.5],
    "target_x": [-0.2, 0.0, 0.2, 0.4, 0.6],
    "target_y": [-0.6, -0.4, -0.2, 0.0, 0.2, 0.4],
    "target_z": [1.5, 1.55, 1.6, 1.65],
    "plane_dist": [0.2, 0.3, 0.4, 0.5, 0.7],
    "moved": [0.25, 0.5, 0.75, 1.0, 1.5],
    "speed_needed": [0.5, 0.75, 1.0, 1.25, 1.5],
    "speed": [2.0, 2.5, 3.0, 3.5, 4.5],  # the racket's speed at the instant (m/s)
    # the pelvis between the previous instant and this one: its top speed in the plane (m/s)
    # and how far it moved in the plane (m); NaN before an episode's first instant
    "pelvis_peak_speed": [0.5, 0.75, 1.0, 1.25, 1.5],
    "pelvis_moved": [0.25, 0.5, 0.75, 1.0, 1.5],
}
#: the speed_needed bins of the footwork summary (m/s)
FOOTWORK_EDGES = [0.5, 0.75, 1.0]


class PelvisTracker:
    """Per world, the pelvis's top speed in the plane and where it stood at the last instant.

    ``update`` each control step with the pelvis velocity; ``take`` at an instant gives, for
    the worlds in the mask, the top planar speed since the previous instant and the planar
    distance from where the pelvis stood then, and starts the next interval there."""

    def __init__(self, n: int, device: torch.device | str):
        self.peak = torch.zeros(n, device=device)
        self.start = torch.full((n, 2), math.nan, device=device)

    def update(self, lin_vel_w: torch.Tensor) -> None:
        self.peak = torch.maximum(self.peak, lin_vel_w[:, :2].norm(dim=-1))

    def take(self, mask: torch.Tensor, pos_w: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        moved = (pos_w[mask, :2] - self.start[mask]).norm(dim=-1)
        peak = torch.where(torch.isnan(moved), math.nan, self.peak[mask])
        self.start[mask] = pos_w[mask, :2]
        self.peak[mask] = 0.0
        return peak, moved

    def reset(self, mask: torch.Tensor) -> None:
        """New episodes: no previous instant yet."""
        self.start[mask] = math.nan
        self.peak[mask] = 0.0


def footwork_summary(speed_needed: torch.Tensor, pelvis_peak: torch.Tensor,
                     pelvis_moved: torch.Tensor, moved: torch.Tensor, success: torch.Tensor,
                     edges: list[float] = FOOTWORK_EDGES) -> list[dict]:
    """Per bin of the speed a move asks: for its hits and its misses apart, the count, the
    pelvis's mean top speed and the mean share of the target's move that the pelvis covered
    (pelvis_moved / moved). Says whether the legs that arrive late were slow or went astray."""
    ok = ~torch.isnan(speed_needed)
    v, pk, cover, s = (speed_needed[ok], pelvis_peak[ok],
                       pelvis_moved[ok] / moved[ok].clamp_min(1e-6), success[ok])
    idx, labels = bin_index(v, edges)
    rows = []
    for b, label in enumerate(labels):
        row: dict = {"bin": label}
        for name, sel in (("hits", s), ("misses", ~s)):
            m = (idx == b) & sel
            n = int(m.sum())
            row[name] = {"count": n,
                         "pelvis_peak_speed": float(pk[m].mean()) if n else float("nan"),
                         "coverage": float(cover[m].mean()) if n else float("nan")}
        rows.append(row)
    return rows


def bin_index(values: torch.Tensor, edges: list[float]) -> tuple[torch.Tensor, list[str]]:
    """The bin of each value (``edges`` inner edges; the first bin is ``< edges[0]``, the last
    ``>= edges[-1]``, left-closed) and the bins' labels."""
    idx = torch.bucketize(values, torch.tensor(edges, dtype=values.dtype), right=True)
    bounds = ["-inf", *(f"{e:g}" for e in edges), "inf"]
    return idx, [f"[{lo}, {hi})" for lo, hi in itertools.pairwise(bounds)]


def binned(values: torch.Tensor, success: torch.Tensor, pos_err: torch.Tensor,
           edges: list[float]) -> list[dict]:
    """Per bin of ``values`` (:func:`bin_index`): the count, the success rate and the mean
    position error. Values that are NaN (e.g. the gap before an episode's first instant) are
    left out."""
    ok = ~torch.isnan(values)
    v, s, p = values[ok], success[ok].float(), pos_err[ok]
    idx, labels = bin_index(v, edges)
    rows = []
    for b, label in enumerate(labels):
        m = idx == b
        n = int(m.sum())
        rows.append({"bin": label, "count": n,
                     "success": float(s[m].mean()) if n else float("nan"),
                     "pos_err_mean": float(p[m].mean()) if n else float("nan")})
    return rows


def target_in_heading_frame(target_w: torch.Tensor, base_w: torch.Tensor,
                            base_yaw: torch.Tensor) -> torch.Tensor:
    """The target relative to the pelvis, turned by minus the pelvis yaw (x ahead, y left);
    z is the target's own height above the floor."""
    out = to_yaw_frame(target_w - base_w, base_yaw)
    out[..., 2] = target_w[..., 2]
    return out


def main(argv: list[str] | None = None) -> dict:
    from badminton_rl.eval import study_env_and_policy, study_parser
    from badminton_rl.mdp.state import NO_PREVIOUS_HIT_S

    ap = study_parser(__doc__.splitlines()[0], worlds=170, stage="s3")
    ap.add_argument("--targets", type=int, default=1000)
    ap.add_argument("--out", default=None, help="write the JSON here too")
    a = ap.parse_args(argv)
    env, policy = study_env_and_policy(a)
    n = env.num_envs
    index = torch.zeros(n, dtype=torch.long, device=env.device)
    prev_target = torch.full((n, 3), math.nan, device=env.device)
    pelvis = PelvisTracker(n, env.device)
    rows: dict[str, list[torch.Tensor]] = {k: [] for k in ("pos_err", "ori_err", *BINS)}
    obs = env.get_observations()
    hits = steps = 0
    max_steps = 50 * env.max_episode_length
    with torch.inference_mode():
        while hits < a.targets and steps < max_steps:
            obs, _, dones, _ = env.step(policy(obs["policy"]))
            steps += 1
            s, last = env.step_state, env.hitlog.last
            m = last["mask"]
            pelvis.update(s.robot.base_lin_vel_w)
            if m.any():
                t = s.target
                rel = target_in_heading_frame(t.pos_w[m], s.robot.base_pos_w[m],
                                              s.robot.base_yaw[m])
                gap = torch.where(t.time_since_hit[m] >= NO_PREVIOUS_HIT_S, math.nan,
                                  t.time_since_hit[m])
                new = {"pos_err": last["pos_err"][m], "ori_err": last["ori_err"][m],
                       "speed": last["speed"][m], "index": index[m].float(), "gap_s": gap,
                       "target_x": rel[:, 0], "target_y": rel[:, 1], "target_z": rel[:, 2],
                       "plane_dist": rel[:, :2].norm(dim=-1),
                       "moved": (t.pos_w[m, :2] - prev_target[m, :2]).norm(dim=-1)}
                new["speed_needed"] = new["moved"] / new["gap_s"]
                new["pelvis_peak_speed"], new["pelvis_moved"] = pelvis.take(
                    m, s.robot.base_pos_w)
                for key, v in new.items():
                    rows[key].append(v.cpu())
                prev_target[m] = t.pos_w[m]
                index[m] += 1
                hits += int(m.sum())
            index[dones] = 0
            prev_target[dones] = math.nan
            pelvis.reset(dones)
            if steps % 250 == 0:
                print(f"  [miss_study] step {steps}: {hits}/{a.targets} instants", flush=True)
    cat = {k: torch.cat(v)[: a.targets] for k, v in rows.items()}
    ok = hit_success(cat["pos_err"], cat["ori_err"])
    report = {"policy": a.policy, "stage": a.stage, "worlds": a.worlds,
              "instants": int(ok.numel()), "success": float(ok.float().mean()),
              "tables": {k: binned(cat[k], ok, cat["pos_err"], e) for k, e in BINS.items()},
              "footwork": footwork_summary(cat["speed_needed"], cat["pelvis_peak_speed"],
                                           cat["pelvis_moved"], cat["moved"], ok),
              "instants_data": {k: v.tolist() for k, v in cat.items()}}
    print(f"{report['instants']} instants, success {report['success']:.1%} "
          f"(stage {a.stage} conditions); position misses (>= {POS_TOL} m): "
          f"{int((cat['pos_err'] >= POS_TOL).sum())}")
    for k, table in report["tables"].items():
        print(f"  {k}:")
        for r in table:
            print(f"    {r['bin']:>14}  n={r['count']:4d}  success {r['success']:6.1%}  "
                  f"pos_err {r['pos_err_mean']:.3f} m")
    print("  footwork (by the speed the move asks): the pelvis's mean top speed and the share of"
          " the move it covered, hits | misses:")
    for r in report["footwork"]:
        h, x = r["hits"], r["misses"]
        print(f"    {r['bin']:>14}  hits n={h['count']:4d} peak {h['pelvis_peak_speed']:.2f} m/s "
              f"cover {h['coverage']:.2f} | misses n={x['count']:4d} peak "
              f"{x['pelvis_peak_speed']:.2f} m/s cover {x['coverage']:.2f}")
    if a.out:
        with open(a.out, "w") as f:
            json.dump(report, f)
    return report


if __name__ == "__main__":
    main()
