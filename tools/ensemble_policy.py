"""Average the actions of several exported policies: one TorchScript actor made of N.

    python tools/ensemble_policy.py /tmp/pol_A /tmp/pol_B /tmp/pol_C --out /tmp/pol_ens
    python -m badminton_rl.eval --policy /tmp/pol_ens --targets 1000 --device cpu --num-envs 170

Each member is an export folder (or its ``policy.pt``) of ``python -m badminton_rl.export``. The
ensemble's action is the mean of the members' deterministic actions on the same observation
(each member applies its own observation normaliser), so members need not lie close in weight
space, unlike a soup of their weights (``tools/graft_actor.py --blend``). The folder gets
``policy.pt`` (TorchScript) and the first member's ``metadata.json`` with an ``ensemble`` record
(the members' files and iterations); every member must take the same observation and give the
same number of actions (checked on a zero observation before anything is written). Costs N
forward passes per control step.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch

from badminton_rl.rl.export import policy_file


class ActionEnsemble(torch.nn.Module):
    """The mean of the members' outputs."""

    def __init__(self, members: list[torch.nn.Module]):
        super().__init__()
        self.members = torch.nn.ModuleList(members)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        actions: list[torch.Tensor] = []
        for m in self.members:
            actions.append(m(obs))
        return torch.stack(actions).mean(0)


def build(paths: list[str], out: str) -> Path:
    if len(paths) < 2:
        raise SystemExit("name at least two member policies")
    files = [policy_file(p) for p in paths]
    metas = []
    for f in files:
        meta_path = f.parent / "metadata.json"
        if not meta_path.is_file():
            raise SystemExit(f"{f}: no metadata.json beside it (not an export folder)")
        metas.append(json.loads(meta_path.read_text()))
    sizes = {str(f): (m.get("obs_sizes") or {}).get("policy") for f, m in zip(files, metas)}
    if None in sizes.values() or len(set(sizes.values())) != 1:
        raise SystemExit(f"the members take different observations: {sizes}")
    members = [torch.jit.load(str(f), map_location="cpu").eval() for f in files]
    obs = torch.zeros(1, int(next(iter(sizes.values()))))
    with torch.inference_mode():
        dims = {str(f): tuple(m(obs).shape) for f, m in zip(files, members)}
    if len(set(dims.values())) != 1:
        raise SystemExit(f"the members give different action shapes: {dims}")
    ens = torch.jit.script(ActionEnsemble(members))
    dest = Path(out)
    dest.mkdir(parents=True, exist_ok=True)
    tmp = dest / "policy.pt.tmp"
    ens.save(str(tmp))
    tmp.replace(dest / "policy.pt")
    meta = dict(metas[0])
    meta["ensemble"] = {"rule": "mean of the members' actions",
                        "members": [{"policy": str(f), "iteration": m.get("iteration")}
                                    for f, m in zip(files, metas)]}
    (dest / "metadata.json").write_text(json.dumps(meta, indent=1))
    return dest / "policy.pt"


def main(argv: list[str] | None = None) -> Path:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("members", nargs="+", help="export folders (or their policy.pt)")
    ap.add_argument("--out", required=True, help="folder for the ensemble's policy.pt")
    a = ap.parse_args(argv)
    path = build(a.members, a.out)
    print(f"ensemble of {len(a.members)} -> {path}")
    return path


if __name__ == "__main__":
    main()
