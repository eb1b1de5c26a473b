"""Racket impact, plane crossings and landing, and the court helpers."""

import math

import pytest
import torch

from badminton_rl.shuttle.court import (
    COURT_LENGTH,
    NET_HEIGHT_CENTRE,
    NET_HEIGHT_POST,
    NET_X,
    SINGLES_WIDTH,
    Court,
)
from badminton_rl.shuttle.dataset import PAPER_BOX
from badminton_rl.shuttle.dynamics import DEFAULT_L, GRAVITY, rollout
from badminton_rl.shuttle.impact import outgoing_velocity, plane_crossing, predict_landing

F64 = torch.float64


def _rand(n, seed, scale=10.0):
    g = torch.Generator().manual_seed(seed)
    return (torch.rand(n, 3, generator=g, dtype=F64) - 0.5) * 2 * scale


def test_still_racket_mirrors_incoming_velocity():
    v_in, normal = _rand(100, 0), _rand(100, 1)
    n = normal / normal.norm(dim=-1, keepdim=True)
    v_out = outgoing_velocity(v_in, torch.zeros_like(v_in), 3.0 * normal)  # any normal length
    mirror = v_in - 2 * (v_in * n).sum(-1, keepdim=True) * n
    assert torch.allclose(v_out, mirror)
    assert torch.allclose(v_out.norm(dim=-1), v_in.norm(dim=-1))
    assert torch.allclose((v_out * n).sum(-1), -(v_in * n).sum(-1))  # normal part reversed
    # head-on: a shuttle coming along -n leaves along +n at the same speed
    assert torch.allclose(outgoing_velocity(-5 * n, torch.zeros_like(n), n), 5 * n)


def test_moving_racket_adds_twice_its_normal_velocity():
    v_in, v_racket, normal = _rand(100, 2), _rand(100, 3, 5.0), _rand(100, 4)
    n = normal / normal.norm(dim=-1, keepdim=True)
    still = outgoing_velocity(v_in, torch.zeros_like(v_in), normal)
    moving = outgoing_velocity(v_in, v_racket, normal)
    assert torch.allclose(moving - still, 2 * (v_racket * n).sum(-1, keepdim=True) * n)
    # the paper's formula term by term
    paper = v_in - 2 * (v_in * n).sum(-1, keepdim=True) * n + 2 * (v_racket * n).sum(-1, keepdim=True) * n
    assert torch.allclose(moving, paper)
    # a racket sliding along its face changes nothing (frictionless)
    tangent = v_racket - (v_racket * n).sum(-1, keepdim=True) * n
    assert torch.allclose(outgoing_velocity(v_in, tangent, normal), still)


def test_restitution_scales_the_normal_rebound():
    v_in, v_racket, normal = _rand(50, 5), _rand(50, 6, 5.0), _rand(50, 7)
    n = normal / normal.norm(dim=-1, keepdim=True)
    for e in (0.0, 0.3, 0.8, 1.0):
        v_out = outgoing_velocity(v_in, v_racket, normal, restitution=e)
        rel_in, rel_out = v_in - v_racket, v_out - v_racket
        assert torch.allclose((rel_out * n).sum(-1), -e * (rel_in * n).sum(-1))
        tang = lambda u: u - (u * n).sum(-1, keepdim=True) * n
        assert torch.allclose(tang(v_out), tang(v_in))
    e = torch.linspace(0, 1, 50, dtype=F64)
    per_flight = outgoing_velocity(v_in, v_racket, normal, restitution=e)
    assert torch.allclose(per_flight[-1], outgoing_velocity(v_in, v_racket, normal)[-1])
    with pytest.raises(ValueError, match="restitution"):
        outgoing_velocity(v_in, v_racket, normal, restitution=1.2)


def test_landing_of_a_dropped_shuttle_matches_the_analytic_fall():
    """From rest: fall distance L ln cosh(t sqrt(g/L)), so t = sqrt(L/g) acosh(exp(h/L))."""
    h = torch.tensor([0.5, 2.0, 6.0], dtype=F64)
    pos = torch.stack((torch.tensor([1.0, 2.0, 3.0], dtype=F64), -h, h), dim=1)
    land = predict_landing(pos, torch.zeros(3, 3, dtype=F64))
    t_exact = math.sqrt(DEFAULT_L / GRAVITY) * torch.acosh(torch.exp(h / DEFAULT_L))
    assert land.found.all()
    assert torch.allclose(land.time, t_exact, rtol=0, atol=1e-7)
    assert torch.allclose(land.pos[:, :2], pos[:, :2]) and land.pos[:, 2].abs().max() < 1e-9
    v_exact = math.sqrt(GRAVITY * DEFAULT_L) * torch.tanh(t_exact * math.sqrt(GRAVITY / DEFAULT_L))
    assert torch.allclose(-land.vel[:, 2], v_exact, rtol=1e-6)


