"""tools/warp_aot_cache.py: the launch recorder and the GPU-less CUDA compile (no GPU needed)."""

from __future__ import annotations

import tarfile

import pytest
import warp as wp


@wp.kernel(module="unique")
def _scale(a: wp.array(dtype=float)):
    i = wp.tid()
    a[i] = a[i] * 2.0


@wp.kernel(module="unique")
def _tiled_sum(a: wp.array2d(dtype=float), out: wp.array(dtype=float)):
    i, _lane = wp.tid()
    t = wp.tile_load(a[i], shape=8)
    wp.tile_store(out, wp.tile_sum(t), offset=i)


@pytest.fixture
def tool(load_tool):
    return load_tool("warp_aot_cache")


def test_recorder_keeps_the_block_size_a_gpu_launch_would_use(tool):
    a = wp.zeros(4, dtype=float, device="cpu")
    m = wp.zeros((2, 8), dtype=float, device="cpu")
    s = wp.zeros(2, dtype=float, device="cpu")
    with tool.LaunchRecorder() as rec:
        wp.launch(_scale, dim=4, inputs=[a], device="cpu")  # no block_dim: 256 on CUDA
        wp.launch_tiled(_tiled_sum, dim=2, inputs=[m], outputs=[s], block_dim=32, device="cpu")
    got = {(mod.name, bd) for mod, bd in rec.entries.values()}
    assert got == {(_scale.module.name, 256), (_tiled_sum.module.name, 32)}
    # the patch is undone on exit
    from warp._src import context as wpc
    assert wpc.Module.load is rec._orig_load


def test_compiles_a_cubin_for_sm90_without_a_gpu_and_packs_it(tool, tmp_path, monkeypatch):
    monkeypatch.setattr(wp.config, "kernel_cache_dir", str(tmp_path / "cache" / wp.__version__))
    compiled, cached, failed = tool.compile_for_cuda([(_scale.module, 256)], 90, ["cubin"])
    assert (compiled, cached, failed) == (1, 0, [])
    # a second pass finds the binary in the cache
    assert tool.compile_for_cuda([(_scale.module, 256)], 90, ["cubin"])[:2] == (0, 1)
    ident = _scale.module.get_module_identifier(256)
    assert (tmp_path / "cache" / wp.__version__ / ident / f"{ident}.sm90.cubin").stat().st_size > 0
    out = tmp_path / "a.tar.xz"
    assert tool.pack(out, 90) == 1
    with tarfile.open(out) as tar:
        names = tar.getnames()
    assert f"warp/{wp.__version__}/{ident}/{ident}.sm90.cubin" in names
    assert any(n.endswith(".meta") for n in names)
