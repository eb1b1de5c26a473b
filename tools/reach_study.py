"""Can the racket reach the hit targets at all? A kinematic study of the MJCF's racket mount.

    python tools/reach_study.py --targets 300 --limit-ratio 0.9 --seed 3            # the MJCF's mount
    python tools/reach_study.py --base-xyaxes 0.8776 0.4794 0 0.4794 -0.8776 0 \
        --tilt 0 -25 --roll 0 -15 --targets 300 --limit-ratio 0.9 --seed 3        # v1 and turns of it

For each of ``--targets`` held-out hit targets (position height and racket normal n*, from the
dataset) it solves a damped-least-squares IK over what the policy can move to place the racket:
the pelvis position in the plane (footwork), the pelvis yaw within ``--max-yaw`` of facing the
net, the waist yaw and the right arm's four joints, with the legs at the home stance (with
``--drop``/``--lean`` each solution is then refined with the pelvis also lowered and pitched,
as a crouch or a lean might; the better of the two counts) and every
joint kept inside ``--limit-ratio`` of its range (the share that the ``dof_pos_limit`` cost
leaves free). A target counts as reachable when the best of ``--starts`` solves puts the racket
centre within ``--pos-tol`` m and its face normal within ``--ori-tol`` rad of n*.

``--roll`` turns the racket in the hand about its own shaft axis (degrees, applied to the
compiled model, the file is not changed): the racket centre stays where it is, only the face
normal turns. ``--tilt`` turns it first about its own y-axis at the grip (a fixed "wrist
cock"). Both turn the MJCF's mount, or ``--base-xyaxes`` (the racket body's ``xyaxes`` in the
forearm frame) instead: the v1 mount is ``--base-xyaxes 0.8776 0.4794 0 0.4794 -0.8776 0``
(shaft perpendicular to the forearm, face normal along it; tilt -90 would put the shaft along
the forearm), and v2, today's MJCF, is v1 with tilt -25 and roll -15. Every (tilt, roll) pair
is tried: this is what a fixed grip without a wrist decides. Kinematics only (no balance,
no speed), so a reachable pose is necessary for a hit, not sufficient.

``--stance-x X... [--stance-y Y...]`` maps the stances instead: the pelvis held at home (position
and yaw; with ``--drop``/``--lean`` its height and pitch still move, as above), each target's height and normal placed at every offset (x ahead of
the pelvis, y left of it), the reachable fraction per offset. Where the feet must bring the
pelvis for the arm to hit: ``--targets 60 --seed 3 --limit-ratio 0.9 --pos-tol 0.1 --ori-tol
0.2 --stance-x -0.5 -0.4 ... 0.4 --stance-y -0.7 -0.5 -0.3 -0.1 0.1 0.3`` (TRAINING.md).

It also prints, per arm joint, the policy action that holds the reached poses, ``(q -
q_home) / --action-scale`` (mean and p90 of its magnitude over the reached targets): how far
from the home pose, in action units, the policy must push the arm to hit.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import mujoco
import numpy as np
import torch

from badminton_rl.math3d import quat_axis

ROOT = Path(__file__).resolve().parents[1]
ARM = ["waist_yaw", "right_shoulder_pitch", "right_shoulder_roll", "right_shoulder_yaw",
       "right_elbow_pitch"]


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, a, b)
    return out


def xyaxes_quat(xyaxes: list[float]) -> np.ndarray:
    """The quaternion of an MJCF ``xyaxes`` frame (x, y given; z = x cross y)."""
    x, y = np.asarray(xyaxes[:3], float), np.asarray(xyaxes[3:], float)
    x /= np.linalg.norm(x)
    y -= (y @ x) * x
    y /= np.linalg.norm(y)
    mat = np.stack([x, y, np.cross(x, y)], axis=1)  # columns: the frame's axes
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, mat.reshape(-1))
    return q


class ReachIK:
    def __init__(self, roll_deg: float = 0.0, limit_ratio: float = 0.95, max_yaw: float = 0.5,
                 tilt_deg: float = 0.0, base_xyaxes: list[float] | None = None,
                 drop: float = 0.0, lean: float = 0.0, fix_base: bool = False):
        self.m = mujoco.MjModel.from_xml_path(str(ROOT / "robots" / "humanoid21" / "scene.xml"))
        self.d = mujoco.MjData(self.m)
        m = self.m
        rb = m.body("racket").id
        base = m.body_quat[rb].copy() if base_xyaxes is None else xyaxes_quat(base_xyaxes)
        h, t = math.radians(roll_deg) / 2, math.radians(tilt_deg) / 2
        q = quat_mul(base, np.array([math.cos(t), 0, math.sin(t), 0]))
        m.body_quat[rb] = quat_mul(q, np.array([math.cos(h), math.sin(h), 0, 0]))
        mujoco.mj_resetDataKeyframe(m, self.d, m.key("home").id)
        self.q0 = self.d.qpos.copy()
        self.site = m.site("racket_center").id
        j = [m.joint(n).id for n in ARM]
        self.qadr = np.array([m.jnt_qposadr[i] for i in j])
        self.arm_dofs = [m.jnt_dofadr[i] for i in j]
        lo, hi = m.jnt_range[j, 0], m.jnt_range[j, 1]
        mid, half = (lo + hi) / 2, (hi - lo) / 2 * limit_ratio
        self.lo, self.hi = mid - half, mid + half
        self.max_yaw, self.drop, self.lean = max_yaw, drop, lean
        self.fix_base = fix_base  # pelvis position and yaw held at home: the arm (and legs) only

    def _set(self, base: dict, q: np.ndarray) -> None:
        d = self.d
        d.qpos[:] = self.q0
        d.qpos[0:2] = self.q0[0:2] + base["xy"]
        d.qpos[2] = self.q0[2] + base["z"]
        yaw, pitch = base["yaw"], base["pitch"]
        quat = quat_mul(np.array([math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)]), self.q0[3:7])
        d.qpos[3:7] = quat_mul(quat, np.array([math.cos(pitch / 2), 0, math.sin(pitch / 2), 0]))
        d.qpos[self.qadr] = q
        mujoco.mj_kinematics(self.m, d)
        mujoco.mj_comPos(self.m, d)

    def _racket(self) -> tuple[np.ndarray, np.ndarray]:
        """The racket centre and its face normal (the site's z-axis), world frame."""
        return self.d.site_xpos[self.site], self.d.site_xmat[self.site].reshape(3, 3)[:, 2]

    def _errors(self, p_star: np.ndarray, n_star: np.ndarray) -> tuple[float, float]:
        p, n = self._racket()
        return (float(np.linalg.norm(p_star - p)),
                float(math.acos(max(-1.0, min(1.0, float(n @ n_star))))))

    def _descend(self, base: dict, q: np.ndarray, p_star, n_star, iters: int, legs: bool,
                 w_ori: float) -> tuple[dict, np.ndarray]:
        """Damped least squares over the pelvis (free joint dofs: x, y (0, 1), yaw (5); with
        ``legs`` also height (2) and pitch about its own y (4), standing in for a crouch and a
        lean, bounded by ``drop`` (m, down only) and ``lean`` (rad)) and the arm."""
        dofs = ([] if self.fix_base else [0, 1]) + ([2, 4] if legs else []) + ([] if self.fix_base else [5])
        cols = np.array(dofs + self.arm_dofs)
        nb = len(dofs)
        jp, jr = np.zeros((3, self.m.nv)), np.zeros((3, self.m.nv))
        for _ in range(iters):
            self._set(base, q)
            p, n = self._racket()
            e = np.concatenate([p_star - p, w_ori * np.cross(n, n_star)])
            mujoco.mj_jacSite(self.m, self.d, jp, jr, self.site)
            J = np.vstack([jp[:, cols], w_ori * jr[:, cols]])
            dq = 0.5 * J.T @ np.linalg.solve(J @ J.T + 1e-3 * np.eye(6), e)
            step = dict(zip(dofs, dq[:nb]))
            base = {"xy": base["xy"] + np.array([step.get(0, 0.0), step.get(1, 0.0)]),
                    "z": float(np.clip(base["z"] + step.get(2, 0.0), -self.drop, 0.0)),
                    "pitch": float(np.clip(base["pitch"] + step.get(4, 0.0), -self.lean, self.lean)),
                    "yaw": float(np.clip(base["yaw"] + step.get(5, 0.0), -self.max_yaw, self.max_yaw))}
            q = np.clip(q + dq[nb:], self.lo, self.hi)
        self._set(base, q)
        return base, q

    def solve(self, p_star: np.ndarray, n_star: np.ndarray, starts: int, iters: int,
              rng: np.random.Generator, w_ori: float = 0.5, pos_tol: float = 0.05,
              ori_tol: float = 0.1) -> tuple[float, float]:
        """Best (position error m, normal error rad) over ``starts`` starts: a solution within
        both tolerances first, then the smaller ``e_pos + 0.5 e_ori``. With ``drop`` or ``lean``
        each start's legs-at-home solution is refined with the pelvis height and pitch freed
        too and the better of the two kept, so freeing them never reports less reach."""
        def key(r: tuple[float, float]) -> tuple[bool, float]:
            return (not (r[0] < pos_tol and r[1] < ori_tol), r[0] + 0.5 * r[1])

        best, self.best_q = (math.inf, math.inf), None
        legs = self.drop > 0 or self.lean > 0
        for s in range(starts):
            xy = np.zeros(2) if self.fix_base else p_star[:2] - self.q0[:2] + rng.normal(0, 0.2, 2)
            base = {"xy": xy, "z": 0.0, "pitch": 0.0, "yaw": 0.0}
            q = self.q0[self.qadr].copy() if s == 0 else rng.uniform(self.lo, self.hi)
            base, q = self._descend(base, q, p_star, n_star, iters, False, w_ori)
            results = [(self._errors(p_star, n_star), q.copy())]
            if legs:
                _, q_legs = self._descend(base, q, p_star, n_star, iters, True, w_ori)
                results.append((self._errors(p_star, n_star), q_legs.copy()))
            for r, q_r in results:
                if key(r) < key(best):
                    best, self.best_q = r, q_r  # best_q: the arm joints of the best solution
        return best


def load_targets(path: Path, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    data = torch.load(path, weights_only=True)
    data = data.get("tensors", data) if isinstance(data, dict) else data
    pos, quat = data["hit_pos"], data["hit_quat"]
    idx = torch.randperm(len(pos), generator=torch.Generator().manual_seed(seed))[:n]
    normal = quat_axis(quat[idx], 2)  # n*: the target frame's z-axis
    return pos[idx].numpy().astype(float), normal.numpy().astype(float)


def stance_map(ik: ReachIK, heights: np.ndarray, normals: np.ndarray, xs: list[float],
               ys: list[float], starts: int, iters: int, rng: np.random.Generator,
               pos_tol: float, ori_tol: float) -> list[dict]:
    """Which stances can hit: for each offset ``(x, y)`` of the target from the pelvis (m, the
    home pelvis frame: x forward to the net, y left) the fraction of the targets (their heights
    and normals n*) that the arm reaches within both tolerances with the pelvis held at home
    (``ik.fix_base``), and the median errors."""
    if not ik.fix_base:
        raise ValueError("stance_map needs a ReachIK with fix_base=True")
    cells = []
    for x in xs:
        for y in ys:
            err = np.array([ik.solve(np.array([ik.q0[0] + x, ik.q0[1] + y, h]), n, starts, iters,
                                     rng, pos_tol=pos_tol, ori_tol=ori_tol)
                            for h, n in zip(heights, normals)])
            ok = (err[:, 0] < pos_tol) & (err[:, 1] < ori_tol)
            cells.append({"x": x, "y": y, "reachable": float(ok.mean()),
                          "pos_err_p50_m": float(np.median(err[:, 0])),
                          "ori_err_p50_rad": float(np.median(err[:, 1]))})
    return cells


def _stance_main(a: argparse.Namespace, pos: np.ndarray, normal: np.ndarray) -> list[dict]:
    if len(a.roll) > 1 or len(a.tilt) > 1:
        raise SystemExit("reach_study: the stance map is of one mount: give one --roll and one --tilt")
    ik = ReachIK(a.roll[0], a.limit_ratio, a.max_yaw, a.tilt[0], a.base_xyaxes, a.drop, a.lean,
                 fix_base=True)
    cells = stance_map(ik, pos[:, 2], normal, a.stance_x, a.stance_y, a.starts, a.iters,
                       np.random.default_rng(a.seed), a.pos_tol, a.ori_tol)
    print(f"reachable fraction of {a.targets} targets (heights and normals) with the pelvis held "
          f"at home, within {a.pos_tol} m and {a.ori_tol} rad; rows: target x ahead of the "
          "pelvis (m), columns: y left of it (m)")
    print("x \\ y  " + "".join(f"{y:>8.2f}" for y in a.stance_y))
    for x in a.stance_x:
        row = [c for c in cells if c["x"] == x]
        print(f"{x:+6.2f}  " + "".join(f"{c['reachable']:>8.2f}" for c in row), flush=True)
    if a.out:
        Path(a.out).write_text(json.dumps({"args": vars(a), "cells": cells}, indent=2))
    return cells


def main(argv: list[str] | None = None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--targets", type=int, default=200)
    ap.add_argument("--dataset", default=str(ROOT / "data" / "targets_seed1_n2000000.pt"))
    ap.add_argument("--roll", type=float, nargs="+", default=[0.0])
    ap.add_argument("--tilt", type=float, nargs="+", default=[0.0])
    ap.add_argument("--base-xyaxes", type=float, nargs=6, default=None,
                    help="mount to turn instead of the MJCF's (6 numbers, MJCF xyaxes)")
    ap.add_argument("--starts", type=int, default=6)
    ap.add_argument("--iters", type=int, default=150)
    ap.add_argument("--pos-tol", type=float, default=0.05)
    ap.add_argument("--ori-tol", type=float, default=0.1)
    ap.add_argument("--limit-ratio", type=float, default=0.95)
    ap.add_argument("--action-scale", type=float, default=0.25,
                    help="the env's action scale, for the actions that hold the reached poses")
    ap.add_argument("--max-yaw", type=float, default=0.5)
    ap.add_argument("--drop", type=float, default=0.0,
                    help="also let the pelvis sink up to this much (m): a crouch, for the legs")
    ap.add_argument("--lean", type=float, default=0.0,
                    help="also let the pelvis pitch up to this much (rad): a lean")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--stance-x", type=float, nargs="+", default=None,
                    help="instead: the stance map, pelvis held at home, the targets placed at "
                         "each offset (x, y) from it (m): these x values (forward) ...")
    ap.add_argument("--stance-y", type=float, nargs="+", default=[-0.6, -0.3, 0.0, 0.3],
                    help="... and these y values (left)")
    ap.add_argument("--out", default=None)
    a = ap.parse_args(argv)
    pos, normal = load_targets(Path(a.dataset), a.targets, a.seed)
    if a.stance_x is not None:
        return _stance_main(a, pos, normal)
    rows = []
    for tilt, roll in [(t, r) for t in a.tilt for r in a.roll]:
        ik = ReachIK(roll, a.limit_ratio, a.max_yaw, tilt, a.base_xyaxes, a.drop, a.lean)
        rng = np.random.default_rng(a.seed)
        err, arm = [], []
        for p, nn in zip(pos, normal):
            err.append(ik.solve(p, nn, a.starts, a.iters, rng, pos_tol=a.pos_tol,
                                ori_tol=a.ori_tol))
            arm.append(ik.best_q)
        err, arm = np.array(err), np.array(arm)
        ok = (err[:, 0] < a.pos_tol) & (err[:, 1] < a.ori_tol)
        # the policy's action that holds a reached pose: (q - q_home) / action_scale per arm
        # joint (PD targets are home + scale * action; gravity sag ignored)
        act = np.abs(arm[ok] - ik.q0[ik.qadr]) / a.action_scale if ok.any() else np.zeros((1, len(ARM)))
        rows.append({"tilt_deg": tilt, "roll_deg": roll, "reachable": float(ok.mean()),
                     "arm_joints": list(ARM), "home_arm_rad": ik.q0[ik.qadr].tolist(),
                     "reached_arm_mean_rad": (arm[ok].mean(0) if ok.any() else ik.q0[ik.qadr]).tolist(),
                     "action_abs_mean": act.mean(0).tolist(),
                     "action_abs_p90": np.percentile(act, 90, axis=0).tolist(),
                     "pos_err_p50_m": float(np.median(err[:, 0])),
                     "ori_err_p50_rad": float(np.median(err[:, 1])),
                     "pos_err_p90_m": float(np.percentile(err[:, 0], 90)),
                     "ori_err_p90_rad": float(np.percentile(err[:, 1], 90))})
        r = rows[-1]
        print(f"tilt {tilt:+6.1f} roll {roll:+6.1f} deg: reachable {100 * r['reachable']:5.1f} % of {a.targets}; "
              f"pos err p50/p90 {r['pos_err_p50_m']:.3f}/{r['pos_err_p90_m']:.3f} m, normal err "
              f"p50/p90 {r['ori_err_p50_rad']:.3f}/{r['ori_err_p90_rad']:.3f} rad", flush=True)
        print("  action that holds the reached poses, |mean| / p90 (scale "
              f"{a.action_scale}): " + ", ".join(
                  f"{j} {m:.1f}/{q:.1f}" for j, m, q in zip(ARM, r["action_abs_mean"],
                                                           r["action_abs_p90"])), flush=True)
    if a.out:
        Path(a.out).write_text(json.dumps({"args": vars(a), "rows": rows}, indent=2))
    return rows


if __name__ == "__main__":
    main()
