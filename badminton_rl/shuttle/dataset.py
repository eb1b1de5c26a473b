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

Fast path (CPU, see docs/shuttle.md): flights are integrated component-wise with RK4 at a
per-flight step ``dt = STEP_FRACTION * min(L/|v|, |v|/g)`` (the drag and gravity time scales),
written into preallocated rows; flights that have crossed, or that can no longer meet the box
(x and y are monotonic, a descending shuttle never climbs again), are dropped from the working
set; the crossing is refined by Newton's method on an RK4 step from the bracketing state. Only
the kept flights are then re-integrated at the 50 Hz sample grid. Only IEEE-exact elementwise
operations touch a flight, so results are bit-identical for any ``chunk_size``.
"""

from __future__ import annotations

import datetime as _dt
import itertools
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from pathlib import Path

import torch
from tqdm import tqdm

from badminton_rl.fileio import torch_save_atomic
from badminton_rl.math3d import quat_from_z_axis
from badminton_rl.shuttle.dynamics import DEFAULT_L, GRAVITY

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
SAMPLE_DT = 0.02  # s, 50 Hz flight samples (the policy rate)
PAPER_RANGES: dict[str, tuple[float, float]] = {
    "px": (5.0, 8.0), "py": (-2.0, 2.0), "pz": (-0.5, 2.5),
    "vx": (-25.0, -13.0), "vy": (-3.0, 3.0), "vz": (9.0, 18.0),
}
PAPER_BOX: dict[str, tuple[float, float]] = {"x": (-0.8, 0.8), "y": (-1.0, 0.2)}
PAPER_BAND = (1.5, 1.6)

STEP_FRACTION = 0.1  # RK4 step as a fraction of the local time scale; 0.1 keeps errors < 0.1 mm
T_MAX = 10.0  # s, flights still airborne above z* after this are dropped
_CPU_CHUNK = 1 << 17
_COMPACT_FRACTION = 0.2  # drop finished flights from the working set when they exceed this share
_NEWTON_MAX_ITERS = 30  # safeguarded Newton; 2-3 iterations for all but grazing crossings
_Z_TOL = 1e-6  # m, |z - z*| at the refined crossing (float32 resolves ~1e-7 m at 1.5 m)
_SAMPLE_GROUP = 8  # 50 Hz samples buffered per write (cache-friendlier (n, T, 3) writes)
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


# ---------------------------------------------------------------------------------------------
# the integrator: component-wise RK4 into preallocated rows


class _RK4:
    """RK4 of many flights on rows ``(px, py, pz, vx, vy, vz, t)``; no allocation per step."""

    def __init__(self, capacity: int, device, dtype: torch.dtype = torch.float32) -> None:
        self.buf = torch.empty(14, capacity, device=device, dtype=dtype)

    @staticmethod
    def _accel(vx, vy, vz, nil, ax, ay, az, tmp) -> None:
        torch.mul(vx, vx, out=tmp).addcmul_(vy, vy).addcmul_(vz, vz).sqrt_().mul_(nil)
        torch.mul(tmp, vx, out=ax)
        torch.mul(tmp, vy, out=ay)
        torch.mul(tmp, vz, out=az).sub_(GRAVITY)

    def step(self, s_in: torch.Tensor, s_out: torch.Tensor, nil: torch.Tensor,
             h: torch.Tensor | float | None = None) -> torch.Tensor:
        """Advance ``s_in`` (7, m) into ``s_out`` (7, m); ``nil = -1/L`` (m,).

        ``h`` is the step (s; per flight or scalar); ``None`` picks the adaptive step.
        Returns the step used (a view, valid until the next call).
        """
        m = s_in.shape[1]
        ax, ay, az, svx, svy, svz, spx, spy, spz, ux, uy, uz, tmp, hh = self.buf[:, :m].unbind(0)
        px, py, pz, vx, vy, vz, t = s_in.unbind(0)
        if h is None:  # dt = c * min(L/|v|, |v|/g), both from the speed of stage 1
            torch.mul(vx, vx, out=tmp).addcmul_(vy, vy).addcmul_(vz, vz).sqrt_()
            torch.mul(tmp, STEP_FRACTION / GRAVITY, out=hh)
            torch.mul(tmp, nil, out=ux).reciprocal_().mul_(-STEP_FRACTION)
            torch.minimum(hh, ux, out=hh)
        elif isinstance(h, torch.Tensor):
            hh.copy_(h)
        else:
            hh.fill_(h)
        self._accel(vx, vy, vz, nil, svx, svy, svz, tmp)  # sv accumulates a1 + 2a2 + 2a3 + a4
        for u, v, a in ((ux, vx, svx), (uy, vy, svy), (uz, vz, svz)):
            torch.addcmul(v, hh, a, value=0.5, out=u)
        self._accel(ux, uy, uz, nil, ax, ay, az, tmp)
        for sv, a, sp, u, v in ((svx, ax, spx, ux, vx), (svy, ay, spy, uy, vy),
                                (svz, az, spz, uz, vz)):
            sv.add_(a, alpha=2.0)
            torch.mul(u, 2.0, out=sp)  # sp accumulates v1 + 2v2 + 2v3 + v4 (dp/dt stages)
            torch.addcmul(v, hh, a, value=0.5, out=u)
        self._accel(ux, uy, uz, nil, ax, ay, az, tmp)
        for sv, a, sp, u, v in ((svx, ax, spx, ux, vx), (svy, ay, spy, uy, vy),
                                (svz, az, spz, uz, vz)):
            sv.add_(a, alpha=2.0)
            sp.add_(u, alpha=2.0)
            torch.addcmul(v, hh, a, out=u)
        self._accel(ux, uy, uz, nil, ax, ay, az, tmp)
        for i, (sv, a, sp, u, v, p) in enumerate(((svx, ax, spx, ux, vx, px),
                                                  (svy, ay, spy, uy, vy, py),
                                                  (svz, az, spz, uz, vz, pz))):
            sv.add_(a)
            sp.add_(u).add_(v)
            torch.addcmul(p, hh, sp, value=1.0 / 6.0, out=s_out[i])
            torch.addcmul(v, hh, sv, value=1.0 / 6.0, out=s_out[3 + i])
        torch.add(t, hh, out=s_out[6])
        return hh


# ---------------------------------------------------------------------------------------------
# interception: integrate until the descending crossing of z*, then refine


def _refine(ev: torch.Tensor, rk: _RK4) -> tuple[torch.Tensor, torch.Tensor]:
    """Exact crossing inside the recorded step.

    ``ev`` rows: 0-6 state at the step start, 7 step h, 8 z and 9 vz at its end, 10 nil, 11 z*.
    Returns (valid (k,) bool, state (7, k) at the crossing).
    """
    s0, h, z1, vz1, nil, zh = ev[:7], ev[7], ev[8], ev[9], ev[10], ev[11]
    z0, vz0 = s0[2], s0[5]
    # A step that ends below z* and started below it climbing holds an apex; the cubic Hermite
    # of z over the step tells whether that apex rose above z* (a grazing crossing).
    lo = torch.zeros_like(h)
    z_lo = z0.clone()
    apex = z0 < zh
    if apex.any():
        d0, d1 = vz0 * h, vz1 * h  # Hermite z(r), r in [0, 1]: z' = d0 + b r + a r^2
        a = 3 * (d0 + d1) + 6 * (z0 - z1)
        b = -6 * (z0 - z1) - 4 * d0 - 2 * d1
        r_lo, r_hi = torch.zeros_like(h), torch.ones_like(h)
        for _ in range(30):  # z'(0) > 0 >= z'(1): bisect for the apex
            r = 0.5 * (r_lo + r_hi)
            up = d0 + r * (b + r * a) > 0
            r_lo, r_hi = torch.where(up, r, r_lo), torch.where(up, r_hi, r)
        z_top = z0 + r * (d0 + r * (b / 2 + r * a / 3))
        lo = torch.where(apex, r * h, lo)
        z_lo = torch.where(apex, z_top, z_lo)
    valid = z_lo >= zh
    # Newton on g(dt) = z(RK4(s0, dt)) - z*, g' = v_z, kept inside the bracket [lo, hi] where
    # g changes sign (bisection when a Newton step leaves it: flat, grazing crossings)
    hi = h.clone()
    dt = lo + (h - lo) * ((z_lo - zh) / (z_lo - z1).clamp_min(1e-12)).clamp(0, 1)
    s1 = torch.empty_like(s0)
    frozen = ~valid  # per flight, so that no flight's result depends on the others in the batch
    for _ in range(_NEWTON_MAX_ITERS):
        rk.step(s0, s1, nil, dt)
        g = s1[2] - zh
        lo, hi = torch.where(g > 0, dt, lo), torch.where(g > 0, hi, dt)
        newton = dt - g / s1[5].clamp(max=-1e-9)
        inside = (newton >= lo) & (newton <= hi)
        converged = g.abs() <= _Z_TOL  # then one more Newton step (never a bisection), and stop
        step = torch.where(inside, newton, torch.where(converged, dt, 0.5 * (lo + hi)))
        dt = torch.where(frozen, dt, step)
        frozen |= converged
        if bool(frozen.all()):
            break
    rk.step(s0, s1, nil, dt)
    return valid, s1


def _intercept_chunk(p0, v0, length, z_hit, box, min_time) -> tuple[torch.Tensor, torch.Tensor]:
    """Kept interceptions of one chunk of flights: (row index (k,), state (7, k))."""
    m, device = p0.shape[0], p0.device
    (xlo, xhi), (ylo, yhi) = box["x"], box["y"]
    rk = _RK4(m, device)
    sa, sb = torch.empty(7, m, device=device), torch.empty(7, m, device=device)
    sa[0:3], sa[3:6], sa[6] = p0.T, v0.T, 0.0
    par = torch.stack((-1.0 / length, z_hit))  # nil = -1/L, z*
    gid = torch.arange(m, device=device)
    # a flight below z* and descending can never reach z* again (v_z never turns upward)
    dead = (sa[2] < par[1]) & (sa[5] <= 0)
    events = []
    while m > 0:
        s0, s1, nil, zh = sa[:, :m], sb[:, :m], par[0, :m], par[1, :m]
        h = rk.step(s0, s1, nil)
        below = (s1[2] < zh) & (s1[5] <= 0)
        ev = below & ~dead & (s1[6] >= min_time)
        if ev.any():  # the step that ends below z* holds the crossing: keep its start state
            k = ev.nonzero().squeeze(1)
            # x and y at the crossing lie between their values at the step's ends
            x0, x1, y0, y1 = s0[0, k], s1[0, k], s0[1, k], s1[1, k]
            k = k[(torch.maximum(x0, x1) >= xlo) & (torch.minimum(x0, x1) <= xhi)
                  & (torch.maximum(y0, y1) >= ylo) & (torch.minimum(y0, y1) <= yhi)]
            events.append((gid[:m][k], torch.cat((s0[:, k], h[k][None], s1[2:3, k],
                                                  s1[5:6, k], par[:, :m][:, k]))))
        # x and y are monotonic: a flight beyond the box and moving away cannot come back
        x, y, vx, vy = s1[0], s1[1], s1[3], s1[4]
        dead |= below | (s1[6] > T_MAX)
        dead |= ((x < xlo) & (vx <= 0)) | ((x > xhi) & (vx >= 0))
        dead |= ((y < ylo) & (vy <= 0)) | ((y > yhi) & (vy >= 0))
        sa, sb = sb, sa
        n_dead = int(dead.sum())
        if n_dead == m:
            break
        if n_dead > _COMPACT_FRACTION * m:  # drop finished flights from the working set
            keep = (~dead).nonzero().squeeze(1)
            m = keep.shape[0]
            sa[:, :m] = sa[:, keep]
            par[:, :m] = par[:, keep]
            gid[:m] = gid[keep]
            dead = torch.zeros(m, dtype=torch.bool, device=device)
    if not events:
        return torch.empty(0, dtype=torch.long, device=device), torch.empty(7, 0, device=device)
    idx = torch.cat([e[0] for e in events])
    valid, s = _refine(torch.cat([e[1] for e in events], dim=1), rk)
    keep = (valid & (s[6] >= min_time) & (s[0] >= xlo) & (s[0] <= xhi)
            & (s[1] >= ylo) & (s[1] <= yhi))
    order = idx[keep].argsort()
    return idx[keep][order], s[:, keep][:, order]


def _sample_block(out, p0, v0, length, flight_len) -> None:
    """Write flights at t = SAMPLE_DT * k into ``out`` (n, T, 3), padded past ``flight_len``."""
    n, n_samples, device = p0.shape[0], out.shape[1], p0.device
    order = flight_len.argsort(descending=True, stable=True)  # the flights still going: a prefix
    counts = torch.bincount(flight_len, minlength=n_samples + 1)
    active = (n - counts.cumsum(0)).tolist()  # active[k]: flights with more than k samples
    rk = _RK4(n, device)
    sa, sb = torch.empty(7, n, device=device), torch.empty(7, n, device=device)
    sa[0:3], sa[3:6], sa[6] = p0[order].T, v0[order].T, 0.0
    nil = -1.0 / length[order]
    samples = torch.empty(n, n_samples, 3, device=device)  # rows in ``order``
    group = torch.empty(_SAMPLE_GROUP, 3, n, device=device)  # a few steps, written together
    for k in range(n_samples):  # sa holds t = k * SAMPLE_DT for the first active[k] flights
        group[k % _SAMPLE_GROUP, :, :active[k]] = sa[0:3, :active[k]]
        if k % _SAMPLE_GROUP == _SAMPLE_GROUP - 1 or k == n_samples - 1:
            k0 = k - k % _SAMPLE_GROUP
            m = active[k0]  # rows past a flight's end get junk here, overwritten by the padding
            samples[:m, k0:k + 1] = group[:k + 1 - k0, :, :m].permute(2, 0, 1)
        if k + 1 < n_samples:
            m = active[k + 1]
            rk.step(sa[:, :m], sb[:, :m], nil[:m], SAMPLE_DT)
            sa, sb = sb, sa
    for k in range(1, n_samples):  # rows active[k]:active[k - 1] hold flights of k samples
        if active[k] < active[k - 1]:
            samples[active[k]:active[k - 1], k:] = samples[active[k]:active[k - 1], k - 1:k]
    torch.index_select(samples, 0, order.argsort(), out=out)


def _run(jobs, workers: int, bar=None) -> list:
    """Run the callables ``jobs`` (in order) on ``workers`` threads; torch frees the GIL."""
    if workers <= 1:
        results = []
        for job in jobs:
            results.append(job())
            if bar is not None:
                bar.update(1)
        return results
    with ThreadPoolExecutor(workers) as pool:
        futures = [pool.submit(job) for job in jobs]
        results = []
        for f in futures:
            results.append(f.result())
            if bar is not None:
                bar.update(1)
        return results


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

