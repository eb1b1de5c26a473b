"""The paper's Figures 5 and 11: EKF hitting-target prediction error vs time before interception.

Simulated motion capture: flights launched from the paper's ranges (section 5.1), kept when the
interception (first descending crossing of the band top, z = 1.6 m) lies in x in [-0.8, 0.8],
y in [-1.0, 0.2] m at t >= 0.8 s; positions sampled at ``--rate`` Hz (default 100 Hz, a typical
mocap rate; 120 also works) from a fine RK4 rollout (10 substeps a frame), plus Gaussian noise of
``--noise`` m per axis (default 2 mm, the upper end of mocap noise). The filter's ``meas_std``
is set to the same value. Two cases: nominal L (Fig. 5) and true L = alpha * L with
alpha ~ U(0.8, 1.2) per flight, unknown to the filter (Fig. 11); each with the 1/L-estimating
filter (ours) and a fixed-L filter. At each time before interception tau, a flight's error is
that of the latest prediction made at or before t_hit - tau (what the controller would hold);
flights not yet active (0.36 s) are left out of the mean, and the JSON says how many remain.

    .venv/bin/python tools/eval_ekf.py                     # 20 flights, the figure
    .venv/bin/python tools/eval_ekf.py --n 1000            # the statistics
    .venv/bin/python tools/eval_ekf.py --set accel_psd=0.2 --noise 0.001 --rate 120

Writes ``<out>/fig5_nominal.png``, ``<out>/fig11_alpha.png`` and ``<out>/ekf_eval.json``;
``--docs`` also writes small copies to ``docs/figures/``.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np
import torch
import yaml

from badminton_rl.shuttle.dynamics import DEFAULT_L, rk4_step, rollout
from badminton_rl.shuttle.ekf_batch import ShuttleEKFBatch
from badminton_rl.shuttle.intercept import InterceptStatus, SearchParams, find_intercept_batch

ROOT = Path(__file__).resolve().parents[1]
LAUNCH = {"px": (5, 8), "py": (-2, 2), "pz": (-0.5, 2.5), "vx": (-25, -13), "vy": (-3, 3),
          "vz": (9, 18)}
ZONE_X, ZONE_Y, MIN_TIME = (-0.8, 0.8), (-1.0, 0.2), 0.8
REPORT_AT = (0.6, 0.45, 0.3)
PAPER = {"nominal": {"pos_mm@0.6": "< 100", "pos_mm@0.3": "~10", "time_ms@0.6": "~20"},
         "alpha": {"pos_mm@0.45": "< 100"},
         "fixed_L_under_alpha (issue's own check)": {"pos_mm@0.45": "~100", "pos_mm@0.6": "~150"}}


def sample_flights(n: int, gen: torch.Generator, alpha: tuple[float, float] | None,
                   z_cross: float) -> dict[str, torch.Tensor]:
    """``n`` launch states whose interception lies in the hitting zone (float64, CPU)."""
    keep: list[torch.Tensor] = []
    got = 0
    while got < n:
        m = 8 * n
        u = {k: lo + (hi - lo) * torch.rand(m, generator=gen, dtype=torch.float64)
             for k, (lo, hi) in LAUNCH.items()}
        a = (torch.ones(m, dtype=torch.float64) if alpha is None else
             alpha[0] + (alpha[1] - alpha[0]) * torch.rand(m, generator=gen, dtype=torch.float64))
        p0 = torch.stack((u["px"], u["py"], u["pz"]), -1)
        v0 = torch.stack((u["vx"], u["vy"], u["vz"]), -1)
        r = find_intercept_batch(p0, v0, 1.0 / (a * DEFAULT_L),
                                 SearchParams(z_cross=z_cross, step_scale=0.1, max_step=0.02))
        x, y = r.pos_w[:, 0], r.pos_w[:, 1]
        ok = ((r.status == InterceptStatus.OK) & (r.tau >= MIN_TIME) & (x >= ZONE_X[0])
              & (x <= ZONE_X[1]) & (y >= ZONE_Y[0]) & (y <= ZONE_Y[1]))
        keep.append(torch.cat((p0, v0, a.unsqueeze(-1)), -1)[ok])
        got += int(ok.sum())
    s = torch.cat(keep)[:n]
    return {"p0": s[:, :3], "v0": s[:, 3:6], "alpha": s[:, 6]}


def truth(fl: dict[str, torch.Tensor], rate: float, sub: int, z_cross: float
          ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Frame positions ``(n, F, 3)`` at t = j / rate and the true ``t_hit`` ``(n,)``, ``p_hit``.

    Independent of the intercept search under test: a fine fixed-step rollout (``sub`` RK4
    steps a frame) and Newton on ``dynamics.rk4_step`` from the step before the crossing.
    """
    L = fl["alpha"] * DEFAULT_L
    dt = 1.0 / (rate * sub)
    n_steps = math.ceil(2.5 / dt)
    pos, vel = rollout(fl["p0"], fl["v0"], dt, n_steps, L)
    z = pos[..., 2]
    cross = (z[:, :-1] > z_cross) & (z[:, 1:] <= z_cross)
    j = cross.float().argmax(1)
    if not bool(cross.any(1).all()):
        raise RuntimeError("a sampled flight never crosses the band in the rollout")
    rows = torch.arange(len(j))
    p, v = pos[rows, j], vel[rows, j]
    tau = torch.zeros(len(j), dtype=torch.float64)
    for _ in range(8):
        pn, vn = rk4_step(p, v, tau, L)
        tau = tau - (pn[:, 2] - z_cross) / vn[:, 2]
    p_hit, _ = rk4_step(p, v, tau, L)
    return pos[:, ::sub], j.double() * dt + tau, p_hit


