"""How many Newton iterations our physics needs, and what a looser solver costs in accuracy.

    python tools/solver_study.py --worlds 16 --steps 150 --batch 4096 \
        --settings "" "tolerance=1e-6" "iterations=5" "cone=elliptic"

A GPU batch steps all its worlds through the solver until the slowest has converged, so the
iterations a moving robot needs set the env's cost (BENCHMARKS.md, session 4: the env step under
a policy's actions costs 1.43x the zero-action one). This study, CPU only:

1. records a trajectory of the env (Warp's CPU device, stage s2's conditions, held-out targets)
   under the shipped policy (``--zero`` for zero actions): ``qpos``, ``qvel``, ``ctrl`` and the
   solver's warm start at every control step of every world;
2. replays every recorded control step in MuJoCo (C, on the CPU, the same model and options)
   from the recorded state under each setting (``--settings``: MjOption fields, e.g.
   ``iterations=5``, ``tolerance=1e-6``, ``cone=elliptic``; ``""`` is the model as it is) and
   against a converged reference of the same setting (``iterations=100 tolerance=1e-12``
   ``ls_iterations=50``);
3. prints, per setting: Newton iterations per physics step (mean, p99, max; MuJoCo's C solver,
   so a guide to mujoco_warp's, not its count), the expected batch maximum for ``--batch``
   worlds (the mean over physics steps of the maximum of ``--batch`` draws from the measured
   distribution), the steps that hit the cap, constraint rows, and the control step's error
   against the reference: RMS and max of ``qvel`` (rad/s, m/s) and max ``qpos`` (rad, m).

``cone=elliptic`` changes the friction model itself, so it is compared with its own converged
reference, and its distance to the pyramidal reference is printed too (model change, not
solver error). Speed is not measured here: only a GPU can say what the iterations cost.
"""

from __future__ import annotations

import argparse
import copy
import json

import mujoco
import numpy as np
import torch

REFERENCE = {"iterations": 100, "tolerance": 1e-12, "ls_iterations": 50}
_ENUMS = {"cone": mujoco.mjtCone, "solver": mujoco.mjtSolver, "integrator": mujoco.mjtIntegrator}
_ENUM_PREFIX = {"cone": "mjCONE_", "solver": "mjSOL_", "integrator": "mjINT_"}


def parse_setting(text: str) -> dict:
    """``"iterations=5 tolerance=1e-6"`` -> ``{"iterations": 5, "tolerance": 1e-6}``."""
    out = {}
    for item in text.replace(",", " ").split():
        key, _, val = item.partition("=")
        if key in _ENUMS:
            out[key] = int(getattr(_ENUMS[key], _ENUM_PREFIX[key] + val.upper()))
        elif key in ("iterations", "ls_iterations"):
            out[key] = int(val)
        elif key in ("tolerance", "ls_tolerance", "impratio"):
            out[key] = float(val)
        else:
            raise SystemExit(f"unknown solver setting {key!r} (iterations, ls_iterations, "
                             "tolerance, ls_tolerance, impratio, cone, solver, integrator)")
    return out


def apply(model: mujoco.MjModel, setting: dict) -> mujoco.MjModel:
    """A copy of ``model`` with these MjOption fields."""
    m = copy.deepcopy(model)
    for k, v in setting.items():
        setattr(m.opt, k, v)
    return m


def record(worlds: int, steps: int, zero: bool, policy_path: str, overrides: list[str],
           noise: float = 0.0) -> tuple:
    """The env's trajectory: arrays ``(steps, worlds, n)`` of qpos, qvel, ctrl, warm start;
    ``noise`` > 0 adds Gaussian action noise of that std (1.0: a fresh PPO policy's)."""
    from badminton_rl.eval import held_out_env
    from badminton_rl.rl.export import policy_file

    policy = None if zero else torch.jit.load(str(policy_file(policy_path)), map_location="cpu").eval()
    env = held_out_env("s2", worlds, "cpu", overrides)
    sim = env.sim
    import warp as wp

    warm = wp.to_torch(sim.d.qacc_warmstart)
    rec = {"qpos": [], "qvel": [], "ctrl": [], "warm": []}
    gen = torch.Generator().manual_seed(0)
    obs = env.get_observations()
    with torch.inference_mode():
        for i in range(steps):
            act = (torch.zeros(env.num_envs, env.num_actions) if policy is None
                   else policy(obs["policy"]))
            if noise > 0:
                act = act + noise * torch.randn(act.shape, generator=gen)
            obs, *_ = env.step(act)
            if i % 10 == 0:
                print(f"[solver_study] recorded {i}/{steps} control steps", flush=True)
            rec["qpos"].append(sim.qpos.clone().numpy())
            rec["qvel"].append(sim.qvel.clone().numpy())
            rec["ctrl"].append(sim.ctrl.clone().numpy())
            rec["warm"].append(warm.clone().numpy())
    return sim.mjm, sim.cfg.decimation, {k: np.stack(v) for k, v in rec.items()}


