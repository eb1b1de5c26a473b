"""Small batched rotation helpers shared by every layer.

Quaternions are in MuJoCo order ``(w, x, y, z)``, shape ``(..., 4)``; vectors ``(..., 3)``.
All functions are pure, broadcast over leading dimensions and work on CPU and CUDA.
"""

from __future__ import annotations

import torch

__all__ = [
    "angle_between",
    "matrix_to_quat",
    "quat_apply",
    "quat_apply_inverse",
    "quat_axis",
    "quat_conj",
    "quat_from_yaw",
    "quat_from_z_axis",
    "quat_mul",
    "quat_to_matrix",
    "to_yaw_frame",
    "yaw_from_quat",
]


def quat_mul(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Hamilton product ``a * b`` of (w, x, y, z) quaternions."""
    aw, ax, ay, az = a.unbind(-1)
    bw, bx, by, bz = b.unbind(-1)
    return torch.stack(
        (
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ),
        dim=-1,
    )


def quat_conj(q: torch.Tensor) -> torch.Tensor:
    """Conjugate (the inverse of a unit quaternion)."""
    return torch.cat((q[..., :1], -q[..., 1:]), dim=-1)


def quat_apply(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """Rotate vector ``v`` by unit quaternion ``q`` (body -> world for a body pose)."""
    w = q[..., :1]
    u = q[..., 1:]
    t = 2.0 * torch.linalg.cross(u, v, dim=-1)
    return v + w * t + torch.linalg.cross(u, t, dim=-1)


def quat_apply_inverse(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """Rotate ``v`` by the inverse of ``q`` (world -> body for a body pose)."""
    return quat_apply(quat_conj(q), v)


def quat_axis(q: torch.Tensor, axis: int) -> torch.Tensor:
    """World-frame direction of the body's local axis ``axis`` (0=x, 1=y, 2=z).

    Only that column of the rotation matrix is computed (the hot path calls this every step).
    """
    w, x, y, z = q.unbind(-1)
    if axis == 0:
        cols = (1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y))
    elif axis == 1:
        cols = (2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x))
    elif axis == 2:
        cols = (2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y))
    else:
        raise ValueError(f"axis must be 0, 1 or 2, got {axis}")
    return torch.stack(cols, dim=-1)


def quat_to_matrix(q: torch.Tensor) -> torch.Tensor:
    """Rotation matrix ``(..., 3, 3)`` of a unit quaternion; columns are the body axes."""
    w, x, y, z = q.unbind(-1)
    return torch.stack(
        (
            1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
        ),
        dim=-1,
    ).reshape(q.shape[:-1] + (3, 3))


def matrix_to_quat(m: torch.Tensor) -> torch.Tensor:
    """Unit quaternion (w >= 0) of a rotation matrix ``(..., 3, 3)``; branch-free and batched."""
    m00, m11, m22 = m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]
    cand = torch.stack(
        (
            1 + m00 + m11 + m22,
            1 + m00 - m11 - m22,
            1 - m00 + m11 - m22,
            1 - m00 - m11 + m22,
        ),
        dim=-1,
    )
    k = cand.argmax(dim=-1, keepdim=True)
    r = torch.sqrt(cand.gather(-1, k).clamp_min(1e-12)).squeeze(-1)  # = 4 * |component k| / 2
    s = 0.5 / r
    # rows: quaternion computed from the k-th largest diagonal combination
    q0 = torch.stack((0.5 * r, (m[..., 2, 1] - m[..., 1, 2]) * s,
                      (m[..., 0, 2] - m[..., 2, 0]) * s, (m[..., 1, 0] - m[..., 0, 1]) * s), -1)
    q1 = torch.stack(((m[..., 2, 1] - m[..., 1, 2]) * s, 0.5 * r,
                      (m[..., 0, 1] + m[..., 1, 0]) * s, (m[..., 0, 2] + m[..., 2, 0]) * s), -1)
    q2 = torch.stack(((m[..., 0, 2] - m[..., 2, 0]) * s, (m[..., 0, 1] + m[..., 1, 0]) * s,
                      0.5 * r, (m[..., 1, 2] + m[..., 2, 1]) * s), -1)
    q3 = torch.stack(((m[..., 1, 0] - m[..., 0, 1]) * s, (m[..., 0, 2] + m[..., 2, 0]) * s,
                      (m[..., 1, 2] + m[..., 2, 1]) * s, 0.5 * r), -1)
    q = torch.stack((q0, q1, q2, q3), dim=-2)
    q = q.gather(-2, k.unsqueeze(-1).expand(q.shape[:-2] + (1, 4))).squeeze(-2)
    q = q * torch.where(q[..., :1] < 0, -1.0, 1.0)
    return q / q.norm(dim=-1, keepdim=True)


def quat_from_z_axis(z: torch.Tensor, up: tuple[float, float, float] = (0.0, 1.0, 0.0)) -> torch.Tensor:
    """A unit quaternion whose local z-axis is ``z`` (normalised here).

    The remaining freedom (rotation about z) is fixed by making the local y-axis as close as
    possible to ``up`` (default world +y, the racket's swing plane convention); where ``z`` is
    parallel to ``up``, world +x is used instead.
    """
    z = z / z.norm(dim=-1, keepdim=True)
    ref = torch.tensor(up, dtype=z.dtype, device=z.device).expand_as(z)
    alt = torch.tensor((1.0, 0.0, 0.0), dtype=z.dtype, device=z.device).expand_as(z)
    par = (torch.linalg.cross(z, ref, dim=-1).norm(dim=-1, keepdim=True) < 1e-6)
    ref = torch.where(par, alt, ref)
    x = torch.linalg.cross(ref, z, dim=-1)
    x = x / x.norm(dim=-1, keepdim=True)
    y = torch.linalg.cross(z, x, dim=-1)
    return matrix_to_quat(torch.stack((x, y, z), dim=-1))


def yaw_from_quat(q: torch.Tensor) -> torch.Tensor:
    """Heading angle (rad, about world z) of the body's x-axis."""
    w, x, y, z = q.unbind(-1)
    return torch.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def quat_from_yaw(yaw: torch.Tensor) -> torch.Tensor:
    """Quaternion of a pure rotation ``yaw`` about world z."""
    h = 0.5 * yaw
    zero = torch.zeros_like(h)
    return torch.stack((torch.cos(h), zero, zero, torch.sin(h)), dim=-1)


def to_yaw_frame(v: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
    """World vectors ``(..., 3)`` in the frame turned by ``yaw`` (rad, ``(...)``) about world z,
    e.g. the pelvis' heading frame (x forward, y left)."""
    return quat_apply_inverse(quat_from_yaw(yaw), v)


def angle_between(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Angle (rad, in [0, pi]) between vectors ``a`` and ``b``; robust near 0 and pi."""
    cross = torch.linalg.cross(a, b, dim=-1).norm(dim=-1)
    dot = (a * b).sum(-1)
    return torch.atan2(cross, dot)
