"""ShuttleEKFBatch agrees with ShuttleEKF (float64) on the same measurement sequences, faults too."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from badminton_rl.shuttle.dynamics import DEFAULT_L, rollout
from badminton_rl.shuttle.ekf import MeasStatus, ShuttleEKF, propagate
from badminton_rl.shuttle.ekf_batch import ShuttleEKFBatch, propagate_batch
from badminton_rl.shuttle.intercept import SearchParams, find_intercept, find_intercept_batch

RATE = 100.0
SUB = 10  # reference RK4 steps per frame


def _fine(p0, v0, L=DEFAULT_L, n=130) -> np.ndarray:
    """Positions ``(n * SUB + 1, 3)`` every ``1 / (RATE * SUB)`` s of a reference flight."""
    pos, _ = rollout(torch.tensor([p0], dtype=torch.float64), torch.tensor([v0], dtype=torch.float64),
                     1 / (RATE * SUB), n * SUB, L)
    return pos[0].numpy()


def _sequences() -> list[list[tuple[float, np.ndarray]]]:
    """Six measurement streams, each with its own faults (2 mm noise)."""
    rng = np.random.default_rng(0)
    fine = [_fine((6.5, 0.3, 1.0), (-18.0, -0.6, 13.0)),
            _fine((7.0, -0.5, 1.5), (-16.0, 0.5, 12.0), L=DEFAULT_L * 1.15),
            _fine((5.0, 0.0, 0.3), (-12.0, 0.0, 5.0)),  # never reaches the band
            _fine((7.0, -0.5, 1.5), (-16.0, 0.5, 12.0))]
    fine = [f + rng.normal(0, 0.002, f.shape) for f in fine]
    a, _, c, d = (f[::SUB] for f in fine)  # fine[1] is used at 1 ms resolution
    t = np.arange(len(a)) / RATE
    seqs = [[(t[j], a[j]) for j in range(len(a))]]  # clean
    # dropped frames and time stamps jittered by -2..2 ms (irregular intervals)
    keep = [j for j in range(len(a) - 1) if j < 6 or rng.random() > 0.3]
    jit = [int(rng.integers(-2, 3)) if j > 0 else 0 for j in keep]
    seqs.append([((j * SUB + m) / (RATE * SUB), fine[1][j * SUB + m]) for j, m in zip(keep, jit)])
    s = [(t[j], a[j]) for j in range(len(a))]
    s.insert(50, (t[49], a[49] + 0.01))  # duplicate
    s.insert(70, (t[60], a[60]))  # out of order
    s.insert(90, (t[89] + 0.005, np.array([math.nan, 0, 0])))  # NaN
    seqs.append(s)
    seqs.append([(t[j], a[j] + (0.3 if j in (2, 45, 60, 61) else 0.0)) for j in range(len(a))])
    # another shuttle: 5 rejections then a restart
    seqs.append([(t[j], a[j]) for j in range(40)] + [(0.40 + t[j], d[j]) for j in range(80)])
    # no-intercept flight, long gap, new flight
    seqs.append([(t[j], c[j]) for j in range(60)] + [(2.0 + t[j], a[j]) for j in range(60)])
    return seqs


def _compare_intercepts(single: list, batch, atol: float) -> None:
    for i, h in enumerate(single):
        assert h.valid == bool(batch.valid[i]) and int(h.status) == int(batch.status[i]), i
        if h.valid:
            np.testing.assert_allclose(h.pos_w, batch.pos_w[i].numpy(), atol=atol)
            np.testing.assert_allclose(h.quat_w, batch.quat_w[i].numpy(), atol=atol)
            np.testing.assert_allclose(h.vel_w, batch.vel_w[i].numpy(), atol=atol)
            assert h.t_hit == pytest.approx(float(batch.t_hit[i]), abs=atol)


@pytest.mark.parametrize("estimate", [True, False])
def test_batch_equals_single_with_faults(estimate):
    seqs = _sequences()
    cfg = {"estimate_inv_length": estimate}
    singles = [ShuttleEKF(cfg) for _ in seqs]
    batch = ShuttleEKFBatch(len(seqs), cfg)
    for k in range(max(len(s) for s in seqs)):
        t = torch.zeros(len(seqs), dtype=torch.float64)
        pos = torch.zeros(len(seqs), 3, dtype=torch.float64)
        mask = torch.zeros(len(seqs), dtype=torch.bool)
        codes = []
        for i, s in enumerate(seqs):
            if k < len(s):
                t[i], pos[i], mask[i] = s[k][0], torch.from_numpy(np.asarray(s[k][1])), True
                codes.append(int(singles[i].update(*s[k])))
            else:
                codes.append(int(MeasStatus.SKIPPED))
        assert batch.update(t, pos, mask).tolist() == codes, k
        for i, e in enumerate(singles):
            assert e.initialized == bool(batch.initialized[i]) and e.active == bool(batch.active[i])
            if e.initialized:
                np.testing.assert_allclose(batch.x[i].numpy(), e.state, rtol=1e-9, atol=1e-9)
                np.testing.assert_allclose(batch.P[i].numpy(), e.cov, rtol=1e-7, atol=1e-12)
        if k % 5 == 0 or k > 100:
            _compare_intercepts([e.predict_intercept() for e in singles], batch.predict_intercept(),
                                atol=1e-7)
    for key, v in batch.stats.items():
        assert v.tolist() == [e.stats[key] for e in singles], key
    st = batch.stats
    assert st["duplicate"][2] == 1 and st["out_of_order"][2] == 1 and st["nan"][2] == 1
    assert st["outlier"][3] == 4 and st["reinits"][4] == 1 and st["resets"][5] == 1
    assert st["dropped_frames"][1] > 10


def test_propagate_batch_equals_single():
    rng = np.random.default_rng(1)
    s = np.column_stack((rng.normal(size=(8, 3)), rng.normal(0, 10, (8, 3)), rng.uniform(.2, .4, 8)))
    dt = np.array([0.0, 0.004, 0.01, 0.0101, 0.025, 0.05, 0.1, 0.0333])
    xb, pb = propagate_batch(torch.tensor(s), torch.tensor(dt), 0.01, 0.3)
    for i in range(8):
        if dt[i] == 0:
            np.testing.assert_array_equal(xb[i].numpy(), s[i])
            np.testing.assert_array_equal(pb[i].numpy(), np.eye(7))
            continue
        x, p = propagate(s[i], dt[i], 0.01, 0.3)
        np.testing.assert_allclose(xb[i].numpy(), x, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(pb[i].numpy(), p, rtol=1e-12, atol=1e-12)


def test_search_batch_equals_scalar():
    rng = np.random.default_rng(2)
    n = 64
    p = np.column_stack((rng.uniform(-1, 6, n), rng.uniform(-1, 1, n), rng.uniform(0.5, 3.5, n)))
    v = np.column_stack((rng.uniform(-20, -3, n), rng.uniform(-2, 2, n), rng.uniform(-6, 12, n)))
    k = rng.uniform(0.2, 0.4, n)
    p[0], v[0], k[0] = (0.0, 0.0, 1.0), (0.0, 0.0, 2.7636), 1 / DEFAULT_L  # apex just above 1.6
    k[1] = math.nan  # a bad state
    prm = SearchParams()
    r = find_intercept_batch(torch.tensor(p), torch.tensor(v), torch.tensor(k), prm)
    for i in range(n):
        st, tau, ph, _ = find_intercept(tuple(p[i]), tuple(v[i]), k[i], prm)
        assert int(st) == int(r.status[i]), i
        if st == 0:
            assert tau == pytest.approx(float(r.tau[i]), abs=1e-9)  # scalar stops at 1e-9 s
            np.testing.assert_allclose(ph, r.pos_w[i].numpy(), atol=2e-8)
    assert len(set(r.status.tolist())) >= 3  # OK, NO_CROSSING and BAD_STATE all exercised


def test_reset_rows_only():
    seqs = _sequences()[:2]
    batch = ShuttleEKFBatch(2, {})
    for k in range(40):
        batch.update(torch.tensor([seqs[0][k][0], seqs[1][k][0]]),
                     torch.tensor(np.stack([seqs[0][k][1], seqs[1][k][1]])))
    assert batch.active.all()
    batch.reset(torch.tensor([1]))
    assert batch.active.tolist() == [True, False]
    r = batch.predict_intercept()
    assert bool(r.valid[0]) and not bool(r.valid[1])


def test_bad_shape_fails():
    batch = ShuttleEKFBatch(3, {})
    with pytest.raises(ValueError, match=r"pos must be \(3, 3\)"):
        batch.update(torch.zeros(3), torch.zeros(3, 2))


@pytest.mark.gpu
def test_cuda_matches_cpu():
    seqs = _sequences()
    out = []
    for dev in ("cpu", "cuda"):
        batch = ShuttleEKFBatch(len(seqs), {}, device=dev)
        for k in range(60):
            batch.update(torch.tensor([s[k][0] for s in seqs]),
                         torch.tensor(np.stack([s[k][1] for s in seqs])))
        out.append(batch.predict_intercept().pos_w.cpu())
    torch.testing.assert_close(out[0], out[1], equal_nan=True)
