"""Racket-shuttle impact and the flight after it: where a plane is crossed, where it lands.

Impact (the paper's elastic model, from its "outgoing shuttle speed" metric), ``n`` the unit
racket-face normal:

    v_out = v_in - (1 + e) ((v_in - v_racket) . n) n

In the racket's frame the normal part of the relative velocity reverses and is scaled by the
restitution ``e``; the tangential part is kept (frictionless face, no spin). ``e = 1`` is the
paper's elastic model ``v_out = v_in - 2 (v_in . n) n + 2 (v_racket . n) n``; ``e = 0`` leaves
the shuttle moving with the racket along ``n``.

Crossings use the drag model of :mod:`badminton_rl.shuttle.dynamics`: fixed RK4 steps until a
step crosses the plane, then Newton's method on an RK4 step from the state before the crossing
(so the crossing is as accurate as RK4 itself, not as the step grid).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from badminton_rl.shuttle.dynamics import DEFAULT_L, check_length, rk4_step

__all__ = ["Crossing", "outgoing_velocity", "plane_crossing", "predict_landing"]


def outgoing_velocity(v_in: torch.Tensor, v_racket: torch.Tensor, normal: torch.Tensor,
                      restitution: float | torch.Tensor = 1.0) -> torch.Tensor:
    """Shuttle velocity (m/s, world, ``(..., 3)``) just after the racket impact.

    Args:
        v_in: incoming shuttle velocity (..., 3); v_racket: racket-face velocity (..., 3).
        normal: racket-face normal (..., 3), any length (normalised here), either sign.
        restitution: ``e`` in [0, 1], scalar or (...,).
    """
    e = torch.as_tensor(restitution, dtype=v_in.dtype, device=v_in.device)
    if ((e < 0) | (e > 1)).any():
        raise ValueError(f"restitution must lie in [0, 1], got {restitution!r}")
    n = normal / normal.norm(dim=-1, keepdim=True)
    rel_n = ((v_in - v_racket) * n).sum(-1, keepdim=True)
    return v_in - (1.0 + e.unsqueeze(-1) if e.dim() else 1.0 + e) * rel_n * n


@dataclass
class Crossing:
    """First crossing of a plane per flight; ``found`` False where none happened by ``t_max``
    (then ``pos``, ``vel`` hold the last state and ``time`` is NaN)."""

    pos: torch.Tensor  # (n, 3) m, world
    vel: torch.Tensor  # (n, 3) m/s
    time: torch.Tensor  # (n,) s from the given state
    found: torch.Tensor  # (n,) bool


def plane_crossing(pos: torch.Tensor, vel: torch.Tensor, axis: int, level: float,
                   direction: float | torch.Tensor = -1.0, L: float | torch.Tensor = DEFAULT_L,
                   dt: float = 0.01, t_max: float = 10.0) -> Crossing:
    """First time ``pos[:, axis]`` passes ``level`` moving in ``direction`` (+1 up, -1 down).

    ``direction`` may be one sign per flight. A flight past the plane and still moving along
    ``direction`` can never cross it that way (x and y are monotonic, and a descending shuttle
    never rises), so the integration stops early once only such flights are left.
    """
    if dt <= 0 or t_max <= 0:
        raise ValueError(f"dt and t_max must be > 0 s, got dt={dt}, t_max={t_max}")
    check_length(L)
    n = pos.shape[0]
    sgn = torch.as_tensor(direction, dtype=pos.dtype, device=pos.device).expand(n)
    t_hit = torch.full((n,), float("nan"), dtype=pos.dtype, device=pos.device)
    p_hit, v_hit = pos.clone(), vel.clone()
    found = torch.zeros(n, dtype=torch.bool, device=pos.device)
    # "before" the plane: on the side the flight must leave from
    before = (pos[:, axis] - level) * sgn < 0
    p, v = pos, vel
    for k in range(math.ceil(t_max / dt)):
        p1, v1 = rk4_step(p, v, dt, L)
        past = (p1[:, axis] - level) * sgn >= 0
        new = before & past & ~found
        if new.any():
            i = new.nonzero().squeeze(1)
            Li = L[i] if isinstance(L, torch.Tensor) and L.dim() else L
            h = dt * ((level - p[i, axis]) / (p1[i, axis] - p[i, axis])).clamp(0, 1)
            for _ in range(3):  # Newton on the step length; d coord / dh = its velocity
                pn, vn = rk4_step(p[i], v[i], h, Li)
                rate = vn[:, axis]
                rate = torch.where(rate.abs() < 1e-6, 1e-6 * sgn[i], rate)
                h = (h - (pn[:, axis] - level) / rate).clamp(0, dt)
            pn, vn = rk4_step(p[i], v[i], h, Li)
            p_hit[i], v_hit[i], t_hit[i] = pn, vn, k * dt + h
            found |= new
        before = ~past
        p, v = p1, v1
        hopeless = ~before & (v[:, axis] * sgn >= 0)
        if (found | hopeless).all():
            break
    miss = ~found
    p_hit[miss], v_hit[miss] = p[miss], v[miss]
    return Crossing(pos=p_hit, vel=v_hit, time=t_hit, found=found)


def predict_landing(pos: torch.Tensor, vel: torch.Tensor, L: float | torch.Tensor = DEFAULT_L,
                    floor_z: float = 0.0, dt: float = 0.01, t_max: float = 10.0) -> Crossing:
    """Where and when flights from ``pos``, ``vel`` ((n, 3), world) first come down to the floor.

    The returned shuttle is integrated with the drag model (no net, no collisions) until its
    height falls through ``floor_z``.
    """
    return plane_crossing(pos, vel, axis=2, level=floor_z, direction=-1.0, L=L, dt=dt,
                          t_max=t_max)