def run_filter(cfg: dict, frames: torch.Tensor, t_hit: torch.Tensor, p_hit: torch.Tensor,
               rate: float, noise: float, drop: float, gen: torch.Generator
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, int]]:
    """Feed noisy frames; per-frame position error (mm), time error (ms), valid, stats sums."""
    n, F = frames.shape[:2]
    ekf = ShuttleEKFBatch(n, cfg)
    meas = frames + noise * torch.randn(frames.shape, generator=gen, dtype=torch.float64)
    e_pos, e_t = np.full((F, n), np.nan), np.full((F, n), np.nan)
    valid = np.zeros((F, n), dtype=bool)
    for f in range(F):
        t = torch.full((n,), f / rate, dtype=torch.float64)
        mask = t < t_hit
        if not bool(mask.any()):
            break
        if drop > 0:
            mask &= torch.rand(n, generator=gen) >= drop
        ekf.update(t, meas[:, f], mask)
        r = ekf.predict_intercept()
        e_pos[f] = ((r.pos_w - p_hit).norm(dim=-1) * 1e3).numpy()
        e_t[f] = ((r.t_hit - t_hit).abs() * 1e3).numpy()
        valid[f] = (r.valid & (t < t_hit)).numpy()
    return e_pos, e_t, valid, {k: int(v.sum()) for k, v in ekf.stats.items()}


