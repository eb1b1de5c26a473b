"""Training targets: the paper's sampled shuttle flights, filtered to the robot's hitting box.

Sampler (paper Sec. 5.1): launch ``p ~ U(ranges)``, ``v ~ U(ranges)`` (world frame, m and m/s;
the shuttle comes from ``x in [5, 8]`` towards the robot near ``x = 0``, which faces +x), drag
length ``L' = alpha * L`` with ``alpha ~ U(alpha_range)`` when given.

Interception rule: the first *descending* crossing of a hitting height ``z*``, found in
continuous time (not on a sample grid). ``hit_height="entry"`` (default): ``z* = band[1]``,
where the descending flight enters the band (the issue's rule, and the EKF's ``z_cross`` in
:mod:`badminton_rl.shuttle.intercept`, so training and deployment targets agree).
``hit_height="uniform"``: each flight draws ``z* ~ U(band)``, the continuous version of the
paper's "first sample inside the band" (its Fig. 9 target sits at z = 1.541 m), which spreads
the target heights over the band. A flight is kept when its interception lies in ``box`` (x, y)
and happens at ``t >= min_time``.

Fast path (CPU, see docs/shuttle.md; the engine is :mod:`badminton_rl.shuttle.flight_batch`):
flights are integrated component-wise with RK4 at a per-flight step
``dt = STEP_FRACTION * min(L/|v|, |v|/g)`` (the drag and gravity time scales), written into
preallocated rows; flights that have crossed, or that can no longer meet the box (x and y are
monotonic, a descending shuttle never climbs again), are dropped from the working set; the
crossing is refined by Newton's method on an RK4 step from the bracketing state. Only the kept
flights are then re-integrated at the 50 Hz sample grid. Only IEEE-exact elementwise operations
touch a flight, so results are bit-identical for any ``chunk_size``.
"""

from __future__ import annotations

import datetime as _dt
import itertools
import os
from dataclasses import dataclass, field, replace
from pathlib import Path

import torch
from tqdm import tqdm

from badminton_rl.fileio import torch_save_atomic
from badminton_rl.math3d import quat_from_z_axis
from badminton_rl.shuttle.dynamics import DEFAULT_L
from badminton_rl.shuttle.flight_batch import (
    _RK4,  # noqa: F401  (unused here; tests reach it as dataset._RK4)
    SAMPLE_DT,
    STEP_FRACTION,
    _intercept_chunk,
    _refine,  # noqa: F401  (unused here; tests reach it as dataset._refine)
    _run,
    _sample_block,
)

__all__ = [
    "FORMAT_VERSION",
    "GENERATOR_VERSION",
    "PAPER_BAND",
    "PAPER_BOX",
    "PAPER_RANGES",
    "SAMPLE_DT",
    "DatasetError",
    "TargetDataset",
    "generate",
]

FORMAT_VERSION = 1
GENERATOR_VERSION = "adaptive-rk4-newton/1"
PAPER_RANGES: dict[str, tuple[float, float]] = {
    "px": (5.0, 8.0), "py": (-2.0, 2.0), "pz": (-0.5, 2.5),
    "vx": (-25.0, -13.0), "vy": (-3.0, 3.0), "vz": (9.0, 18.0),
}
PAPER_BOX: dict[str, tuple[float, float]] = {"x": (-0.8, 0.8), "y": (-1.0, 0.2)}
PAPER_BAND = (1.5, 1.6)

_CPU_CHUNK = 1 << 17
_TENSOR_FIELDS = ("hit_pos", "hit_time", "hit_quat", "hit_vel", "launch_pos", "launch_vel",
                  "L", "flight_pos", "flight_len")


class DatasetError(ValueError):
    """A target dataset file that cannot be used (unreadable, other format, missing fields)."""