def replay(model: mujoco.MjModel, decimation: int, rec: dict, stride: int) -> dict:
    """Every ``stride``-th recorded control step, stepped from its state under ``model``; the
    next recorded ctrl is applied (the one the env used for that step)."""
    d = mujoco.MjData(model)
    niter, nefc, qpos, qvel = [], [], [], []
    steps, worlds = rec["qpos"].shape[:2]
    for t in range(0, steps - 1, stride):
        for w in range(worlds):
            mujoco.mj_resetData(model, d)
            d.qpos[:], d.qvel[:] = rec["qpos"][t, w], rec["qvel"][t, w]
            d.qacc_warmstart[:] = rec["warm"][t, w]
            d.ctrl[:] = rec["ctrl"][t + 1, w]
            for _ in range(decimation):
                mujoco.mj_step(model, d)
                niter.append(int(d.solver_niter[:max(d.nisland, 1)].max()))  # per island
                nefc.append(int(d.nefc))
            qpos.append(d.qpos.copy())
            qvel.append(d.qvel.copy())
    return {"niter": np.array(niter), "nefc": np.array(nefc), "qpos": np.array(qpos),
            "qvel": np.array(qvel)}


def expected_batch_max(niter: np.ndarray, batch: int) -> float:
    """E[max of ``batch`` i.i.d. draws] from the empirical distribution of ``niter``."""
    vals, counts = np.unique(niter, return_counts=True)
    cdf = np.cumsum(counts) / counts.sum()
    below = np.concatenate([[0.0], cdf[:-1]])
    return float(np.sum(vals * (cdf ** batch - below ** batch)))


def summarise(run: dict, ref: dict, cap: int, batch: int) -> dict:
    dv = run["qvel"] - ref["qvel"]
    return {"niter_mean": float(run["niter"].mean()),
            "niter_p99": float(np.percentile(run["niter"], 99)),
            "niter_max": int(run["niter"].max()),
            "batch_max_expected": expected_batch_max(run["niter"], batch),
            "cap_hits": int((run["niter"] >= cap).sum()), "physics_steps": int(run["niter"].size),
            "nefc_mean": float(run["nefc"].mean()), "nefc_max": int(run["nefc"].max()),
            "qvel_rms_err": float(np.sqrt((dv ** 2).mean())), "qvel_max_err": float(np.abs(dv).max()),
            "qpos_max_err": float(np.abs(run["qpos"] - ref["qpos"]).max())}


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--policy", default="policies/target_known/policy.pt",
                    help="a TorchScript export, or the folder export wrote")
    ap.add_argument("--zero", action="store_true", help="zero actions instead of the policy")
    ap.add_argument("--noise", type=float, default=0.0,
                    help="add Gaussian action noise of this std (--zero --noise 1.0: a fresh "
                         "policy, as in tools/bench_train.py's (c))")
    ap.add_argument("--worlds", type=int, default=16)
    ap.add_argument("--steps", type=int, default=150)
    ap.add_argument("--stride", type=int, default=1, help="replay every n-th control step")
    ap.add_argument("--batch", type=int, default=4096)
    ap.add_argument("--settings", nargs="+", default=["", "tolerance=1e-6", "iterations=5"])
    ap.add_argument("--out", default=None)
    ap.add_argument("overrides", nargs="*", help="Hydra overrides of conf/train.yaml")
    a = ap.parse_args(argv)
    model, dec, rec = record(a.worlds, a.steps, a.zero, a.policy, a.overrides, a.noise)
    base_ref = None
    rows = {}
    for text in a.settings:
        setting = parse_setting(text)
        m = apply(model, setting)
        ref_setting = {**setting, **REFERENCE}
        ref = replay(apply(model, ref_setting), dec, rec, a.stride)
        run = replay(m, dec, rec, a.stride)
        row = summarise(run, ref, m.opt.iterations, a.batch)
        if base_ref is None:
            base_ref = ref
        else:  # the model change against the first setting's converged physics
            row["qvel_rms_vs_first_reference"] = float(
                np.sqrt(((ref["qvel"] - base_ref["qvel"]) ** 2).mean()))
        rows[text or "as built"] = row
        print(f"[solver_study] {text or 'as built'}: {json.dumps(row)}", flush=True)
    what = ("zero actions" if a.zero else a.policy) + (f" + noise {a.noise}" if a.noise else "")
    print(f"\n{a.worlds} worlds x {a.steps} control steps ({what}), "
          f"MuJoCo C replay; batch max for {a.batch} worlds")
    print(f"{'setting':28s} {'it mean':>7s} {'p99':>4s} {'max':>4s} {'batch max':>9s} "
          f"{'cap hits':>9s} {'nefc':>5s} {'qvel rms err':>12s} {'qvel max err':>12s}")
    for k, r in rows.items():
        print(f"{k:28s} {r['niter_mean']:7.2f} {r['niter_p99']:4.0f} {r['niter_max']:4d} "
              f"{r['batch_max_expected']:9.2f} {r['cap_hits']:9d} {r['nefc_mean']:5.1f} "
              f"{r['qvel_rms_err']:12.2e} {r['qvel_max_err']:12.2e}")
    if a.out:
        with open(a.out, "w") as f:
            json.dump(rows, f, indent=1)
    return rows


if __name__ == "__main__":
    main()