def hold_resample(e: np.ndarray, valid: np.ndarray, t_hit: np.ndarray, rate: float,
                  taus: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Error at each tau before interception ``(T, n)`` (latest prediction at or before)."""
    F, n = e.shape
    idx = np.floor((t_hit[None, :] - taus[:, None]) * rate + 1e-9).astype(int)
    inside = (idx >= 0) & (idx < F)
    idx_c = np.clip(idx, 0, F - 1)
    cols = np.broadcast_to(np.arange(n), idx.shape)
    v = valid[idx_c, cols] & inside
    out = np.where(v, e[idx_c, cols], np.nan)
    return out, inside


def summarise(e: np.ndarray) -> dict[str, np.ndarray]:
    with np.errstate(invalid="ignore"):
        import warnings
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return {"mean": np.nanmean(e, 1), "std": np.nanstd(e, 1),
                    "p95": np.nanpercentile(e, 95, axis=1), "n": np.isfinite(e).sum(1)}


def plot(path: Path, taus: np.ndarray, curves: dict, title: str, paper: list, dpi: int) -> None:
    """Mean +- std of both errors against time relative to interception (linear, as the paper)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    styles = {"inv_length": ("tab:purple", "-", "EKF with 1/L (ours)"),
              "fixed_length": ("tab:gray", "--", "EKF, fixed L")}
    i06 = int(np.argmin(np.abs(taus - 0.6)))
    for name, c in curves.items():
        color, ls, label = styles[name]
        share = c["pos_mm"]["n"][i06] / max(int(c["n_flights"][i06]), 1)
        label += f" ({share:.0%} of flights predicting at -0.6 s)"
        for ax, key in zip(axes, ("pos_mm", "time_ms")):
            m, s = c[key]["mean"], c[key]["std"]
            ax.plot(-taus, m, color=color, ls=ls, label=label)
            ax.fill_between(-taus, np.maximum(m - s, 0.0), m + s, color=color, alpha=0.2, lw=0)
    for ax_i, x, y, txt in paper:
        axes[ax_i].plot([-x], [y], "kx", ms=8)
        axes[ax_i].annotate(txt, (-x, y), textcoords="offset points", xytext=(6, -12),
                            fontsize=8)
    axes[0].set_ylabel("position error (mm)")
    axes[1].set_ylabel("time error (ms)")
    axes[1].set_xlabel("time relative to interception (s)")
    for ax in axes:
        ax.set_ylim(bottom=0.0)
        ax.axvline(0.0, color="k", ls=":", lw=1)
        ax.grid(True, alpha=0.3)
    fig.legend(*axes[0].get_legend_handles_labels(), loc="lower center", ncol=1, fontsize=8)
    axes[0].set_title(title, fontsize=10)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=20, help="flights per case")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--noise", type=float, default=0.002, help="position noise std (m)")
    ap.add_argument("--rate", type=float, default=100.0, help="mocap rate (Hz)")
    ap.add_argument("--drop", type=float, default=0.0, help="probability a frame is dropped")
    ap.add_argument("--alpha", type=float, nargs=2, default=(0.8, 1.2))
    ap.add_argument("--config", type=Path, default=ROOT / "conf/ekf/default.yaml")
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                    help="EKF config overrides, e.g. accel_psd=0.2")
    ap.add_argument("--out", type=Path, default=ROOT / "outputs/ekf")
    ap.add_argument("--docs", action="store_true", help="also write docs/figures/ copies")
    args = ap.parse_args()
    torch.set_num_threads(1)

    base = yaml.safe_load(args.config.read_text())
    for kv in args.set:
        key, _, val = kv.partition("=")
        base[key] = yaml.safe_load(val)
    base["meas_std"] = args.noise if args.noise > 0 else base["meas_std"]
    base["frame_period"] = 1.0 / args.rate
    z_cross = float(base["band"][1])
    taus = np.round(np.arange(0.0, 1.0 + 1e-9, 0.01), 2)
    args.out.mkdir(parents=True, exist_ok=True)
    result: dict = {"settings": {"n": args.n, "seed": args.seed, "noise_m": args.noise,
                                 "rate_hz": args.rate, "drop": args.drop,
                                 "alpha": list(args.alpha), "ekf": base},
                    "paper": PAPER, "at": {}, "curves": {"tau_s": taus.tolist()}}
    t0 = time.perf_counter()
    for case, alpha in (("nominal", None), ("alpha", tuple(args.alpha))):
        gen = torch.Generator().manual_seed(args.seed + (0 if alpha is None else 1))
        fl = sample_flights(args.n, gen, alpha, z_cross)
        frames, t_hit, p_hit = truth(fl, args.rate, 10, z_cross)
        curves = {}
        for name, est in (("inv_length", True), ("fixed_length", False)):
            cfg = dict(base, estimate_inv_length=est)
            e_pos, e_t, valid, counts = run_filter(cfg, frames, t_hit, p_hit, args.rate, args.noise, args.drop,
                                           torch.Generator().manual_seed(args.seed + 7))
            rp, inside = hold_resample(e_pos, valid, t_hit.numpy(), args.rate, taus)
            rt, _ = hold_resample(e_t, valid, t_hit.numpy(), args.rate, taus)
            curves[name] = {"pos_mm": summarise(rp), "time_ms": summarise(rt),
                            "n_flights": inside.sum(1)}
            res = {}
            for tau in REPORT_AT:
                i = int(np.argmin(np.abs(taus - tau)))
                c = curves[name]
                res[f"{tau:.2f}s"] = {
                    "pos_mm_mean": round(float(c["pos_mm"]["mean"][i]), 2),
                    "pos_mm_std": round(float(c["pos_mm"]["std"][i]), 2),
                    "pos_mm_p95": round(float(c["pos_mm"]["p95"][i]), 2),
                    "time_ms_mean": round(float(c["time_ms"]["mean"][i]), 2),
                    "time_ms_std": round(float(c["time_ms"]["std"][i]), 2),
                    "time_ms_p95": round(float(c["time_ms"]["p95"][i]), 2),
                    "n_predicting": int(c["pos_mm"]["n"][i]),
                    "n_flights": int(inside[i].sum()),
                }
            result["at"].setdefault(case, {})[name] = res
            result.setdefault("filter_stats", {}).setdefault(case, {})[name] = counts
            result["curves"].setdefault(case, {})[name] = {
                k: {s: np.round(v[s], 3).tolist() for s in ("mean", "std", "n")}
                for k, v in curves[name].items() if k != "n_flights"}
            print(f"{case:8s} {name:13s} " + "  ".join(
                f"{k}: {v['pos_mm_mean']:7.2f} mm {v['time_ms_mean']:6.2f} ms "
                f"(n={v['n_predicting']})" for k, v in res.items()), flush=True)
        title = (f"EKF prediction, nominal L ({args.n} flights)" if alpha is None else
                 f"EKF prediction, L x alpha, alpha~U({alpha[0]}, {alpha[1]}) ({args.n} flights)")
        paper = ([(0, 0.6, 100, "paper <100 mm"), (0, 0.3, 10, "paper ~10 mm"),
                  (1, 0.6, 20, "paper ~20 ms")] if alpha is None else
                 [(0, 0.45, 100, "paper <100 mm")])
        name = "fig5_nominal.png" if alpha is None else "fig11_alpha.png"
        plot(args.out / name, taus, curves, title, paper, dpi=120)
        if args.docs:
            (ROOT / "docs/figures").mkdir(parents=True, exist_ok=True)
            plot(ROOT / "docs/figures" / f"ekf_{name}", taus, curves, title, paper, dpi=90)
    result["elapsed_s"] = round(time.perf_counter() - t0, 1)
    (args.out / "ekf_eval.json").write_text(json.dumps(result, indent=1))
    print(f"wrote {args.out}/fig5_nominal.png, fig11_alpha.png, ekf_eval.json "
          f"({result['elapsed_s']} s)")


if __name__ == "__main__":
    main()
