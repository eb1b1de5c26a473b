"""The uniform mean of several checkpoints' actors: an average along a run (SWA-style).

    python tools/average_actors.py A.pt B.pt C.pt D.pt --out /tmp/mean.pt
    python tools/average_actors.py --run-dir /tmp/runs/C1 --from-iter 12740 --out /tmp/C1_mean.pt
    python -m badminton_rl.export /tmp/mean.pt --out /tmp/pol_mean   # then badminton_rl.eval

Every floating-point tensor of the actor (the MLP, the observation normaliser's mean, variance
and std, the action noise) becomes the elementwise mean over the checkpoints; integer tensors
(the normaliser's sample count) and everything outside the actor (critic, optimizer, iteration,
stage records) are the newest checkpoint's (the highest iteration), so a resume from the mean
continues that one's line. Why: the deterministic policy of one run swings by 10-15 points of
success between checkpoints a few hundred iterations apart, while the weights stay close
(TRAINING.md, "S3, run 13"); a mean over checkpoints of one run (or of sibling runs from one
start) is what `tools/graft_actor.py --blend 0.5` does for two. The checkpoints must share one
actor (the same keys and shapes). ``infos.graft`` records the files, their iterations and the
other checkpoints' stage records and grafts, which ``python -m badminton_rl.export`` copies into
a policy's metadata.

``--run-dir DIR --from-iter N`` takes DIR's ``model_<it>.pt`` with it >= N (and ``model_last.pt``
when its iteration is newer than all of them); ``--last K`` then keeps the newest K of those. A
mean over a run that is still climbing pulls the policy back toward its early actors (the 2 h
line's 87 actors from 4700 to 6414 scored 39.8 % against the last one's 64.3 %: TRAINING.md "The
2 h line's S3"), so ``--last`` averages a window that moves with the run.
"""

from __future__ import annotations

import argparse
import copy
import re
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))  # graft_actor

from graft_actor import PARTS, check_same_actor

from badminton_rl.rl.checkpoint import LAST_NAME, CheckpointError, load_checkpoint, save_atomic


def mean_of(ckpts: list[dict]) -> dict:
    """A copy of the newest of ``ckpts`` whose actor's float tensors are the mean over all."""
    if len(ckpts) < 2:
        raise ValueError(f"need at least two checkpoints to average, got {len(ckpts)}")
    actors = [c["actor_state_dict"] for c in ckpts]
    keys = actors[0].keys()
    for i, a in enumerate(actors[1:], 1):
        try:
            check_same_actor(actors[0], a)
        except ValueError as exc:
            raise ValueError(f"checkpoint {i} against checkpoint 0: {exc}") from None
    newest = max(range(len(ckpts)), key=lambda i: int(ckpts[i].get("iter", 0)))
    out = copy.deepcopy(ckpts[newest])
    for k in keys:
        if actors[0][k].is_floating_point():
            out["actor_state_dict"][k] = sum(a[k].double() for a in actors).div(len(actors)).to(
                actors[0][k].dtype)
    others = [c for i, c in enumerate(ckpts) if i != newest]
    out.setdefault("infos", {})["graft"] = {
        "parts": list(PARTS), "mean_of": len(ckpts),
        "iters": [int(c.get("iter", 0)) for c in ckpts], "base_iter": int(out.get("iter", 0)),
        "base_graft": copy.deepcopy((ckpts[newest].get("infos") or {}).get("graft")),
        "member_stages": [copy.deepcopy((c.get("infos") or {}).get("stages", [])) for c in others],
        "member_grafts": [copy.deepcopy((c.get("infos") or {}).get("graft")) for c in others]}
    return out


def run_checkpoints(run_dir: Path, from_iter: int) -> list[Path]:
    """``run_dir``'s ``model_<it>.pt`` with it >= ``from_iter``, oldest first."""
    found = []
    for p in run_dir.glob("model_*.pt"):
        m = re.fullmatch(r"model_(\d+)\.pt", p.name)
        if m and int(m.group(1)) >= from_iter:
            found.append((int(m.group(1)), p))
    return [p for _, p in sorted(found)]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("checkpoints", nargs="*", help="checkpoints to average (two or more)")
    ap.add_argument("--run-dir", help="take the run folder's model_<it>.pt instead")
    ap.add_argument("--from-iter", type=int, default=0, help="with --run-dir: it >= this")
    ap.add_argument("--last", type=int, default=None,
                    help="with --run-dir: only the newest LAST of those checkpoints")
    ap.add_argument("--out", required=True, help="where to write the averaged checkpoint")
    args = ap.parse_args(argv)
    paths = [Path(p) for p in args.checkpoints]
    if args.run_dir:
        if paths:
            ap.error("give checkpoints or --run-dir, not both")
        paths = run_checkpoints(Path(args.run_dir), args.from_iter)
        if args.last is not None:  # load no more than the window (a long run has ~100)
            paths = paths[-args.last:]
    elif args.last is not None:
        ap.error("--last needs --run-dir")
    if args.last is not None and args.last < 2:
        ap.error(f"--last must be at least 2 (a mean of two or more), got {args.last}")
    try:
        ckpts = [load_checkpoint(p) for p in paths]
        if args.run_dir:
            last = Path(args.run_dir) / LAST_NAME
            if last.is_file():
                ck = load_checkpoint(last)
                if not ckpts or int(ck.get("iter", 0)) > max(int(c.get("iter", 0)) for c in ckpts):
                    paths.append(last)
                    ckpts.append(ck)
            if args.last is not None:
                paths, ckpts = paths[-args.last:], ckpts[-args.last:]
        out = mean_of(ckpts)
    except (CheckpointError, ValueError) as exc:
        ap.error(str(exc))
    out["infos"]["graft"]["files"] = [str(p) for p in paths]
    save_atomic(out, args.out)
    print(f"[average] {args.out}: the mean of {len(ckpts)} actors (iterations "
          f"{', '.join(str(i) for i in out['infos']['graft']['iters'])}); the rest from iteration "
          f"{out['iter']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
