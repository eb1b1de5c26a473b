"""Where the racket is at the scheduled instants, in the pelvis' yaw frame, against the target.

    python tools/probe_hits.py --policy policies/target_known/policy.pt --worlds 8 --steps 330

A diagnostic for "why does it not hit": for every scheduled instant it records target and
racket centre relative to the pelvis, rotated by the pelvis yaw (x forward, y left, z up), and
prints their means and spreads. A racket whose position barely varies while the targets do
means the arm ignores the target; a constant height gap shows an arm that does not reach the
hitting plane. The same for the racket-face normal against the target normal n* (unit vectors,
same frame): a normal error with a constant mean direction is a pose the arm cannot reach or
has not found, a scattered one is timing. Stage s2's conditions by default (no randomisation);
held-out targets (seed 1).
"""

from __future__ import annotations

import itertools
import json

import torch

from badminton_rl.math3d import angle_between, quat_axis, to_yaw_frame


def _axis_corr(a: torch.Tensor, b: torch.Tensor) -> list[float]:
    """Pearson correlation of ``a`` and ``b`` ``(M, 3)`` per axis."""
    return [torch.corrcoef(torch.stack([a[:, k], b[:, k]]))[0, 1].item() for k in range(3)]


def error_along_normal(d: torch.Tensor, n: torch.Tensor, v: torch.Tensor
                       ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Racket-minus-target offsets ``d`` (N, 3) split by the unit target normals ``n``: the
    signed part along ``n`` (m; negative = short of the target along the swing direction),
    the size of the rest (m), and the racket velocity ``v`` along ``n`` (m/s)."""
    along = (d * n).sum(-1)
    across = (d - along.unsqueeze(-1) * n).norm(dim=-1)
    return along, across, (v * n).sum(-1)


#: the bins of the stance split (target offset from the pelvis, yaw frame, m)
SPLIT_X = (-0.2, 0.1, 0.3)
SPLIT_Y = (-0.45, -0.15, 0.15)


def stance_split(t: torch.Tensor, ok: torch.Tensor, ori_err: torch.Tensor,
                 xs: tuple[float, ...] = SPLIT_X, ys: tuple[float, ...] = SPLIT_Y) -> list[dict]:
    """Success and mean normal error by where the target is relative to the pelvis at the
    instant: ``t`` (M, 3) target minus pelvis in the yaw frame, ``ok`` (M,) success, ``ori_err``
    (M,) rad; bins split at ``xs`` (forward) and ``ys`` (left), open at both ends. One row per
    non-empty cell: ``x``, ``y`` (the bin's index pair), ``n``, ``success``, ``ori_err``."""
    ix = torch.bucketize(t[:, 0].contiguous(), torch.tensor(xs, dtype=t.dtype))
    iy = torch.bucketize(t[:, 1].contiguous(), torch.tensor(ys, dtype=t.dtype))
    rows = []
    for i in range(len(xs) + 1):
        for j in range(len(ys) + 1):
            m = (ix == i) & (iy == j)
            if m.any():
                rows.append({"x": i, "y": j, "n": int(m.sum()), "success": ok[m].float().mean().item(),
                             "ori_err": ori_err[m].mean().item()})
    return rows


def main(argv: list[str] | None = None) -> dict:
    from badminton_rl.eval import study_env_and_policy, study_parser
    from badminton_rl.eval.hits import hit_success, success_split

    ap = study_parser(__doc__.splitlines()[0], worlds=8)
    ap.add_argument("--steps", type=int, default=330)
    ap.add_argument("--dump", default=None,
                    help="also torch.save the per-instant vectors (target and racket relative to "
                         "the pelvis, normals, racket and pelvis velocities; pelvis yaw frame) "
                         "to this file for further analysis")
    a = ap.parse_args(argv)
    env, policy = study_env_and_policy(a)
    tgt, rkt, n_tgt, n_rkt, v_rkt, v_base = [], [], [], [], [], []
    obs = env.get_observations()
    with torch.inference_mode():
        for _ in range(a.steps):
            obs, *_ = env.step(policy(obs["policy"]))
            s = env.step_state
            m = s.target.hit_now
            base, yaw = s.robot.base_pos_w[m], s.robot.base_yaw[m].reshape(-1)
            tgt.append(to_yaw_frame(s.target.pos_w[m] - base, yaw))
            rkt.append(to_yaw_frame(s.racket.pos_w[m] - base, yaw))
            n_tgt.append(to_yaw_frame(quat_axis(s.target.quat_w[m], 2), yaw))
            n_rkt.append(to_yaw_frame(quat_axis(s.racket.quat_w[m], 2), yaw))
            v_rkt.append(to_yaw_frame(s.racket.lin_vel_w[m], yaw))
            v_base.append(to_yaw_frame(s.robot.base_lin_vel_w[m], yaw))
    t, r = torch.cat(tgt).cpu(), torch.cat(rkt).cpu()
    nt, nr, v = torch.cat(n_tgt).cpu(), torch.cat(n_rkt).cpu(), torch.cat(v_rkt).cpu()
    if len(t) == 0:
        raise SystemExit(f"no scheduled instant in {a.steps} steps: run longer (--steps)")
    if a.dump:
        torch.save({"target": t, "racket": r, "target_normal": nt, "racket_normal": nr,
                    "racket_vel": v, "pelvis_vel": torch.cat(v_base).cpu()}, a.dump)
    err, ori = (r - t).norm(dim=-1), angle_between(nr, nt)
    along, across, v_n = error_along_normal(r - t, nt, v)
    rep = {"instants": len(t),
           "target_minus_pelvis_mean_m": t.mean(0).tolist(), "target_minus_pelvis_std_m": t.std(0).tolist(),
           "racket_minus_pelvis_mean_m": r.mean(0).tolist(), "racket_minus_pelvis_std_m": r.std(0).tolist(),
           "position_error_mean_m": err.mean().item(),
           "racket_target_correlation_xyz": _axis_corr(t, r),
           "target_normal_mean": nt.mean(0).tolist(), "target_normal_std": nt.std(0).tolist(),
           "racket_normal_mean": nr.mean(0).tolist(), "racket_normal_std": nr.std(0).tolist(),
           "normal_error_mean_rad": ori.mean().item(),
           "normal_error_of_the_means_rad": angle_between(nr.mean(0), nt.mean(0)).item(),
           "racket_target_normal_correlation_xyz": _axis_corr(nt, nr),
           "error_along_normal_mean_m": along.mean().item(), "error_along_normal_std_m": along.std().item(),
           "error_across_normal_mean_m": across.mean().item(),
           "speed_along_normal_mean_mps": v_n.mean().item(),
           "lag_mean_s": (-along.mean() / v_n.mean().clamp(min=0.1)).item()}
    rep.update(success_split(err, ori), target_ahead_0p1_share=(t[:, 0] > 0.1).float().mean().item(),
               stance_split=stance_split(t, hit_success(err, ori), ori))
    fmt = lambda v: "(" + ", ".join(f"{x:+.2f}" for x in v) + ")"
    print(f"{rep['instants']} instants; pelvis yaw frame (x forward, y left, z up), m")
    print(f"  target - pelvis: mean {fmt(rep['target_minus_pelvis_mean_m'])}  "
          f"std {fmt(rep['target_minus_pelvis_std_m'])}")
    print(f"  racket - pelvis: mean {fmt(rep['racket_minus_pelvis_mean_m'])}  "
          f"std {fmt(rep['racket_minus_pelvis_std_m'])}")
    print(f"  position error mean {rep['position_error_mean_m']:.3f} m; racket-target correlation "
          f"per axis {fmt(rep['racket_target_correlation_xyz'])}")
    print(f"  target normal: mean {fmt(rep['target_normal_mean'])}  std {fmt(rep['target_normal_std'])}")
    print(f"  racket normal: mean {fmt(rep['racket_normal_mean'])}  std {fmt(rep['racket_normal_std'])}")
    print(f"  normal error mean {rep['normal_error_mean_rad']:.3f} rad (between the mean normals "
          f"{rep['normal_error_of_the_means_rad']:.3f}); correlation per axis "
          f"{fmt(rep['racket_target_normal_correlation_xyz'])}")
    print(f"  error along the target normal (racket - target, + = past it) mean "
          f"{rep['error_along_normal_mean_m']:+.3f} m, std {rep['error_along_normal_std_m']:.3f}; "
          f"across it {rep['error_across_normal_mean_m']:.3f} m; racket speed along the normal "
          f"{rep['speed_along_normal_mean_mps']:.2f} m/s, so on average the racket is "
          f"{1000 * rep['lag_mean_s']:+.0f} ms late (mean error along / mean speed along)")
    print(f"  success {rep['success_rate']:.2f} (within 0.10 m {rep['position_ok_rate']:.2f}, "
          f"within 0.2 rad {rep['normal_ok_rate']:.2f}); target more than 0.1 m ahead of the "
          f"pelvis at {100 * rep['target_ahead_0p1_share']:.0f} % of the instants")
    edges = lambda e: [f"< {e[0]:+.2f}"] + [f"{a:+.2f}..{b:+.2f}" for a, b in itertools.pairwise(e)] + [f"> {e[-1]:+.2f}"]
    xl, yl = edges(SPLIT_X), edges(SPLIT_Y)
    print("  success / normal error (n) by the target's offset from the pelvis, rows x (forward), "
          "columns y (left): " + " | ".join(yl))
    for i, lab in enumerate(xl):
        cells = {r["y"]: r for r in rep["stance_split"] if r["x"] == i}
        print(f"    x {lab:>12}: " + " | ".join(
            f"{cells[j]['success']:.2f} / {cells[j]['ori_err']:.2f} ({cells[j]['n']})" if j in cells
            else "-" for j in range(len(yl))))
    print(json.dumps(rep))
    return rep


if __name__ == "__main__":
    main()
