"""Drag model: terminal speed, the analytic drag-only solution, RK4 order, the fast kernel."""

import math

import pytest
import torch

from badminton_rl.shuttle import dataset, dynamics
from badminton_rl.shuttle.dynamics import DEFAULT_L, GRAVITY, acceleration, rk4_step, rollout

F64 = torch.float64


def test_falling_shuttle_reaches_terminal_speed():
    pos = torch.zeros(3, 3, dtype=F64)
    vel = torch.tensor([[0.0, 0.0, 0.0], [0.0, 0.0, 15.0], [10.0, -3.0, -20.0]], dtype=F64)
    _, v = rollout(pos, vel, dt=0.01, n_steps=600, L=DEFAULT_L)
    v_term = math.sqrt(GRAVITY * DEFAULT_L)
    speed = v[:, -1].norm(dim=-1)
    assert torch.allclose(speed, torch.full_like(speed, v_term), rtol=0.01)
    assert (v[:, -1, 2] < 0).all() and v[:, -1, :2].abs().max() < 1e-3  # straight down


def test_acceleration_matches_formula_and_per_flight_length():
    vel = torch.tensor([[3.0, -4.0, 12.0], [1.0, 2.0, -2.0]], dtype=F64)
    L = torch.tensor([3.4, 2.0], dtype=F64)
    g = torch.tensor([0.0, 0.0, -GRAVITY], dtype=F64)
    expected = g - vel.norm(dim=-1, keepdim=True) * vel / L[:, None]
    assert torch.allclose(acceleration(vel, L), expected)
    assert torch.allclose(acceleration(vel[:1], 3.4), expected[:1])


@pytest.mark.parametrize("integrator", ["reference", "fast"])
def test_drag_only_flight_matches_analytic(monkeypatch, integrator):
    """Gravity off: v(t) = v0 / (1 + v0 t / L), x(t) = L ln(1 + v0 t / L) along a line."""
    monkeypatch.setattr(dynamics, "GRAVITY", 0.0)  # both integrators read it at call time
    v0 = torch.tensor([25.0, 13.0, 5.0], dtype=F64)
    dt, n_steps = 0.01, 150
    vel0 = torch.stack((-v0, torch.zeros(3, dtype=F64), torch.zeros(3, dtype=F64)), dim=1)
    if integrator == "reference":
        p, v = rollout(torch.zeros(3, 3, dtype=F64), vel0, dt, n_steps, DEFAULT_L)
        p_end, v_end = p[:, -1], v[:, -1]
    else:
        rk = dataset._RK4(3, "cpu", F64)
        s = torch.zeros(7, 3, dtype=F64)
        s[3:6] = vel0.T
        nil = torch.full((3,), -1.0 / DEFAULT_L, dtype=F64)
        for _ in range(n_steps):
            out = torch.empty_like(s)
            rk.step(s, out, nil, dt)
            s = out
        p_end, v_end = s[0:3].T, s[3:6].T
    t = dt * n_steps
    v_exact = v0 / (1 + v0 * t / DEFAULT_L)
    x_exact = DEFAULT_L * torch.log1p(v0 * t / DEFAULT_L)
    assert torch.allclose(-v_end[:, 0], v_exact, rtol=1e-4, atol=0)
    assert torch.allclose(-p_end[:, 0], x_exact, rtol=1e-4, atol=0)
    assert v_end[:, 1:].abs().max() == 0 and p_end[:, 1:].abs().max() == 0


def test_rk4_error_falls_16x_when_dt_halves():
    pos = torch.tensor([[6.0, 1.0, 1.0]], dtype=F64)
    vel = torch.tensor([[-25.0, 3.0, 18.0]], dtype=F64)
    T = 1.2
    ref_p, _ = rollout(pos, vel, T / 3840, 3840)

    def err(n):
        p, _ = rollout(pos, vel, T / n, n)
        return (p[0, -1] - ref_p[0, -1]).norm().item()

    e1, e2, e3 = err(120), err(240), err(480)  # dt = 10, 5, 2.5 ms
    assert 13 < e1 / e2 < 19 and 13 < e2 / e3 < 19


def test_fast_kernel_equals_reference_step():
    """The generator's component-wise RK4 is the same scheme as ``rk4_step``."""
    g = torch.Generator().manual_seed(1)
    pos = torch.rand(64, 3, generator=g, dtype=F64) * 5
    vel = (torch.rand(64, 3, generator=g, dtype=F64) - 0.5) * 40
    L = 2.7 + torch.rand(64, generator=g, dtype=F64)
    dt = 0.005 + 0.05 * torch.rand(64, generator=g, dtype=F64)
    p_ref, v_ref = rk4_step(pos, vel, dt, L)
    rk = dataset._RK4(64, "cpu", F64)
    s = torch.cat((pos.T, vel.T, torch.zeros(1, 64, dtype=F64)))
    out = torch.empty_like(s)
    rk.step(s, out, -1.0 / L, dt)
    assert torch.allclose(out[0:3].T, p_ref, rtol=0, atol=1e-12)
    assert torch.allclose(out[3:6].T, v_ref, rtol=0, atol=1e-12)
    assert torch.allclose(out[6], dt)


def test_rollout_rejects_bad_arguments():
    p = torch.zeros(1, 3)
    with pytest.raises(ValueError, match="L must be > 0"):
        rollout(p, p, 0.01, 10, L=0.0)
    with pytest.raises(ValueError, match="L must be > 0"):
        rollout(p, p, 0.01, 10, L=torch.tensor([-1.0]))
    with pytest.raises(ValueError, match="dt"):
        rollout(p, p, 0.0, 10)
    pos, vel = rollout(torch.zeros(2, 3), torch.ones(2, 3), 0.01, 5, L=torch.tensor([3.0, 4.0]))
    assert pos.shape == vel.shape == (2, 6, 3)
