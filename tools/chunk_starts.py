"""What each start of a chunked run cost: the dip of a training metric after each (re)start.

    python tools/chunk_starts.py RUN/c1 RUN/c2 RUN/c3 ... [--tag Hit/success_rate] [--level 0.9]

Each path holds one chunk's tensorboard events, in training order (each chunk resumed from the
one before). For every chunk it prints: its first iteration; the level it is measured against
(the mean of the tag over the last 20 iterations of the chunk before; for the first chunk, of
its own last 20); the lowest value in its first 20 iterations; and how many iterations the
5-iteration running mean took to come back to ``--level`` x that level (``-`` when it did not
within the chunk). The iterations until then are training the start cost. Every start resets all
worlds at once (TRAINING.md, "The chunk starts"); ``tools/device_bg.sh`` runs one process for a
whole device window instead.
"""

from __future__ import annotations

import argparse

from plot_curves import read_scalars

WINDOW, RUNNING = 20, 5


def start_costs(chunks: list[list[tuple[int, float]]], level: float = 0.9) -> list[dict]:
    """One row per chunk (``(step, value)`` series in training order): first step, reference
    level, lowest of the first ``WINDOW`` values, iterations to recover (None if never)."""
    rows, before = [], None
    for series in chunks:
        if not series:
            raise ValueError("a chunk without values of the tag")
        vals = [v for _, v in series]
        tail = vals[-WINDOW:]
        base = before if before is not None else tail
        ref = sum(base) / len(base)
        recovered = None
        for i in range(len(vals)):
            run = vals[max(0, i - RUNNING + 1):i + 1]
            if i >= RUNNING - 1 and sum(run) / len(run) >= level * ref:
                recovered = i + 1
                break
        rows.append({"start": series[0][0], "reference": ref, "lowest": min(vals[:WINDOW]),
                     "recovered_after": recovered})
        before = tail
    return rows


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("chunks", nargs="+", help="one events folder or file per chunk, in order")
    ap.add_argument("--tag", default="Hit/success_rate")
    ap.add_argument("--level", type=float, default=0.9,
                    help="recovered at this fraction of the level before the start")
    a = ap.parse_args(argv)
    chunks = [read_scalars([p], [a.tag])[a.tag] for p in a.chunks]
    print(f"{a.tag}: chunk, first iteration, level before, lowest in the first {WINDOW}, "
          f"iterations to {a.level:.0%} of the level ({RUNNING}-iteration mean)")
    for path, r in zip(a.chunks, start_costs(chunks, a.level)):
        rec = "-" if r["recovered_after"] is None else str(r["recovered_after"])
        print(f"{path}  {r['start']}  {r['reference']:.3f}  {r['lowest']:.3f}  {rec}")


if __name__ == "__main__":
    main()