@dataclass
class TargetDataset:
    """Kept flights, ``n`` of them; world frame, SI units, float32 (``flight_len`` long).

    hit_pos (n, 3) interception position; hit_time (n,) launch -> interception, s;
    hit_quat (n, 4) racket target (w, x, y, z) whose z-axis is n* = -v/|v| at the interception;
    hit_vel (n, 3) shuttle velocity there; launch_pos, launch_vel (n, 3); L (n,) drag length, m;
    flight_pos (n, T, 3) the flight at t = SAMPLE_DT * k; flight_len (n,) number of samples with
    t <= hit_time, later samples repeat the last valid one.
    """

    hit_pos: torch.Tensor
    hit_time: torch.Tensor
    hit_quat: torch.Tensor
    hit_vel: torch.Tensor
    launch_pos: torch.Tensor
    launch_vel: torch.Tensor
    L: torch.Tensor
    flight_pos: torch.Tensor
    flight_len: torch.Tensor
    meta: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return self.hit_time.shape[0]

    def tensors(self) -> dict[str, torch.Tensor]:
        return {name: getattr(self, name) for name in _TENSOR_FIELDS}

    def to(self, device: str | torch.device) -> TargetDataset:
        return replace(self, **{k: v.to(device) for k, v in self.tensors().items()})

    def subset(self, idx: torch.Tensor | slice) -> TargetDataset:
        """Rows ``idx`` (index tensor, bool mask or slice); ``meta`` is shared, not copied."""
        if isinstance(idx, torch.Tensor):
            idx = idx.to(self.hit_time.device)
        return replace(self, **{k: v[idx] for k, v in self.tensors().items()})

    def save(self, path: str | os.PathLike) -> None:
        """Write atomically (temp file in the same folder, then ``os.replace``)."""
        payload = {"format_version": FORMAT_VERSION, "meta": dict(self.meta),
                   "tensors": {k: v.detach().cpu() for k, v in self.tensors().items()}}
        torch_save_atomic(payload, path)

    @classmethod
    def load(cls, path: str | os.PathLike, device: str | torch.device = "cpu") -> TargetDataset:
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"target dataset {path} does not exist; create it with "
                                    f"`python tools/gen_trajectories.py --out {path}`")
        try:
            payload = torch.load(path, map_location="cpu", weights_only=True)
        except Exception as e:  # torch raises many types for truncated / foreign files
            raise DatasetError(f"cannot read target dataset {path}: {type(e).__name__}: {e}") from e
        if not isinstance(payload, dict) or "format_version" not in payload:
            raise DatasetError(f"{path} is not a badminton_rl target dataset (no format_version)")
        version = payload["format_version"]
        if version != FORMAT_VERSION:
            raise DatasetError(f"{path} has target dataset format version {version}, but this "
                               f"code reads format version {FORMAT_VERSION}; regenerate it with "
                               "tools/gen_trajectories.py")
        tensors = payload.get("tensors", {})
        missing = [k for k in _TENSOR_FIELDS if k not in tensors]
        if missing:
            raise DatasetError(f"{path} lacks the fields {', '.join(missing)}")
        n = tensors["hit_time"].shape[0]
        bad = [k for k, v in tensors.items() if k in _TENSOR_FIELDS and v.shape[:1] != (n,)]
        if bad:
            raise DatasetError(f"{path}: fields {', '.join(bad)} do not have {n} rows")
        ds = cls(**{k: tensors[k] for k in _TENSOR_FIELDS}, meta=dict(payload.get("meta", {})))
        return ds.to(device)


# ---------------------------------------------------------------------------------------------
# input checks and sampling


def _check_pair(name: str, pair, positive: bool = False) -> tuple[float, float]:
    try:
        lo, hi = (float(x) for x in pair)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a (low, high) pair of numbers, got {pair!r}") from None
    if not (lo <= hi):  # also catches NaN
        raise ValueError(f"{name} range must have low <= high, got ({lo}, {hi})")
    if positive and lo <= 0:
        raise ValueError(f"{name} range must be > 0, got ({lo}, {hi})")
    return lo, hi


def _merge(name: str, defaults: dict, overrides: dict | None) -> dict[str, tuple[float, float]]:
    overrides = dict(overrides or {})
    unknown = sorted(set(overrides) - set(defaults))
    if unknown:
        raise ValueError(f"unknown {name} keys {unknown}; valid keys are {sorted(defaults)}")
    return {k: _check_pair(f"{name}[{k!r}]", overrides.get(k, v)) for k, v in defaults.items()}


