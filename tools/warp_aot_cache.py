"""Build Warp's CUDA kernel cache for our model on a machine without a GPU (ahead of time).

A fresh GPU machine spends its first ~136 s compiling mujoco_warp's kernels for our scene
(TRAINING.md). Warp's NVRTC compiles CUDA code without a GPU or a driver, so this tool runs
the environment on Warp's CPU device for a few steps, records every kernel module that is
launched and the block size that the same launch asks for on a GPU, compiles each of those
modules for the GPU architecture (sm_90: H100 and H200) into Warp's kernel cache, and packs
the CUDA entries into an archive that `tools/device_warp_cache.sh restore ARCHIVE` unpacks on
the GPU machine:

    python tools/warp_aot_cache.py --out .device/warpcache_sm90.tar.xz
    # then, on the GPU machine (carry the archive):
    bash tools/device_warp_cache.sh restore .device/warpcache_sm90.tar.xz

A module whose CUDA launch differs from its CPU launch (a few mujoco_warp paths choose their
kernels or block sizes by device) is not covered; it compiles on the GPU as before, so a miss
costs only time. Warp picks PTX or CUBIN on the GPU by comparing the driver's CUDA version
with its NVRTC's: warp-lang 1.19.0 bundles NVRTC 13.4 and the lent machines' driver 580 is
CUDA 13.0, so Warp builds CUBIN there, the default here (`--formats ptx cubin` builds both).
"""
from __future__ import annotations

import argparse
import os
import sys
import tarfile
import time
from pathlib import Path
from typing import Self

import warp as wp
from warp._src import context as wpc

CUDA_DEFAULT_BLOCK_DIM = 256  # Warp's block size for a CUDA launch that names none


class LaunchRecorder:
    """Records (module, block size on CUDA) for every kernel module loaded by a CPU launch.

    Warp resolves the requested ``block_dim`` for the device (``_resolve_launch_block_dim``:
    1 on the CPU) and then loads the kernel's module; the recorder keeps the requested value
    (for ``launch_tiled``, the one it was called with, not the resolved one it forwards to
    ``launch``) and pairs it with the module that is loaded next.
    """

    def __init__(self) -> None:
        self.entries: dict[tuple[int, int], tuple[object, int]] = {}
        self._requested: int | None = None
        self._orig_resolve = wpc._resolve_launch_block_dim
        self._orig_load = wpc.Module.load

    def __enter__(self) -> Self:
        rec = self

        def resolve(device, block_dim):
            caller = sys._getframe(1)
            # launch_tiled resolves its request, then forwards the resolved value to launch
            forwarded = (caller.f_code.co_name == "launch" and caller.f_back is not None
                         and caller.f_back.f_code.co_name == "launch_tiled")
            if not forwarded:
                rec._requested = None if isinstance(block_dim, wpc._ResolvedBlockDim) else block_dim
            return rec._orig_resolve(device, block_dim)

        def load(module, device, block_dim=None, *args, **kwargs):
            req = rec._requested
            rec._requested = None
            cuda_bd = req if req is not None and req > 0 else CUDA_DEFAULT_BLOCK_DIM
            rec.entries.setdefault((id(module), cuda_bd), (module, cuda_bd))
            return rec._orig_load(module, device, block_dim, *args, **kwargs)

        wpc._resolve_launch_block_dim = resolve
        wpc.Module.load = load
        return self

    def __exit__(self, *exc) -> None:
        wpc._resolve_launch_block_dim = self._orig_resolve
        wpc.Module.load = self._orig_load


def drive_env(stage: str, num_envs: int, steps: int, overrides: list[str]) -> None:
    """Build the training env on the CPU device and step it (with a full reset between)."""
    import torch

    from badminton_rl.envs.badminton import BadmintonEnv
    from badminton_rl.envs.config import env_config_from_hydra
    from badminton_rl.train import compose_config

    cfg = compose_config([f"stage={stage}", f"num_envs={num_envs}", "device=cpu", *overrides])
    env = BadmintonEnv(env_config_from_hydra(cfg))
    env.randomize_episode_phase()
    gen = torch.Generator().manual_seed(0)
    for i in range(steps):
        if i == steps // 2:
            env._reset(torch.ones(env.num_envs, dtype=torch.bool))
        env.step(0.5 * torch.randn(env.num_envs, env.num_actions, generator=gen))


