"""How fast can the racket move at all? A search over simple swings of the MJCF's arm.

    python tools/swing_speed_study.py --samples 400 --seed 0

The acceptance of issue 6 asks for >= 5 m/s at impact (the paper: ~5.3 m/s); the shipped
policy swings at ~2.3 m/s. This asks whether the robot can: from the ``hold`` ready pose of
conf/robot/humanoid21.yaml (legs at home), it plays ``--samples`` random two-phase swings in
MuJoCo C at the 500 Hz PD loop of the MJCF's position actuators (their kp, kv and torque
limits, as in training): phase 1 (a backswing, ``0..--max-back`` s) drives the waist yaw and the
right arm's four joints towards targets ``A``, phase 2 towards ``B``, each joint's target drawn
within ``--action-clip * --action-scale`` rad of its ready angle (the policy's reach in action
space), and records the racket centre's velocity along a hit direction ``n`` (the targets' mean
normal in the pelvis frame, ``--normal``) while the racket is in the hitting band
(``--zmin..--zmax`` m). The pelvis is held fixed unless ``--free-base`` (then it may fall;
balance is not asked for here). A lower bound: the best of random bang-bang swings, not an
optimum.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import mujoco
import numpy as np

from badminton_rl.sim.robot_spec import RACKET_ARM_JOINTS, SCENE_XML, WAIST_JOINTS

SWING_JOINTS = (*WAIST_JOINTS, *RACKET_ARM_JOINTS)


def ready_pose() -> dict[str, float]:
    """The ``hold`` reward's ready pose, as the composed config has it (``robot.hold_pose``)."""
    from badminton_rl.train import compose_config

    return dict(compose_config().robot.hold_pose or {})