def test_landing_of_returns_matches_a_fine_reference():
    g = torch.Generator().manual_seed(3)
    n = 64
    pos = torch.rand(n, 3, generator=g, dtype=F64) * torch.tensor([1.6, 1.2, 0.1]) + torch.tensor(
        [-0.8, -1.0, 1.5])
    vel = torch.rand(n, 3, generator=g, dtype=F64) * torch.tensor([20.0, 6.0, 15.0]) + torch.tensor(
        [5.0, -3.0, -3.0])
    L = 3.0 + 0.8 * torch.rand(n, generator=g, dtype=F64)
    land = predict_landing(pos, vel, L=L, dt=0.02)
    dt = 2e-3
    p, _ = rollout(pos, vel, dt, 2000, L=L)
    z = p[..., 2]
    k = (z < 0).double().argmax(dim=1)  # first sample below the floor
    i = torch.arange(n)
    f = z[i, k - 1] / (z[i, k - 1] - z[i, k])
    assert (k > 0).all()
    ref_t = (k - 1 + f) * dt  # linear in between: errors ~ g dt^2 / 8 = 5 um
    ref_xy = p[i, k - 1, :2] + f[:, None] * (p[i, k, :2] - p[i, k - 1, :2])
    assert land.found.all()
    assert (land.time - ref_t).abs().max() < 1e-5
    assert (land.pos[:, :2] - ref_xy).norm(dim=-1).max() < 1e-4


def test_plane_crossing_directions_and_misses():
    pos = torch.tensor([[0.0, 0.0, 1.5], [0.0, 0.0, 1.5], [5.0, 0.0, 1.5]], dtype=F64)
    vel = torch.tensor([[10.0, 0.0, 8.0], [-10.0, 0.0, 8.0], [-12.0, 0.0, 8.0]], dtype=F64)
    c = plane_crossing(pos, vel, axis=0, level=NET_X, direction=torch.tensor([1.0, 1.0, -1.0]))
    assert c.found.tolist() == [True, False, True]
    assert torch.allclose(c.pos[c.found, 0], torch.full((2,), NET_X, dtype=F64), atol=1e-9)
    assert c.time[1].isnan()
    with pytest.raises(ValueError, match="dt"):
        plane_crossing(pos, vel, axis=0, level=0.0, dt=0.0)


def test_court_dimensions_and_net():
    court = Court()
    assert court.length == COURT_LENGTH == 13.40 and court.width == SINGLES_WIDTH == 5.18
    y = torch.tensor([0.0, 1.0, -3.05, 3.05, 4.0], dtype=F64)
    hgt = court.net_height(y)
    assert hgt[0] == NET_HEIGHT_CENTRE == 1.524
    assert torch.allclose(hgt[2:], torch.full((3,), NET_HEIGHT_POST, dtype=F64))
    assert NET_HEIGHT_CENTRE < hgt[1] < NET_HEIGHT_POST
    ours, theirs = court.half_bounds("ours"), court.half_bounds("theirs")
    assert ours[:2] == pytest.approx((NET_X - 6.7, NET_X)) and theirs[:2] == pytest.approx(
        (NET_X, NET_X + 6.7))
    # the hitting box lies in our half, the paper's launch region x in [5, 8] in theirs
    assert ours[0] < PAPER_BOX["x"][0] and PAPER_BOX["x"][1] < ours[1]
    assert theirs[0] < 5.0 and 8.0 < theirs[1]
    with pytest.raises(ValueError, match="side"):
        court.half_bounds("left")


def test_court_in_and_out():
    court = Court()
    x1 = NET_X + COURT_LENGTH / 2
    pts = torch.tensor([[6.0, 0.0], [x1, 2.59], [x1 + 0.01, 0.0], [6.0, 2.6], [NET_X, -2.59],
                        [0.0, 0.0]], dtype=F64)
    assert court.is_in(pts).tolist() == [True, True, False, False, True, False]
    assert court.is_in(pts, side="ours").tolist() == [False, False, False, False, True, True]


def test_cleared_net_and_judge_return():
    court = Court()
    pos = torch.tensor([[0.0, -0.5, 1.55]] * 5, dtype=F64)
    vel = torch.tensor([[12.0, 0.5, 10.0],  # high clear: over the net, lands at x = 5.55
                        [6.0, 0.0, -2.0],  # driven down: into the net
                        [60.0, 0.0, 20.0],  # too long: lands at x = 10.6 > 10.05
                        [12.0, 8.0, 10.0],  # wide: lands at y = 2.9 > 2.59
                        [-8.0, 0.0, 6.0]], dtype=F64)  # backwards, away from the net
    cleared = court.cleared_net(pos, vel)
    assert cleared.tolist() == [True, False, True, True, False]
    res = court.judge_return(pos, vel)
    assert res.landed_in.tolist() == [True, False, False, False, False]
    assert res.good.tolist() == [True, False, False, False, False]
    assert res.landing_pos[0, 0] > NET_X and res.landing_time[0] > 0
    # a flight that only just passes the net plane below the tape has not cleared it
    low = torch.tensor([[NET_X - 0.3, 0.0, 1.50]], dtype=F64)
    assert not court.cleared_net(low, torch.tensor([[8.0, 0.0, 0.0]], dtype=F64)).item()


def test_a_return_from_the_hitting_box_with_an_elastic_hit():
    """A racket moving at 5 m/s along n* (the dataset's target normal) sends the shuttle back."""
    court = Court()
    v_in = torch.tensor([[-4.0, 0.5, -4.5]], dtype=F64)
    n_star = -v_in / v_in.norm()
    v_racket = 5.0 * n_star + torch.tensor([[0.0, 0.0, 2.0]], dtype=F64)
    v_out = outgoing_velocity(v_in, v_racket, n_star)
    assert v_out[0, 0] > 0
    res = court.judge_return(torch.tensor([[0.0, -0.4, 1.55]], dtype=F64), v_out)
    assert res.cleared_net.item() and res.landed_in.item()