def compile_for_cuda(entries, arch: int, formats: list[str]) -> tuple[int, int, list[str]]:
    """Compile each recorded (module, block size) into Warp's kernel cache; returns
    (compiled, already cached, failures).

    Not ``wp.compile_aot_module``: it compiles only the module's default block-size variant,
    and the tiled mujoco_warp kernels launch with their own (``m.block_dim``), a separate
    variant with its own hash and cache entry."""
    compiled = cached = 0
    failed = []
    for i, (module, bd) in enumerate(entries, 1):
        options = module.resolve_options(wp.config, block_dim=bd)
        for fmt in formats:
            try:
                did = module._compile(None, None, None, output_arch=arch, use_ptx=(fmt == "ptx"),
                                      options=options)
            except (RuntimeError, OSError, ValueError) as e:  # one failure must not lose the others
                failed.append(f"{module.name} (block_dim {bd}, {fmt}): {type(e).__name__}: {e}")
                continue
            compiled += bool(did)
            cached += not did
        if i % 10 == 0 or i == len(entries):
            print(f"[warp_aot_cache] {i}/{len(entries)} modules ({compiled} compiled, "
                  f"{cached} cached, {len(failed)} failed)", flush=True)
    return compiled, cached, failed


def pack(out: Path, arch: int) -> int:
    """Archive the cache's CUDA entries for ``arch`` (with each module's metadata) as
    ``warp/<version>/<module>/...``, the layout device_warp_cache.sh restores."""
    root = Path(wp.config.kernel_cache_dir)
    files = [p for p in root.glob("*/*") if f".sm{arch}" in p.name or p.suffix == ".meta"]
    mods = {p.parent for p in files if f".sm{arch}" in p.name}
    out.parent.mkdir(parents=True, exist_ok=True)
    with tarfile.open(out, "w:xz") as tar:
        for p in sorted(files):
            if p.parent in mods:
                tar.add(p, arcname=f"warp/{root.name}/{p.parent.name}/{p.name}")
    return len(mods)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path(".device/warpcache_sm90.tar.xz"))
    ap.add_argument("--arch", type=int, default=90, help="CUDA compute capability (90: H100/H200)")
    ap.add_argument("--formats", nargs="+", default=["cubin"], choices=["ptx", "cubin"])
    ap.add_argument("--stages", nargs="+", default=["s2", "s3"],
                    help="stages whose envs are driven (S3 batches the randomised model fields)")
    ap.add_argument("--num-envs", type=int, default=4)
    ap.add_argument("--steps", type=int, default=4)
    ap.add_argument("overrides", nargs="*", help="Hydra overrides for the env, as in training")
    args = ap.parse_args(argv)

    wp.init()
    if not wpc.runtime.nvrtc_supported_archs or args.arch not in wpc.runtime.nvrtc_supported_archs:
        print(f"this Warp build cannot compile for sm_{args.arch} "
              f"(NVRTC archs: {sorted(wpc.runtime.nvrtc_supported_archs or [])})", file=sys.stderr)
        return 2
    t0 = time.time()
    with LaunchRecorder() as rec:
        for stage in args.stages:
            print(f"[warp_aot_cache] driving the {stage} env on the CPU "
                  f"({args.num_envs} worlds, {args.steps} steps)", flush=True)
            drive_env(stage, args.num_envs, args.steps, args.overrides)
    entries = list(rec.entries.values())
    print(f"[warp_aot_cache] {len(entries)} (module, block size) pairs launched "
          f"({time.time() - t0:.0f} s); compiling for sm_{args.arch} as {'+'.join(args.formats)}",
          flush=True)
    compiled, cached, failed = compile_for_cuda(entries, args.arch, args.formats)
    for f in failed:
        print(f"[warp_aot_cache] failed: {f}", file=sys.stderr)
    n = pack(args.out, args.arch)
    size = os.path.getsize(args.out) / 2**20
    print(f"[warp_aot_cache] {n} modules for sm_{args.arch} -> {args.out} ({size:.1f} MiB), "
          f"{compiled} compiled, {cached} already cached, {len(failed)} failed, "
          f"{time.time() - t0:.0f} s in all", flush=True)
    return 1 if failed and not n else 0


if __name__ == "__main__":
    sys.exit(main())
