"""Rotation helpers (w, x, y, z quaternions) against MuJoCo's own conversions."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
import torch

from badminton_rl import math3d as m3


def _unit(n: int, seed: int = 0) -> torch.Tensor:
    q = torch.randn(n, 4, generator=torch.Generator().manual_seed(seed), dtype=torch.float64)
    return q / q.norm(dim=-1, keepdim=True)


def test_matrix_matches_mujoco():
    q = _unit(50)
    for qi, Ri in zip(q.numpy(), m3.quat_to_matrix(q).numpy()):
        ref = np.zeros(9)
        mujoco.mju_quat2Mat(ref, qi)
        np.testing.assert_allclose(Ri.reshape(9), ref, atol=1e-12)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_quat_axis_is_matrix_column(axis):
    q = _unit(64, 1)
    torch.testing.assert_close(m3.quat_axis(q, axis), m3.quat_to_matrix(q)[..., :, axis])


def test_quat_axis_bad_axis():
    with pytest.raises(ValueError, match="axis"):
        m3.quat_axis(_unit(1), 3)


def test_apply_inverse_and_mul():
    q, r = _unit(20, 2), _unit(20, 3)
    v = torch.randn(20, 3, dtype=torch.float64)
    torch.testing.assert_close(m3.quat_apply(q, v), (m3.quat_to_matrix(q) @ v[..., None])[..., 0])
    torch.testing.assert_close(m3.quat_apply_inverse(q, m3.quat_apply(q, v)), v)
    torch.testing.assert_close(m3.quat_apply(m3.quat_mul(q, r), v),
                               m3.quat_apply(q, m3.quat_apply(r, v)))


def test_matrix_to_quat_round_trip():
    q = _unit(200, 4)
    q = q * torch.where(q[:, :1] < 0, -1.0, 1.0)
    torch.testing.assert_close(m3.matrix_to_quat(m3.quat_to_matrix(q)), q, atol=1e-9, rtol=0)


def test_quat_from_z_axis():
    z = torch.randn(100, 3, dtype=torch.float64, generator=torch.Generator().manual_seed(5))
    q = m3.quat_from_z_axis(z)
    torch.testing.assert_close(q.norm(dim=-1), torch.ones(100, dtype=torch.float64))
    torch.testing.assert_close(m3.quat_axis(q, 2), z / z.norm(dim=-1, keepdim=True))
    # local y as close to world +y as the z-axis allows: never pointing away from it
    y = m3.quat_axis(q, 1)
    assert (y[:, 1] >= -1e-12).all()
    # a z-axis along world y falls back to x as reference, still a valid rotation
    q2 = m3.quat_from_z_axis(torch.tensor([[0.0, 1.0, 0.0]], dtype=torch.float64))
    torch.testing.assert_close(m3.quat_axis(q2, 2), torch.tensor([[0.0, 1.0, 0.0]],
                                                                 dtype=torch.float64))


def test_yaw_and_angle_between():
    yaw = torch.tensor([0.0, 0.5, -2.0, 3.0], dtype=torch.float64)
    torch.testing.assert_close(m3.yaw_from_quat(m3.quat_from_yaw(yaw)), yaw)
    a = torch.tensor([[1.0, 0, 0], [1.0, 0, 0], [1.0, 0, 0]], dtype=torch.float64)
    b = torch.tensor([[1.0, 0, 0], [0.0, 2.0, 0], [-1.0, 1e-9, 0]], dtype=torch.float64)
    torch.testing.assert_close(m3.angle_between(a, b),
                               torch.tensor([0.0, math.pi / 2, math.pi], dtype=torch.float64))