class SwingSim:
    """One MuJoCo C world at the ready pose; ``play`` runs a two-phase swing."""

    def __init__(self, free_base: bool = False):
        self.m = mujoco.MjModel.from_xml_path(str(SCENE_XML))
        self.d = mujoco.MjData(self.m)
        self.free_base = free_base
        key = self.m.key("home").id
        mujoco.mj_resetDataKeyframe(self.m, self.d, key)
        self.qpos0, self.ctrl0 = self.d.qpos.copy(), self.d.ctrl.copy()
        for name, q in ready_pose().items():
            j = self.m.joint(name)
            self.qpos0[j.qposadr[0]] = q
            self.ctrl0[self.m.actuator(name).id] = q
        self.act = np.array([self.m.actuator(n).id for n in SWING_JOINTS])
        self.lo = np.array([self.m.jnt_range[self.m.joint(n).id][0] for n in SWING_JOINTS])
        self.hi = np.array([self.m.jnt_range[self.m.joint(n).id][1] for n in SWING_JOINTS])
        self.site = self.m.site("racket_center").id

    def reset(self) -> None:
        mujoco.mj_resetData(self.m, self.d)
        self.d.qpos[:] = self.qpos0
        self.d.ctrl[:] = self.ctrl0
        mujoco.mj_forward(self.m, self.d)

    def racket(self) -> tuple[np.ndarray, np.ndarray]:
        vel = np.zeros(6)
        mujoco.mj_objectVelocity(self.m, self.d, mujoco.mjtObj.mjOBJ_SITE, self.site, vel, 0)
        return self.d.site_xpos[self.site].copy(), vel[3:].copy()

    def play(self, a: np.ndarray, b: np.ndarray, t_back: float, t_total: float, n_w: np.ndarray,
             zband: tuple[float, float]) -> dict:
        """Best speed along ``n_w`` in the band, with the racket's speed, height and the time
        then, and the peak racket speed of the whole swing (``peak_speed``, anywhere)."""
        self.reset()
        best = {"speed_along_n": -np.inf, "speed": 0.0, "z": 0.0, "t": 0.0}
        peak = 0.0
        steps = round(t_total / self.m.opt.timestep)
        for i in range(steps):
            t = i * self.m.opt.timestep
            self.d.ctrl[self.act] = a if t < t_back else b
            mujoco.mj_step(self.m, self.d)
            if not self.free_base:
                self.d.qpos[:7] = self.qpos0[:7]
                self.d.qvel[:6] = 0.0
            p, v = self.racket()
            s = float(v @ n_w)
            peak = max(peak, float(np.linalg.norm(v)))
            if zband[0] <= p[2] <= zband[1] and s > best["speed_along_n"]:
                best = {"speed_along_n": s, "speed": float(np.linalg.norm(v)), "z": float(p[2]),
                        "t": t + self.m.opt.timestep}
        return {**best, "peak_speed": peak}


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=400)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--action-scale", type=float, default=0.25)
    ap.add_argument("--action-clip", type=float, default=12.0,
                    help="largest |action| tried (the shipped policy's arm actions reach ~8-10)")
    ap.add_argument("--max-back", type=float, default=0.3, help="longest backswing phase (s)")
    ap.add_argument("--duration", type=float, default=0.6, help="length of each swing (s)")
    ap.add_argument("--normal", type=float, nargs=3, default=(0.42, -0.07, 0.88),
                    help="hit direction in the pelvis frame (x forward, y left, z up)")
    ap.add_argument("--zmin", type=float, default=1.5, help="hitting band (m): the dataset's box")
    ap.add_argument("--zmax", type=float, default=1.6)
    ap.add_argument("--free-base", action="store_true")
    ap.add_argument("--out", default=None)
    a = ap.parse_args(argv)

    sim = SwingSim(free_base=a.free_base)
    n_w = np.asarray(a.normal, float)
    n_w /= np.linalg.norm(n_w)  # the home pelvis faces +x: its yaw frame is the world's
    rng = np.random.default_rng(a.seed)
    ready = sim.ctrl0[sim.act]
    reach = a.action_clip * a.action_scale
    results = []
    for i in range(a.samples):
        pa = ready + rng.uniform(-reach, reach, len(ready))
        pb = ready + rng.uniform(-reach, reach, len(ready))
        t_back = float(rng.uniform(0.0, a.max_back))
        r = sim.play(pa, pb, t_back, a.duration, n_w, (a.zmin, a.zmax))
        results.append({**r, "t_back": t_back, "a": pa.tolist(), "b": pb.tolist()})
        if (i + 1) % max(1, a.samples // 5) == 0:
            top = max(x["speed_along_n"] for x in results)
            print(f"  [swing] {i + 1}/{a.samples} swings, best so far {top:.2f} m/s along n",
                  flush=True)
    results.sort(key=lambda x: -x["speed_along_n"])
    speeds = np.array([x["speed_along_n"] for x in results if np.isfinite(x["speed_along_n"])])
    rep = {"samples": a.samples, "fixed_base": not a.free_base, "action_clip": a.action_clip,
           "best_speed_along_n_mps": float(speeds.max()) if len(speeds) else None,
           "p90_speed_along_n_mps": float(np.percentile(speeds, 90)) if len(speeds) else None,
           "swings_in_band": len(speeds), "best": results[0] if results else None,
           "joints": list(SWING_JOINTS)}
    b = rep["best"]
    print(f"best of {a.samples} random two-phase swings from the ready pose "
          f"({'fixed' if not a.free_base else 'free'} pelvis, |action| <= {a.action_clip:g}): "
          f"{rep['best_speed_along_n_mps']:.2f} m/s along n (speed {b['speed']:.2f} m/s) at "
          f"z {b['z']:.2f} m, t {b['t']:.3f} s after a {b['t_back']:.3f} s backswing; p90 of the "
          f"swings {rep['p90_speed_along_n_mps']:.2f} m/s")
    if a.out:
        Path(a.out).write_text(json.dumps(rep, indent=1))
    return rep


if __name__ == "__main__":
    main()
