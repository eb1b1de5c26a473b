"""Graft parts of one checkpoint's actor onto another's: where did a gain in training live?

    python tools/graft_actor.py BASE.pt DONOR.pt --parts normalizer --out /tmp/graft.pt
    python -m badminton_rl.export /tmp/graft.pt --out /tmp/pol_graft   # then badminton_rl.eval
    python tools/graft_actor.py A.pt B.pt --parts all --blend 0.5 --out /tmp/soup.pt

Writes a copy of BASE with the named parts of its actor taken from DONOR. ``--blend T`` takes
BASE + T (DONOR - BASE) instead of DONOR's values (T = 1, the default, copies; 0.5 averages two
runs branched from one checkpoint, a "model soup"; T > 1 goes on past DONOR along the change
from BASE); integer tensors (the normaliser's sample count) are DONOR's at any T. The parts:
``normalizer`` (the running observation mean and variance), ``hidden`` (the MLP's layers before
the last), ``output`` (the last linear layer, the action mean) and ``std`` (the action noise,
which a deterministic eval does not use). Both checkpoints must come from the same actor (the
same keys and shapes), as consecutive checkpoints of one run do; the grafted network is only
meaningful where they are close, e.g. a few hundred iterations apart at a small learning rate.
The critic, optimizer, iteration and metadata stay BASE's, plus a record of the graft
(``infos.graft``: the two files and iterations, the parts, the blend, DONOR's stage records, and
the records of earlier grafts in either), which ``python -m badminton_rl.export`` copies into a
policy's metadata. Used in session 42 to ask whether
S3 run 6's gain (9767 -> 10339) was in the weights or in the observation normaliser
(TRAINING.md, "Where run 6's gain lives").
"""

from __future__ import annotations

import argparse
import copy
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from badminton_rl.rl.checkpoint import CheckpointError, load_checkpoint, save_atomic

PARTS = ("normalizer", "hidden", "output", "std")
ALL = "all"  # every part


def _output_layer(actor: dict) -> str:
    """The prefix of the MLP's last linear layer (``mlp.6`` of ``mlp.0``, ``mlp.2``, ...)."""
    prefixes = {k.rsplit(".", 1)[0] for k in actor if k.startswith("mlp.") and k.endswith(".weight")}
    return max(prefixes, key=lambda p: int(p.split(".")[1]))


def part_of(key: str, output_layer: str) -> str | None:
    """Which part an actor key belongs to, or None for a key no part names."""
    if key.startswith("obs_normalizer."):
        return "normalizer"
    if key.startswith("distribution."):
        return "std"
    if key.startswith(output_layer + "."):
        return "output"
    if key.startswith("mlp."):
        return "hidden"
    return None


def check_same_actor(a: dict, d: dict) -> None:
    """ValueError unless the actor state dicts ``a`` and ``d`` have the same keys and shapes."""
    if a.keys() != d.keys():
        raise ValueError(f"the actors differ in keys: {sorted(set(a) ^ set(d))}")
    shapes = [k for k in a if a[k].shape != d[k].shape]
    if shapes:
        raise ValueError(f"the actors differ in shape at {shapes}")


def graft(base: dict, donor: dict, parts: list[str], blend: float = 1.0
          ) -> tuple[dict, list[str]]:
    """BASE with the actor keys of ``parts`` from DONOR (blended by ``blend``), and those keys."""
    if ALL in parts:
        parts = list(PARTS)
    unknown = sorted(set(parts) - set(PARTS))
    if unknown:
        raise ValueError(f"unknown part(s) {unknown}; choose from {list(PARTS)}")
    a, d = base["actor_state_dict"], donor["actor_state_dict"]
    check_same_actor(a, d)
    output_layer = _output_layer(a)
    out = copy.deepcopy(base)
    taken = [k for k in a if part_of(k, output_layer) in parts]
    for k in taken:
        if blend == 1.0 or not d[k].is_floating_point():
            out["actor_state_dict"][k] = d[k].clone()
        else:
            out["actor_state_dict"][k] = a[k] + blend * (d[k] - a[k])
    base_infos, donor_infos = base.get("infos") or {}, donor.get("infos") or {}
    out.setdefault("infos", {})["graft"] = {
        "parts": list(parts), "blend": float(blend),
        "base_iter": int(base.get("iter", 0)), "donor_iter": int(donor.get("iter", 0)),
        "donor_stages": copy.deepcopy(donor_infos.get("stages", [])),
        "base_graft": copy.deepcopy(base_infos.get("graft")),
        "donor_graft": copy.deepcopy(donor_infos.get("graft"))}
    return out, taken


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("base", help="checkpoint to copy")
    ap.add_argument("donor", help="checkpoint whose actor parts are taken")
    ap.add_argument("--parts", required=True,
                    help=f"comma-separated, of {', '.join(PARTS)}, or {ALL}")
    ap.add_argument("--blend", type=float, default=1.0,
                    help="take BASE + BLEND (DONOR - BASE) (default 1: DONOR's values)")
    ap.add_argument("--out", required=True, help="where to write the grafted checkpoint")
    args = ap.parse_args(argv)
    parts = [p.strip() for p in args.parts.split(",") if p.strip()]
    try:
        out, taken = graft(load_checkpoint(args.base), load_checkpoint(args.donor), parts,
                           args.blend)
    except (CheckpointError, ValueError) as exc:
        ap.error(str(exc))
    out["infos"]["graft"].update(base=str(args.base), donor=str(args.donor))
    save_atomic(out, args.out)
    print(f"[graft] {args.out}: {args.base} with {len(taken)} actor tensors of {args.donor} "
          f"({', '.join(parts)}, blend {args.blend:g}): {', '.join(taken)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
