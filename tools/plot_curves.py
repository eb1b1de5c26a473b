"""Learning curves from tensorboard event files (several resumed chunks are joined by step).

    python tools/plot_curves.py outputs/run_a outputs/run_b --out docs/figures/s1_curves.png \\
        --tags Train/mean_reward Train/mean_episode_length Episode/falls_per_episode

Runs that branch from one checkpoint are overlaid, one line each, with ``--run LABEL PATH...``
(repeated) instead of the positional paths.

A path may also be a training log (``*.log`` or ``*.log.gz``: what the run printed, e.g.
``tools/device_bg.sh``'s ``train_LABEL.log``), for when the event files were lost: rsl-rl prints
every scalar it writes, and the log's lines are read back under the same tags. Event files
gzipped by ``tools/device_bg.sh collect`` (``*tfevents*.gz``, alone or in a folder) are read too.
"""

from __future__ import annotations

import argparse
import contextlib
import gzip
import re
import shutil
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

DEFAULT_TAGS = ["Train/mean_reward", "Train/mean_episode_length", "Episode/falls_per_episode",
                "Episode_Reward/target_approach", "Episode_Reward/face_the_net",
                "Perf/total_fps"]


# rsl-rl's printed names -> the tags it writes (utils/logger.py); "key/x: v" is tag "key/x" as is
_PRINTED = {"Mean reward": "Train/mean_reward", "Mean episode length": "Train/mean_episode_length",
            "Mean action std": "Policy/mean_std", "Steps per second": "Perf/total_fps"}
_ITERATION = re.compile(r"Learning iteration (\d+)/")
_LINE = re.compile(r"^\s*([^:]+):\s+(-?[0-9.]+(?:e[-+]?\d+)?|nan|inf|-inf)\s*s?\s*$")


def _printed_tag(name: str) -> str | None:
    if "/" in name:
        return name
    if name in _PRINTED:
        return _PRINTED[name]
    if name.startswith("Mean ") and name.endswith(" loss"):
        return f"Loss/{name[5:-5]}"
    if name.startswith("Mean episode "):
        return f"Episode/{name[13:]}"
    return None


def read_log(path: str | Path) -> dict[str, dict[int, float]]:
    """``{tag: {step: value}}`` from a training log, the steps those of the event files."""
    p = Path(path)
    opener = gzip.open if p.suffix == ".gz" else open
    out: dict[str, dict[int, float]] = {}
    it = None
    with opener(p, "rt", errors="replace") as f:
        for line in f:
            m = _ITERATION.search(line)
            if m:
                it = int(m.group(1))
                continue
            m = _LINE.match(line) if it is not None else None
            if m and (tag := _printed_tag(m.group(1).strip())) is not None:
                out.setdefault(tag, {})[it] = float(m.group(2))
    return out


def _is_log(path: str | Path) -> bool:
    name = Path(path).name
    return Path(path).is_file() and name.endswith((".log", ".log.gz"))


def read_scalars(paths: list[str], tags: list[str] | None = None) -> dict[str, list[tuple[int, float]]]:
    """``{tag: [(step, value), ...]}`` joined over ``paths`` by step; every tag when ``tags`` is
    None."""
    out: dict[str, dict[int, float]] = {t: {} for t in tags or ()}
    for p in paths:
        if _is_log(p):
            for t, values in read_log(p).items():
                if tags is None or t in tags:
                    out.setdefault(t, {}).update(values)
            continue
        for source in _event_sources(Path(p)):
            with source as ev_path:
                ev = EventAccumulator(str(ev_path), size_guidance={"scalars": 0})
                ev.Reload()
                have = set(ev.Tags()["scalars"])
                for t in (have if tags is None else tags):
                    out.setdefault(t, {})
                    if t in have:
                        for e in ev.Scalars(t):
                            out[t][e.step] = e.value
    return {t: sorted(v.items()) for t, v in out.items()}


@contextlib.contextmanager
def _gunzipped(path: Path):
    """An event file gzipped by ``tools/device_bg.sh collect``, decompressed to a temporary
    folder for tensorboard's reader (which takes only plain files)."""
    with tempfile.TemporaryDirectory() as tmp:
        plain = Path(tmp) / path.name[:-3]
        with gzip.open(path, "rb") as src, open(plain, "wb") as dst:
            shutil.copyfileobj(src, dst)
        yield plain


def _event_sources(path: Path) -> list:
    """Context managers giving what tensorboard's reader takes for ``path``: a gzipped event file
    decompressed; else the path itself (a folder or a plain event file), then each gzipped event
    file in the folder, in name order."""
    if path.is_file() and path.name.endswith(".gz"):
        return [_gunzipped(path)]
    gz = sorted(path.glob("*tfevents*.gz")) if path.is_dir() else []
    return [contextlib.nullcontext(path)] + [_gunzipped(g) for g in gz]


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("paths", nargs="*", help="run folders or event files, in training order")
    ap.add_argument("--run", nargs="+", action="append", default=[], metavar=("LABEL", "PATH"),
                    help="one line per run: a label, then its folders in training order")
    ap.add_argument("--tags", nargs="+", default=DEFAULT_TAGS)
    ap.add_argument("--out", default="outputs/figures/curves.png")
    ap.add_argument("--title", default="")
    a = ap.parse_args(argv)
    if bool(a.paths) == bool(a.run):
        raise SystemExit("give either run folders (positional) or --run LABEL PATH..., not both")
    if any(len(r) < 2 for r in a.run):
        raise SystemExit("--run needs a label and at least one folder")
    groups = [(r[0], r[1:]) for r in a.run] or [("", a.paths)]
    runs = [(label, read_scalars(paths, a.tags)) for label, paths in groups]
    tags = [t for t in a.tags if any(data[t] for _, data in runs)]
    if not tags:
        raise SystemExit(f"none of the tags {a.tags} found in {[p for _, g in groups for p in g]}")
    cols = 3
    rows = (len(tags) + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 2.8 * rows), squeeze=False)
    for ax, t in zip(axes.flat, tags):
        for i, (label, data) in enumerate(runs):
            if data[t]:  # one colour per run in every panel, also where another run lacks the tag
                xs, ys = zip(*data[t])
                ax.plot(xs, ys, lw=1.0, label=label or None, color=f"C{i % 10}")
        if a.run:
            ax.legend(fontsize=7)
        ax.set_title(t, fontsize=9)
        ax.set_xlabel("iteration", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(tags):]:
        ax.axis("off")
    if a.title:
        fig.suptitle(a.title, fontsize=10)
    fig.tight_layout()
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(a.out, dpi=90)
    print(f"wrote {a.out} ({', '.join(tags)})")


if __name__ == "__main__":
    main()