def _sample_launch(n_raw: int, seed: int, ranges: dict, L: float, alpha_range, band,
                   device, hit_height: str = "entry"
                   ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """Launch states of all raw flights in one draw: p0, v0 (n, 3), L (n,), z* (n,).

    All eight uniforms are drawn whatever the options, so a seed gives the same launches with
    or without ``alpha_range`` and for either ``hit_height`` rule.
    """
    gen = torch.Generator(device=device).manual_seed(seed)
    u = torch.rand(n_raw, 8, generator=gen, device=device)  # px py pz vx vy vz alpha z*
    keys = ("px", "py", "pz", "vx", "vy", "vz")
    lo = torch.tensor([ranges[k][0] for k in keys], device=device)
    hi = torch.tensor([ranges[k][1] for k in keys], device=device)
    s = lo + (hi - lo) * u[:, :6]
    a_lo, a_hi = alpha_range if alpha_range is not None else (1.0, 1.0)
    length = L * (a_lo + (a_hi - a_lo) * u[:, 6])
    if hit_height == "uniform":
        z_hit = band[0] + (band[1] - band[0]) * u[:, 7]
    else:
        z_hit = torch.full_like(length, band[1])
    return s[:, :3], s[:, 3:], length, z_hit


def generate(n_raw: int = 2_000_000, seed: int = 0, ranges: dict | None = None,
             L: float = DEFAULT_L, alpha_range: tuple[float, float] | None = None,
             box: dict | None = None, band: tuple[float, float] = PAPER_BAND,
             min_time: float = 0.8, device: str | torch.device = "cpu", progress: bool = True,
             *, hit_height: str = "entry", chunk_size: int | None = None,
             workers: int | None = None) -> TargetDataset:
    """Sample ``n_raw`` launches, integrate, keep the flights intercepted in ``box``.

    Args:
        ranges: overrides of ``PAPER_RANGES`` (keys px py pz vx vy vz; (low, high) m or m/s).
        L: drag length (m); alpha_range: per-flight scaling ``L' = alpha L``, None for none.
        box: overrides of ``PAPER_BOX`` (keys x, y; m); band: hitting heights (m).
        hit_height: "entry" (cross ``band[1]``) or "uniform" (cross ``z* ~ U(band)``).
        min_time: shortest accepted launch-to-interception time (s).
        chunk_size: flights integrated together (cache size on CPU); results do not depend on it.
        workers: CPU threads, each running whole chunks with one torch op-thread (default
            ``torch.get_num_threads()``; 1 on CUDA). Results do not depend on it. On CPU,
            torch's (process-wide) op-thread count is 1 while this runs, then restored.
    Returns:
        the kept flights, in launch-sample order, on ``device``.
    """
    if int(n_raw) != n_raw or n_raw <= 0:
        raise ValueError(f"n_raw must be a positive integer count of flights, got {n_raw!r}")
    if not (float(L) > 0):
        raise ValueError(f"aerodynamic length L must be > 0 m, got {L!r}")
    if not (float(min_time) >= 0):
        raise ValueError(f"min_time must be >= 0 s, got {min_time!r}")
    rng = _merge("ranges", PAPER_RANGES, ranges)
    box_ = _merge("box", PAPER_BOX, box)
    band = _check_pair("band", band)
    if hit_height not in ("entry", "uniform"):
        raise ValueError(f"hit_height must be 'entry' or 'uniform', got {hit_height!r}")
    alpha = None if alpha_range is None else _check_pair("alpha_range", alpha_range, True)
    device = torch.device(device)
    if chunk_size is None:
        chunk_size = _CPU_CHUNK if device.type == "cpu" else 1 << 22
    if workers is None:
        workers = torch.get_num_threads() if device.type == "cpu" else 1
    if chunk_size <= 0 or workers <= 0:
        raise ValueError(f"chunk_size and workers must be > 0, got {chunk_size}, {workers}")
    n_raw = int(n_raw)

    threads = torch.get_num_threads()
    if device.type == "cpu":  # one op-thread per worker: per-op thread barriers stall badly
        torch.set_num_threads(1)  # when other jobs share the cores
    try:
        p0, v0, length, z_hit = _sample_launch(n_raw, seed, rng, float(L), alpha, band, device,
                                               hit_height)

        def chunk_job(a: int, b: int):
            return lambda: _intercept_chunk(p0[a:b], v0[a:b], length[a:b], z_hit[a:b], box_,
                                            float(min_time))

        bounds = [(a, min(a + chunk_size, n_raw)) for a in range(0, n_raw, chunk_size)]
        with tqdm(total=len(bounds), unit="chunk", disable=not progress,
                  desc=f"flights ({n_raw} in {len(bounds)} chunks)") as bar:
            parts = _run([chunk_job(a, b) for a, b in bounds], workers, bar)
        idx = torch.cat([i + a for (a, _), (i, _) in zip(bounds, parts)])
        s = torch.cat([st for _, st in parts], dim=1)
        hit_vel, hit_time = s[3:6].T.contiguous(), s[6].contiguous()
        flight_len = (hit_time.double() / SAMPLE_DT).floor().long() + 1
        n_kept = idx.shape[0]
        flight_pos = torch.empty(n_kept, int(flight_len.max()) if n_kept else 1, 3, device=device)
        launch_pos, launch_vel, length = p0[idx], v0[idx], length[idx]
        cuts = torch.linspace(0, n_kept, workers + 1).long().tolist()

        def sample_job(a: int, b: int):
            return lambda: _sample_block(flight_pos[a:b], launch_pos[a:b], launch_vel[a:b],
                                         length[a:b], flight_len[a:b])

        _run([sample_job(a, b) for a, b in itertools.pairwise(cuts) if b > a], workers)
    finally:
        torch.set_num_threads(threads)
    meta = {
        "format_version": FORMAT_VERSION, "generator_version": GENERATOR_VERSION,
        "seed": int(seed), "ranges": {k: list(v) for k, v in rng.items()},
        "box": {k: list(v) for k, v in box_.items()}, "band": list(band),
        "min_time": float(min_time), "L": float(L),
        "alpha_range": None if alpha is None else list(alpha),
        "raw_count": n_raw, "kept_count": int(idx.shape[0]),
        "sample_dt": SAMPLE_DT, "step_fraction": STEP_FRACTION,
        "hit_height": hit_height,
        "interception": ("first descending crossing of z* = band[1]" if hit_height == "entry"
                         else "first descending crossing of z* ~ U(band)"),
        "date": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "torch_version": str(torch.__version__),
    }
    return TargetDataset(
        hit_pos=s[0:3].T.contiguous(), hit_time=hit_time,
        hit_quat=quat_from_z_axis(-hit_vel), hit_vel=hit_vel,
        launch_pos=launch_pos, launch_vel=launch_vel, L=length,
        flight_pos=flight_pos, flight_len=flight_len, meta=meta,
    )

