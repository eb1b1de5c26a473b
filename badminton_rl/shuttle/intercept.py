"""Fast search for where a predicted shuttle flight descends into the interception band.

Shared by the single-flight EKF (:mod:`badminton_rl.shuttle.ekf`, scalar Python: no numpy or
torch call in the loop, so one search costs tens of microseconds) and the batched EKF
(:mod:`badminton_rl.shuttle.ekf_batch`, the same algorithm vectorised over flights in torch).

Model: the drag law of :mod:`badminton_rl.shuttle.dynamics`, written with the inverse length
``k = 1 / L`` (1/m) so that the EKF can estimate it:  ``a = g - k |v| v``, g = 9.81 m/s^2 down z.

Algorithm (same decisions in both versions):

1. **Adaptive RK4 steps.** The step is ``h = step_scale / (k |v|)`` (``k |v|`` is the drag rate,
   1/s: the time scale on which velocity changes), capped by ``max_step`` and by the remaining
   horizon. With ``step_scale = 0.25`` that is 10..60 ms far from the band, so a whole flight
   takes 10-20 steps instead of hundreds at a fixed 2 ms step.
2. **Bracket.** The first step that starts above ``z_cross`` and ends at or below it holds the
   crossing (z has a single maximum: dvz/dt < 0 until terminal speed, so the descending crossing
   is unique). A state at or below ``z_cross`` that is descending means no crossing lies ahead
   (``NO_CROSSING``). A step that starts below ``z_cross``, passes the apex and ends below is
   retried with half the step (down to ``min_step``) so an apex just above the band is not
   stepped over.
3. **Refine.** The crossing time inside the bracket is found by Newton on the RK4 map itself,
   ``g(tau) = z(RK4(s0, tau)) - z_cross``, ``g' = vz``, started from the root of the cubic
   Hermite through both ends of the step (error ~h^4) and safeguarded by bisection; 1-2
   iterations reach 1e-9 s. The hit state is ``RK4(s0, tau)``.

Times are relative to the given state (s); positions m, velocities m/s, world frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import torch

from badminton_rl.math3d import quat_from_z_axis
from badminton_rl.shuttle.dynamics import GRAVITY

__all__ = [
    "InterceptStatus",
    "SearchParams",
    "find_intercept",
    "find_intercept_batch",
    "quat_from_z_axis_scalar",
    "rk4_scalar",
]


class InterceptStatus(IntEnum):
    """Outcome of an intercept prediction (``OK`` is the only valid one)."""

    OK = 0
    NOT_ACTIVE = 1  # the filter has not seen enough flight yet (set by the EKF, not the search)
    NO_CROSSING = 2  # the flight will not descend through z_cross (apex below, or already past)
    HORIZON = 3  # no crossing within max_horizon
    BAD_STATE = 4  # non-finite state or negative k


@dataclass(frozen=True)
class SearchParams:
    """Settings of the intercept search (see the module docstring)."""

    z_cross: float = 1.6  # m, crossing level (top of the interception band), crossed descending
    step_scale: float = 0.3  # step = step_scale / (k |v|), dimensionless
    max_step: float = 0.08  # s
    min_step: float = 1e-3  # s, smallest retry step near an apex
    max_horizon: float = 3.0  # s
    newton_iters: int = 3  # refinement iterations (the scalar version stops at time_tol)
    time_tol: float = 1e-9  # s, Newton step below which the scalar refinement stops
    max_iters: int = 200  # safety bound on the number of steps


def rk4_scalar(px: float, py: float, pz: float, vx: float, vy: float, vz: float,
               h: float, k: float) -> tuple[float, float, float, float, float, float]:
    """One RK4 step of ``a = g - k |v| v``; the same stages as ``dynamics.rk4_step``."""
    s = math.sqrt(vx * vx + vy * vy + vz * vz)
    a1x, a1y, a1z = -k * s * vx, -k * s * vy, -k * s * vz - GRAVITY
    hh = 0.5 * h
    v2x, v2y, v2z = vx + hh * a1x, vy + hh * a1y, vz + hh * a1z
    s = math.sqrt(v2x * v2x + v2y * v2y + v2z * v2z)
    a2x, a2y, a2z = -k * s * v2x, -k * s * v2y, -k * s * v2z - GRAVITY
    v3x, v3y, v3z = vx + hh * a2x, vy + hh * a2y, vz + hh * a2z
    s = math.sqrt(v3x * v3x + v3y * v3y + v3z * v3z)
    a3x, a3y, a3z = -k * s * v3x, -k * s * v3y, -k * s * v3z - GRAVITY
    v4x, v4y, v4z = vx + h * a3x, vy + h * a3y, vz + h * a3z
    s = math.sqrt(v4x * v4x + v4y * v4y + v4z * v4z)
    a4x, a4y, a4z = -k * s * v4x, -k * s * v4y, -k * s * v4z - GRAVITY
    h6 = h / 6.0
    return (
        px + h6 * (vx + 2.0 * v2x + 2.0 * v3x + v4x),
        py + h6 * (vy + 2.0 * v2y + 2.0 * v3y + v4y),
        pz + h6 * (vz + 2.0 * v2z + 2.0 * v3z + v4z),
        vx + h6 * (a1x + 2.0 * a2x + 2.0 * a3x + a4x),
        vy + h6 * (a1y + 2.0 * a2y + 2.0 * a3y + a4y),
        vz + h6 * (a1z + 2.0 * a2z + 2.0 * a3z + a4z),
    )


def find_intercept(pos: tuple[float, float, float], vel: tuple[float, float, float], k: float,
                   prm: SearchParams) -> tuple[InterceptStatus, float, tuple, tuple]:
    """Scalar search for one flight.

    Args:
        pos, vel: current position (m) and velocity (m/s), world frame, as 3 floats each.
        k: inverse aerodynamic length 1/L (1/m), >= 0.
    Returns:
        ``(status, tau, pos_hit, vel_hit)``: tau in s from now; pos/vel as 3-tuples (NaN when
        status is not OK).
    """
    nan3 = (math.nan, math.nan, math.nan)
    s = (*pos, *vel)
    if not all(math.isfinite(c) for c in s) or not math.isfinite(k) or k < 0.0:
        return InterceptStatus.BAD_STATE, math.nan, nan3, nan3
    zc = prm.z_cross
    t = 0.0
    h_cap = prm.max_step
    for _ in range(prm.max_iters):
        pz, vx, vy, vz = s[2:]
        if pz <= zc and vz <= 0.0:
            return InterceptStatus.NO_CROSSING, math.nan, nan3, nan3
        rate = k * math.sqrt(vx * vx + vy * vy + vz * vz)
        h = min(h_cap, prm.step_scale / rate if rate > 0.0 else h_cap, prm.max_horizon - t)
        if h <= 0.0:
            break
        s1 = rk4_scalar(*s, h, k)
        if s1[2] <= zc:
            if pz > zc:
                tau, hit = _refine_scalar(s, s1, h, k, prm)
                # z is z_cross by definition (the RK4 state misses it by < 1e-8 m)
                return InterceptStatus.OK, t + tau, (hit[0], hit[1], zc), hit[3:]
            if s1[5] < 0.0 and h > prm.min_step:  # stepped over an apex below z_cross: retry
                h_cap = 0.5 * h
                continue
        s = s1
        t += h
        h_cap = min(prm.max_step, 2.0 * h)
    return InterceptStatus.HORIZON, math.nan, nan3, nan3


def _hermite_root(z0: float, dz0: float, z1: float, dz1: float, h: float, zc: float) -> float:
    """Root in [0, h] of the cubic Hermite z(t) through (0, z0, dz0), (h, z1, dz1): the
    starting guess of the refinement (error ~h^4, so 1-2 Newton steps on RK4 finish the job)."""
    u = (z0 - zc) / (z0 - z1)
    a, b = h * dz0, h * dz1
    for _ in range(3):
        u2 = u * u
        f = ((2 * u2 * u - 3 * u2 + 1) * z0 + (u2 * u - 2 * u2 + u) * a
             + (-2 * u2 * u + 3 * u2) * z1 + (u2 * u - u2) * b - zc)
        df = (6 * u2 - 6 * u) * (z0 - z1) + (3 * u2 - 4 * u + 1) * a + (3 * u2 - 2 * u) * b
        if df >= 0.0:
            break
        u = min(max(u - f / df, 0.0), 1.0)
    return u * h


def _refine_scalar(s0: tuple, s1: tuple, h: float, k: float, prm: SearchParams) -> tuple:
    """Crossing time tau in (0, h] of z = z_cross from state s0 (z(0) > z_cross >= z(h))."""
    zc = prm.z_cross
    lo, hi = 0.0, h
    tau = _hermite_root(s0[2], s0[5], s1[2], s1[5], h, zc)
    for _ in range(prm.newton_iters):
        s = rk4_scalar(*s0, tau, k)
        g = s[2] - zc
        if g > 0.0:
            lo = tau
        else:
            hi = tau
        nxt = tau - g / s[5] if s[5] < 0.0 else -1.0
        if not lo <= nxt <= hi:  # inclusive: a converged tau must stay put
            nxt = 0.5 * (lo + hi)
        if abs(nxt - tau) < prm.time_tol:
            return tau, s
        tau = nxt
    return tau, rk4_scalar(*s0, tau, k)


def quat_from_z_axis_scalar(zx: float, zy: float, zz: float) -> tuple[float, float, float, float]:
    """Scalar twin of :func:`badminton_rl.math3d.quat_from_z_axis` (default ``up = +y``).

    The same construction and branch choice, in plain floats (a torch call costs ~0.2 ms,
    a fifth of the latency budget). ``tests/test_ekf.py`` checks it equals math3d's.
    """
    n = math.sqrt(zx * zx + zy * zy + zz * zz)
    zx, zy, zz = zx / n, zy / n, zz / n
    rx, ry, rz = 0.0, 1.0, 0.0
    # |z x up| < 1e-6: z parallel to up, use world +x
    if math.sqrt(zz * zz + zx * zx) < 1e-6:
        rx, ry, rz = 1.0, 0.0, 0.0
    xx, xy, xz = ry * zz - rz * zy, rz * zx - rx * zz, rx * zy - ry * zx  # x = ref x z
    n = math.sqrt(xx * xx + xy * xy + xz * xz)
    xx, xy, xz = xx / n, xy / n, xz / n
    yx, yy, yz = zy * xz - zz * xy, zz * xx - zx * xz, zx * xy - zy * xx  # y = z x x
    # rotation matrix m with columns (x, y, z); same branch-free selection as matrix_to_quat
    m00, m01, m02 = xx, yx, zx
    m10, m11, m12 = xy, yy, zy
    m20, m21, m22 = xz, yz, zz
    cand = (1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22)
    i = max(range(4), key=cand.__getitem__)
    r = math.sqrt(max(cand[i], 1e-12))
    s = 0.5 / r
    if i == 0:
        q = (0.5 * r, (m21 - m12) * s, (m02 - m20) * s, (m10 - m01) * s)
    elif i == 1:
        q = ((m21 - m12) * s, 0.5 * r, (m01 + m10) * s, (m02 + m20) * s)
    elif i == 2:
        q = ((m02 - m20) * s, (m01 + m10) * s, 0.5 * r, (m12 + m21) * s)
    else:
        q = ((m10 - m01) * s, (m02 + m20) * s, (m12 + m21) * s, 0.5 * r)
    sign = -1.0 if q[0] < 0 else 1.0
    n = math.sqrt(sum(c * c for c in q))
    return tuple(sign * c / n for c in q)


# --------------------------------------------------------------------------- batched (torch)


def _rk4_batch(p: torch.Tensor, v: torch.Tensor, h: torch.Tensor,
               k: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """:func:`rk4_scalar` over ``(B, 3)`` states; ``h``, ``k`` are ``(B,)``."""
    hc, kc = h.unsqueeze(-1), k.unsqueeze(-1)
    g = torch.zeros_like(v)
    g[:, 2] = GRAVITY

    def acc(u: torch.Tensor) -> torch.Tensor:
        return -kc * u.square().sum(-1, keepdim=True).sqrt() * u - g

    a1 = acc(v)
    v2 = v + 0.5 * hc * a1
    a2 = acc(v2)
    v3 = v + 0.5 * hc * a2
    a3 = acc(v3)
    v4 = v + hc * a3
    a4 = acc(v4)
    h6 = hc / 6.0
    return p + h6 * (v + 2.0 * v2 + 2.0 * v3 + v4), v + h6 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)


@dataclass
class BatchIntercept:
    """Result of :func:`find_intercept_batch`; NaN where ``status != OK``."""

    status: torch.Tensor  # (B,) long, InterceptStatus values
    tau: torch.Tensor  # (B,) s from the given state
    pos_w: torch.Tensor  # (B, 3) m
    vel_w: torch.Tensor  # (B, 3) m/s
    quat_w: torch.Tensor  # (B, 4) (w, x, y, z), local z = -vel/|vel|


def find_intercept_batch(pos: torch.Tensor, vel: torch.Tensor, k: torch.Tensor,
                         prm: SearchParams) -> BatchIntercept:
    """:func:`find_intercept` for ``B`` flights at once (``pos``, ``vel`` ``(B, 3)``, ``k`` ``(B,)``).

    Loops over steps (not flights) until every flight is decided; one host sync per step.
    """
    B = pos.shape[0]
    p, v, k = pos.clone(), vel.clone(), k.clone()
    status = torch.full((B,), int(InterceptStatus.HORIZON), dtype=torch.long, device=pos.device)
    bad = ~(torch.isfinite(p).all(-1) & torch.isfinite(v).all(-1) & torch.isfinite(k) & (k >= 0))
    status[bad] = InterceptStatus.BAD_STATE
    p[bad], v[bad], k[bad] = 0.0, 0.0, 0.0
    run = ~bad
    t = torch.zeros(B, dtype=pos.dtype, device=pos.device)
    h_cap = torch.full_like(t, prm.max_step)
    zc = prm.z_cross
    # bracket: state at the start of the crossing step, its end z and length
    s0p, s0v, hb = p.clone(), v.clone(), torch.ones_like(t)
    z1, vz1 = torch.zeros_like(t), torch.zeros_like(t)
    found = torch.zeros(B, dtype=torch.bool, device=pos.device)
    for _ in range(prm.max_iters):
        below = run & (p[:, 2] <= zc) & (v[:, 2] <= 0.0)
        status[below] = InterceptStatus.NO_CROSSING
        run = run & ~below
        rate = k * v.square().sum(-1).sqrt()
        h = torch.minimum(h_cap, prm.max_horizon - t)
        h = torch.where(rate > 0, torch.minimum(h, prm.step_scale / rate.clamp_min(1e-300)), h)
        run = run & (h > 0.0)
        if not bool(run.any()):
            break
        h = torch.where(run, h, torch.zeros_like(h))
        p1, v1 = _rk4_batch(p, v, h, k)
        end_below = run & (p1[:, 2] <= zc)
        cross = end_below & (p[:, 2] > zc)
        retry = end_below & ~cross & (v1[:, 2] < 0.0) & (h > prm.min_step)
        s0p[cross], s0v[cross], hb[cross] = p[cross], v[cross], h[cross]
        z1[cross], vz1[cross] = p1[cross, 2], v1[cross, 2]
        found |= cross
        status[cross] = InterceptStatus.OK
        run = run & ~cross
        adv = (run & ~retry).unsqueeze(-1)
        p, v = torch.where(adv, p1, p), torch.where(adv, v1, v)
        t = torch.where(adv[:, 0], t + h, t)
        h_cap = torch.where(retry, 0.5 * h, torch.where(adv[:, 0], (2.0 * h).clamp_max(
            prm.max_step), h_cap))
    return _refine_batch(status, found, t, s0p, s0v, z1, vz1, hb, k, prm)


def _refine_batch(status: torch.Tensor, found: torch.Tensor, t: torch.Tensor, p0: torch.Tensor,
                  v0: torch.Tensor, z1: torch.Tensor, vz1: torch.Tensor, h: torch.Tensor,
                  k: torch.Tensor, prm: SearchParams) -> BatchIntercept:
    """:func:`_refine_scalar` for the flights with a bracket (fixed number of iterations)."""
    zc = prm.z_cross
    h = torch.where(found, h, torch.ones_like(h))
    z0 = torch.where(found, p0[:, 2], torch.full_like(h, zc + 1.0))
    z1 = torch.where(found, z1, torch.full_like(h, zc - 1.0))
    dz0 = torch.where(found, v0[:, 2], -torch.ones_like(h))
    dz1 = torch.where(found, vz1, -torch.ones_like(h))
    # _hermite_root, vectorised
    u = (z0 - zc) / (z0 - z1)
    a, b = h * dz0, h * dz1
    going = torch.ones_like(found)
    for _ in range(3):
        u2 = u * u
        f = ((2 * u2 * u - 3 * u2 + 1) * z0 + (u2 * u - 2 * u2 + u) * a
             + (-2 * u2 * u + 3 * u2) * z1 + (u2 * u - u2) * b - zc)
        df = (6 * u2 - 6 * u) * (z0 - z1) + (3 * u2 - 4 * u + 1) * a + (3 * u2 - 2 * u) * b
        going = going & (df < 0)
        step = f / torch.where(going, df, -torch.ones_like(df))
        u = torch.where(going, (u - step).clamp(0.0, 1.0), u)
    tau = u * h
    lo, hi = torch.zeros_like(h), h.clone()
    for _ in range(prm.newton_iters):
        p, v = _rk4_batch(p0, v0, tau, k)
        g = p[:, 2] - zc
        lo = torch.where(g > 0, tau, lo)
        hi = torch.where(g > 0, hi, tau)
        vz = v[:, 2]
        nxt = torch.where(vz < 0, tau - g / torch.where(vz < 0, vz, -torch.ones_like(vz)),
                          -torch.ones_like(tau))
        ok = (nxt >= lo) & (nxt <= hi)
        tau = torch.where(ok, nxt, 0.5 * (lo + hi))
    p, v = _rk4_batch(p0, v0, tau, k)
    nan = torch.full_like(p, torch.nan)
    p = torch.cat((p[:, :2], torch.full_like(p[:, 2:], zc)), -1)  # z = z_cross by definition
    pos_w = torch.where(found.unsqueeze(-1), p, nan)
    vel_w = torch.where(found.unsqueeze(-1), v, nan)
    quat = quat_from_z_axis(-torch.where(found.unsqueeze(-1), v, torch.ones_like(v)))
    quat_w = torch.where(found.unsqueeze(-1), quat, torch.full_like(quat, torch.nan))
    tau_abs = torch.where(found, t + tau, torch.full_like(tau, torch.nan))
    return BatchIntercept(status=status, tau=tau_abs, pos_w=pos_w, vel_w=vel_w, quat_w=quat_w)
