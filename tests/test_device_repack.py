"""tools/device_repack.sh: the three staging parts of ../shared/device/prepare.sh as two, each file
in exactly one of them, the first under its cap, and a clear error when the parts are missing."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "tools" / "device_repack.sh"

# name -> bytes, a small copy of the real parts' shape (three warp.so pieces, wheels, warp_py)
PARTS = {
    "p0": {"warpso.xz.00": 2600, "mujoco_core.whl": 970},
    "p1": {"warpso.xz.01": 2600, "pyopengl.whl": 310, "tensordict.whl": 90},
    "p2": {"warpso.xz.02": 2600, "mujoco_warp.whl": 250, "warp_py.tar.xz": 145, "hydra.whl": 17},
}


def _repo(tmp_path: Path) -> Path:
    repo = tmp_path / "repo"
    (repo / "tools").mkdir(parents=True)
    shutil.copy(SCRIPT, repo / "tools" / SCRIPT.name)
    subprocess.run(["git", "init", "-q", str(repo)], check=True)
    (repo / ".gitignore").write_text(".device/\n")
    return repo


def _run(repo: Path, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run(["bash", "tools/device_repack.sh"], cwd=repo, capture_output=True,
                          text=True, timeout=60, check=False,
                          env={"PATH": "/usr/bin:/bin", **env})


def test_two_parts_hold_every_file_once_and_the_first_stays_under_its_cap(tmp_path):
    repo = _repo(tmp_path)
    for part, files in PARTS.items():
        d = repo / ".device" / part
        d.mkdir(parents=True)
        (d / "stage.sh").write_text("#!/bin/bash\necho stage\n")
        for name, size in files.items():
            (d / name).write_bytes(bytes([len(name)]) * size)
    cap = 5600
    out = _run(repo, CAP_BYTES=str(cap))
    assert out.returncode == 0, out.stdout + out.stderr
    assert "call 1 carries .device/s0" in out.stdout and "call 2 carries .device/s1" in out.stdout
    s0 = {p.name: p for p in (repo / ".device" / "s0").iterdir()}
    s1 = {p.name: p for p in (repo / ".device" / "s1").iterdir()}
    every = {n for files in PARTS.values() for n in files}
    assert (set(s0) | set(s1)) - {"stage.sh"} == every
    assert not (set(s0) & set(s1)) - {"stage.sh"}, "a file in both parts"
    assert "stage.sh" in s0 and "stage.sh" in s1
    assert sum(p.stat().st_size for n, p in s0.items() if n != "stage.sh") <= cap
    # two of the three warp.so pieces fit under the cap, the third goes to the second call
    assert len([n for n in s0 if n.startswith("warpso")]) == 2
    for name, p in {**s0, **s1}.items():  # same bytes as the original parts
        if name != "stage.sh":
            assert p.read_bytes() == bytes([len(name)]) * p.stat().st_size


def test_missing_parts_say_what_to_run(tmp_path):
    out = _run(_repo(tmp_path))
    assert out.returncode == 2
    assert "prepare.sh" in out.stderr
