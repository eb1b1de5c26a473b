"""Export a checkpoint's actor: TorchScript (``policy.pt``), ONNX and a metadata JSON.

The metadata is everything a robot-side loop needs to build the observation and apply the
action exactly as in training: the observation layout, joint order, action scale, home pose,
PD gains and torque limits, plus provenance (config hash, iterations and GPU time per stage).
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any

import torch
from rsl_rl.models import MLPModel
from tensordict import TensorDict

from badminton_rl.rl.checkpoint import CheckpointError, load_checkpoint, save_atomic

META_VERSION = 1


def actor_from_checkpoint(data: dict) -> MLPModel:
    """Rebuild the rsl-rl actor of a checkpoint (no env needed)."""
    infos = data.get("infos") or {}
    cfg = infos.get("config") or {}
    sizes = infos.get("obs_sizes")
    if not sizes or "policy" not in sizes:
        raise CheckpointError("checkpoint has no obs_sizes: it was not written by "
                              "badminton_rl's runner")
    actor_cfg = dict((cfg.get("agent") or {}).get("actor") or {})
    actor_cfg.pop("class_name", None)
    num_actions = int(infos.get("num_actions", 21))
    obs = TensorDict({"policy": torch.zeros(1, int(sizes["policy"]))}, batch_size=[1])
    actor = MLPModel(obs, {"actor": ["policy"]}, "actor", num_actions, **actor_cfg)
    actor.load_state_dict(data["actor_state_dict"])
    actor.eval()
    return actor


POLICY_NAME = "policy.pt"  # the TorchScript actor in an export folder


def policy_file(path: str | os.PathLike) -> Path:
    """The TorchScript policy a command line names: a file, or an export folder (the one
    :func:`export` wrote) standing for its ``policy.pt``; a clear error when there is none."""
    path = Path(path)
    if path.is_dir():
        path = path / POLICY_NAME
    if not path.is_file():
        raise SystemExit(f"policy file not found: {path}")
    return path


def read_metadata(policy_path: str | os.PathLike) -> dict[str, Any]:
    """The ``metadata.json`` that :func:`export` wrote beside a policy file; ``{}`` when there
    is none (a policy from elsewhere)."""
    path = Path(policy_path).with_name("metadata.json")
    return json.loads(path.read_text()) if path.is_file() else {}


def last_stage(meta: dict[str, Any]) -> dict[str, Any]:
    """The record of the last training stage in a policy's metadata (``stages[-1]``: stage,
    iterations, device, robot_sha256, ...); ``{}`` when there is none."""
    stages = meta.get("stages") or []
    return stages[-1] if stages else {}


def config_hash(cfg: dict) -> str:
    return hashlib.sha256(json.dumps(cfg, sort_keys=True, default=str).encode()).hexdigest()[:16]


def export(checkpoint: str | os.PathLike, out_dir: str | os.PathLike,
           weights_copy: bool = True) -> dict[str, Any]:
    """Write ``policy.pt``, ``policy.onnx``, ``metadata.json`` (and ``checkpoint.pt`` with
    weights only) into ``out_dir``; returns the metadata."""
    data = load_checkpoint(checkpoint)
    actor = actor_from_checkpoint(data)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    jit = torch.jit.script(actor.as_jit().to("cpu"))
    jit.save(str(out / POLICY_NAME))
    onnx_ok = True
    try:
        onnx_model = actor.as_onnx(verbose=False).to("cpu").eval()
        torch.onnx.export(onnx_model, onnx_model.get_dummy_inputs(), str(out / "policy.onnx"),
                          export_params=True, opset_version=18,
                          input_names=onnx_model.input_names, output_names=onnx_model.output_names,
                          dynamo=False)
    except Exception as exc:  # noqa: BLE001 - ONNX is optional for deployment
        onnx_ok = False
        print(f"[export] ONNX export failed ({type(exc).__name__}: {exc}); TorchScript written")
    infos = data.get("infos") or {}
    meta = dict(infos.get("deploy") or {})
    meta.update({
        "meta_version": META_VERSION,
        "obs_sizes": infos.get("obs_sizes"),
        "config_hash": config_hash(infos.get("config") or {}),
        "iteration": int(data.get("iter", 0)),
        "train_seconds": infos.get("train_seconds"),
        "wall_seconds": infos.get("wall_seconds"),  # None: trained before the loop's wall count
        "wall_from_iter": infos.get("wall_from_iter"),
        "stages": infos.get("stages", []),
        "graft": infos.get("graft"),  # tools/graft_actor.py's record (None: no graft upstream)
        "onnx": onnx_ok,
        "source_checkpoint": str(checkpoint),
    })
    (out / "metadata.json").write_text(json.dumps(meta, indent=2))
    if weights_copy:
        save_atomic({"actor_state_dict": data["actor_state_dict"], "iter": data.get("iter", 0),
                     "infos": {k: infos[k] for k in ("obs_sizes", "config", "num_actions",
                                                     "stages", "deploy", "train_seconds",
                                                     "wall_seconds", "wall_from_iter", "graft")
                               if k in infos}}, out / "checkpoint.pt")
    return meta


def main() -> None:
    import argparse

    ap = argparse.ArgumentParser(description="Export a badminton_rl checkpoint for deployment")
    ap.add_argument("checkpoint")
    ap.add_argument("--out", default="policies/target_known")
    a = ap.parse_args()
    meta = export(a.checkpoint, a.out)
    print(f"exported {a.checkpoint} -> {a.out} (iteration {meta['iteration']}, "
          f"obs {meta['obs_sizes']}, onnx {meta['onnx']})")


if __name__ == "__main__":
    main()
