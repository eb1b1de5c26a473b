"""Batched shuttle-flight integration for the target dataset (CPU or CUDA torch).

Component-wise RK4 of many flights into preallocated rows (:class:`_RK4`), the interception
search with its Newton refinement (:func:`_intercept_chunk`, :func:`_refine`), the 50 Hz
re-integration of the kept flights (:func:`_sample_block`) and a small thread runner
(:func:`_run`). Sampling, filtering options and the file format live in
:mod:`badminton_rl.shuttle.dataset`; the algorithm is described there and in docs/shuttle.md.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import torch

from badminton_rl.shuttle import dynamics  # g read at call time: tests patch dynamics.GRAVITY

SAMPLE_DT = 0.02  # s, 50 Hz flight samples (the policy rate)
STEP_FRACTION = 0.1  # RK4 step as a fraction of the local time scale; 0.1 keeps errors < 0.1 mm
T_MAX = 10.0  # s, flights still airborne above z* after this are dropped
_COMPACT_FRACTION = 0.2  # drop finished flights from the working set when they exceed this share
_NEWTON_MAX_ITERS = 30  # safeguarded Newton; 2-3 iterations for all but grazing crossings
_Z_TOL = 1e-6  # m, |z - z*| at the refined crossing (float32 resolves ~1e-7 m at 1.5 m)
_SAMPLE_GROUP = 8  # 50 Hz samples buffered per write (cache-friendlier (n, T, 3) writes)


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
        torch.mul(tmp, vz, out=az).sub_(dynamics.GRAVITY)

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
            torch.mul(tmp, STEP_FRACTION / dynamics.GRAVITY, out=hh)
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
