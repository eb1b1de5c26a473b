"""The paper's Figures 8-10 from a target dataset: kept flights and the hitting box, one flight
with its interception frame, and the distribution of interception times.

    .venv/bin/python tools/plot_trajectories.py                       # data/targets_seed0.pt
    .venv/bin/python tools/plot_trajectories.py --data other.pt --out /tmp/figs --no-docs
    .venv/bin/python tools/plot_trajectories.py --generate 200000     # no file: generate now

Writes shuttle_fig8_trajectories.png, shuttle_fig9_interception.png and
shuttle_fig10_interception_times.png to ``--out``
(default outputs/figures/, git-ignored) and small copies to docs/figures/ (unless --no-docs).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import torch

from badminton_rl.math3d import quat_to_matrix
from badminton_rl.shuttle.court import Court
from badminton_rl.shuttle.dataset import TargetDataset, generate

ROOT = Path(__file__).resolve().parents[1]


def _box_edges(lo, hi):
    """The 12 edges of an axis-aligned box as ((x0, x1), (y0, y1), (z0, z1)) pairs."""
    corners = [(x, y, z) for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    for i, a in enumerate(corners):
        for b in corners[i + 1:]:
            if sum(u != v for u, v in zip(a, b)) == 1:
                yield tuple(zip(a, b))


def _box(ds: TargetDataset):
    meta = ds.meta
    bx, by, band = meta.get("box", {}).get("x", (-0.8, 0.8)), meta.get("box", {}).get(
        "y", (-1.0, 0.2)), meta.get("band", (1.5, 1.6))
    return (bx[0], by[0], band[0]), (bx[1], by[1], band[1])


def _flight(ds: TargetDataset, i: int) -> torch.Tensor:
    """Samples of flight ``i`` up to its interception, ending exactly at the interception."""
    return torch.cat((ds.flight_pos[i, : int(ds.flight_len[i])], ds.hit_pos[i][None]))


def fig_trajectories(ds: TargetDataset, n_show: int, seed: int):
    court = Court()
    fig = plt.figure(figsize=(8, 6))
    ax = fig.add_subplot(projection="3d")
    g = torch.Generator().manual_seed(seed)
    idx = torch.randperm(len(ds), generator=g)[:n_show]
    cmap = plt.get_cmap("viridis")
    for j, i in enumerate(idx.tolist()):
        f = _flight(ds, i)
        ax.plot(f[:, 0], f[:, 1], f[:, 2], color=cmap(j / max(1, n_show - 1)), lw=0.8, alpha=0.8)
    ax.scatter(*ds.hit_pos[idx].T, color="red", s=4)
    lo, hi = _box(ds)
    for e in _box_edges(lo, hi):
        ax.plot(*e, color="k", lw=1.5)
    y = torch.linspace(-court.post_y, court.post_y, 30)  # net top and the court's outline
    net_x = torch.full_like(y, court.net_x)
    ax.plot(net_x, y, court.net_height(y), color="dimgray", lw=1.5, label="net")
    for yp in (-court.post_y, court.post_y):
        ax.plot([court.net_x] * 2, [yp] * 2, [0.0, court.net_height_post], color="dimgray", lw=1.5)
    x0, x1 = court.half_bounds("ours")[0], court.half_bounds("theirs")[1]
    y0, y1 = -court.width / 2, court.width / 2
    ax.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], [0] * 5, color="gray", lw=0.8)
    ax.plot([court.net_x] * 2, [y0, y1], [0, 0], color="gray", lw=0.8)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title(f"{n_show} of {len(ds):,} kept flights; hitting box "
                 f"x [{lo[0]}, {hi[0]}], y [{lo[1]}, {hi[1]}], z [{lo[2]}, {hi[2]}] m", fontsize=9)
    ax.set_box_aspect((x1 - x0, court.post_y * 2, 5.0))
    ax.view_init(elev=22, azim=-125)
    return fig


def fig_interception(ds: TargetDataset, i: int):
    f = _flight(ds, i)
    p, q, t = ds.hit_pos[i], ds.hit_quat[i], float(ds.hit_time[i])
    fig = plt.figure(figsize=(8, 6))
    ax = fig.add_subplot(projection="3d")
    ax.plot(f[:, 0], f[:, 1], f[:, 2], color="goldenrod", lw=2, label="flight")
    ax.scatter(*ds.flight_pos[i, : int(ds.flight_len[i])].T, color="goldenrod", s=6)
    ax.scatter(*p, color="red", s=60, label="interception")
    R = quat_to_matrix(q)
    for k, (c, name) in enumerate(zip(("r", "g", "b"), "xyz")):
        ax.quiver(*p, *(0.8 * R[:, k]), color=c, lw=2)
        ax.text(*(p + 0.9 * R[:, k]), name, color=c)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    lims = ((float(f[:, 0].min()) - 0.5, float(f[:, 0].max()) + 0.2),
            (float(p[1]) - 1.0, float(p[1]) + 1.0), (1.0, float(f[:, 2].max()) + 0.3))
    ax.set_xlim(*lims[0])
    ax.set_ylim(*lims[1])
    ax.set_zlim(*lims[2])
    ax.set_yticks([round(float(p[1]) + d, 2) for d in (-1.0, 0.0, 1.0)])
    ax.set_box_aspect([hi - lo for lo, hi in lims])  # equal scales: the frame looks orthogonal
    txt = (f"intercept position ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) m\n"
           f"quaternion (w, x, y, z) ({q[0]:.3f}, {q[1]:.3f}, {q[2]:.3f}, {q[3]:.3f})\n"
           f"time to intercept {t:.3f} s   (z axis = -v/|v|, 50 Hz samples dotted)")
    ax.text2D(0.02, 0.95, txt, transform=ax.transAxes, fontsize=9, va="top")
    ax.legend(loc="lower right", fontsize=8)
    ax.view_init(elev=18, azim=-115)
    return fig


def fig_times(ds: TargetDataset):
    t = ds.hit_time.double()
    share = ((t >= 0.8) & (t <= 1.4)).double().mean().item()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    width = 0.02
    edges = torch.arange(float(t.min()) // width * width, float(t.max()) + width, width,
                         dtype=t.dtype)
    counts, edges = torch.histogram(t, bins=edges)
    ax.bar(edges[:-1], counts, width=width, align="edge", color="tab:blue", label="count")
    ax.axvspan(0.8, 1.4, color="gray", alpha=0.12, label=f"[0.8, 1.4] s: {100 * share:.1f} %")
    ax.set_xlabel("interception time (s)")
    ax.set_ylabel("trajectories per 20 ms bin")
    ax2 = ax.twinx()
    ax2.plot(0.5 * (edges[:-1] + edges[1:]), counts / counts.sum(), color="tab:orange",
             label="probability")
    ax2.set_ylabel("probability")
    ax2.set_ylim(0, None)
    lines = ax.get_legend_handles_labels()[0] + ax2.get_legend_handles_labels()[0]
    labels = ax.get_legend_handles_labels()[1] + ax2.get_legend_handles_labels()[1]
    ax.legend(lines, labels, loc="upper right", fontsize=8)
    ax.set_title(f"interception times of {len(ds):,} kept flights "
                 f"(mean {t.mean():.3f} s, median {t.median():.3f} s)", fontsize=10)
    fig.tight_layout()
    return fig


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", type=Path, default=ROOT / "data" / "targets_seed0.pt")
    ap.add_argument("--generate", type=int, default=None, metavar="N_RAW",
                    help="generate N_RAW flights in memory instead of loading --data")
    ap.add_argument("--out", type=Path, default=ROOT / "outputs" / "figures")
    ap.add_argument("--docs-dir", type=Path, default=ROOT / "docs" / "figures")
    ap.add_argument("--no-docs", action="store_true", help="skip the small copies for docs/")
    ap.add_argument("--n-show", type=int, default=60, help="flights drawn in figure 8")
    ap.add_argument("--flight", type=int, default=None, help="flight of figure 9 (default: "
                    "the one closest to the median interception time)")
    ap.add_argument("--seed", type=int, default=0, help="which flights figure 8 draws")
    a = ap.parse_args(argv)

    if a.generate is not None:
        ds = generate(a.generate, seed=a.seed, progress=False)
    else:
        ds = TargetDataset.load(a.data)
    if len(ds) == 0:
        print("the dataset holds no flights", file=sys.stderr)
        return 1
    if a.flight is not None:
        i = a.flight
    else:
        i = int((ds.hit_time - ds.hit_time.median()).abs().argmin())
    figs = {"shuttle_fig8_trajectories.png": fig_trajectories(ds, min(a.n_show, len(ds)), a.seed),
            "shuttle_fig9_interception.png": fig_interception(ds, i),
            "shuttle_fig10_interception_times.png": fig_times(ds)}
    a.out.mkdir(parents=True, exist_ok=True)
    if not a.no_docs:
        a.docs_dir.mkdir(parents=True, exist_ok=True)
    for name, fig in figs.items():
        fig.savefig(a.out / name, dpi=150)
        if not a.no_docs:
            fig.savefig(a.docs_dir / name, dpi=72)
        plt.close(fig)
        print(f"wrote {a.out / name}" + ("" if a.no_docs else f" and {a.docs_dir / name}"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
