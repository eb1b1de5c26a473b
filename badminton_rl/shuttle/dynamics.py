"""Shuttlecock flight: the paper's quadratic-drag model, batched in torch.

    m dv/dt = m g - m |v| v / L        (so  a = g - |v| v / L, mass cancels)

``g = (0, 0, -9.81)`` m/s^2 (world z up), ``L`` the aerodynamic characteristic length in m
(``L = 2 m / (rho S C_D)``, 3.4 m for the paper's shuttle). Terminal speed is ``sqrt(g L)``.
Integrated with classic fixed-step RK4. ``L`` may be a Python float or a tensor with one value
per flight (aerodynamic randomisation); it broadcasts over the leading dimensions of ``vel``.
"""

from __future__ import annotations

import torch

GRAVITY = 9.81
DEFAULT_L = 3.4

__all__ = ["DEFAULT_L", "GRAVITY", "acceleration", "check_length", "rk4_step", "rollout"]


def check_length(L: float | torch.Tensor) -> None:
    """Fail fast on a non-positive characteristic length."""
    bad = (L <= 0).any().item() if isinstance(L, torch.Tensor) else L <= 0
    if bad:
        raise ValueError(f"aerodynamic length L must be > 0 m, got {L!r}")


def _as_length(L: float | torch.Tensor, like: torch.Tensor) -> torch.Tensor | float:
    if isinstance(L, torch.Tensor):
        L = L.to(dtype=like.dtype, device=like.device)
        return L.reshape(L.shape + (1,) * (like.dim() - L.dim())) if L.dim() else L
    return float(L)


def acceleration(vel: torch.Tensor, L: float | torch.Tensor = DEFAULT_L) -> torch.Tensor:
    """Acceleration ``(..., 3)`` in m/s^2 of a shuttle moving with velocity ``vel`` (m/s)."""
    L = _as_length(L, vel[..., 0])
    speed = vel.norm(dim=-1, keepdim=True)
    acc = -speed * vel / (L.unsqueeze(-1) if isinstance(L, torch.Tensor) and L.dim() else L)
    acc[..., 2] -= GRAVITY
    return acc


def rk4_step(pos: torch.Tensor, vel: torch.Tensor, dt: float | torch.Tensor,
             L: float | torch.Tensor = DEFAULT_L) -> tuple[torch.Tensor, torch.Tensor]:
    """One RK4 step of the state (pos, vel); ``dt`` may be a scalar or ``(...,)`` per flight."""
    if isinstance(dt, torch.Tensor) and dt.dim():
        dt = dt.unsqueeze(-1)
    k1v = acceleration(vel, L)
    k1p = vel
    v2 = vel + 0.5 * dt * k1v
    k2v = acceleration(v2, L)
    v3 = vel + 0.5 * dt * k2v
    k3v = acceleration(v3, L)
    v4 = vel + dt * k3v
    k4v = acceleration(v4, L)
    new_vel = vel + dt / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v)
    new_pos = pos + dt / 6.0 * (k1p + 2 * v2 + 2 * v3 + v4)
    return new_pos, new_vel


def rollout(pos0: torch.Tensor, vel0: torch.Tensor, dt: float, n_steps: int,
            L: float | torch.Tensor = DEFAULT_L) -> tuple[torch.Tensor, torch.Tensor]:
    """Integrate ``n`` flights for ``n_steps`` fixed steps.

    Args:
        pos0, vel0: ``(n, 3)`` initial position (m) and velocity (m/s), world frame.
        dt: step in s (> 0). n_steps: number of steps (>= 0).
        L: scalar or ``(n,)`` characteristic length in m.
    Returns:
        positions and velocities, each ``(n, n_steps + 1, 3)``; index 0 is the initial state.
    """
    if dt <= 0:
        raise ValueError(f"dt must be > 0 s, got {dt}")
    if n_steps < 0:
        raise ValueError(f"n_steps must be >= 0, got {n_steps}")
    check_length(L)
    pos = torch.empty(pos0.shape[0], n_steps + 1, 3, dtype=pos0.dtype, device=pos0.device)
    vel = torch.empty_like(pos)
    pos[:, 0], vel[:, 0] = pos0, vel0
    p, v = pos0, vel0
    for k in range(n_steps):
        p, v = rk4_step(p, v, dt, L)
        pos[:, k + 1], vel[:, k + 1] = p, v
    return pos, vel
