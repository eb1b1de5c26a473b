"""ShuttleEKF: config, process-model Jacobian, intercept search, accuracy and measurement faults."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from badminton_rl.math3d import quat_from_z_axis
from badminton_rl.shuttle.dynamics import DEFAULT_L, rk4_step, rollout
from badminton_rl.shuttle.ekf import (
    EKFConfig,
    MeasStatus,
    ShuttleEKF,
    fit_initial_state,
    propagate,
    rk4_with_jacobian,
)
from badminton_rl.shuttle.intercept import (
    InterceptStatus,
    SearchParams,
    find_intercept,
    quat_from_z_axis_scalar,
)

ROOT = Path(__file__).resolve().parents[1]
FINE_DT = 5e-4  # s, reference rollout step (RK4 error ~1e-9 m)
RATE = 100.0  # Hz, simulated mocap
# noise-free measurements and an exact model: almost no process noise is the right setting
EXACT = {"meas_std": 1e-4, "accel_psd": 1e-4, "inv_length_psd": 1e-7}


class Flight:
    """A fine-step reference flight: positions at any frame time, and the true interception."""

    def __init__(self, p0, v0, L=DEFAULT_L, z_cross=1.6, t_max=2.0):
        self.L = L
        p0 = torch.tensor([p0], dtype=torch.float64)
        v0 = torch.tensor([v0], dtype=torch.float64)
        pos, vel = rollout(p0, v0, FINE_DT, int(t_max / FINE_DT), L)
        self.pos, self.vel = pos[0], vel[0]
        z = self.pos[:, 2]
        hits = ((z[:-1] > z_cross) & (z[1:] <= z_cross)).nonzero()
        self.t_hit = math.nan
        if len(hits):
            j = int(hits[0])
            p, v = self.pos[j:j + 1], self.vel[j:j + 1]
            tau = torch.zeros(1, dtype=torch.float64)
            for _ in range(8):
                pn, vn = rk4_step(p, v, tau, L)
                tau = tau - (pn[:, 2] - z_cross) / vn[:, 2]
            pn, vn = rk4_step(p, v, tau, L)
            self.t_hit = j * FINE_DT + float(tau)
            self.p_hit, self.v_hit = pn[0].numpy(), vn[0].numpy()

    def at(self, t: float) -> np.ndarray:
        i = round(t / FINE_DT)
        assert abs(i * FINE_DT - t) < 1e-9, "frame times must be multiples of FINE_DT"
        return self.pos[i].numpy().copy()

    def frames(self, rate: float = RATE):
        n = math.floor(self.t_hit * rate - 1e-9) + 1
        return [(j / rate, self.at(j / rate)) for j in range(n)]


@pytest.fixture(scope="module")
def flight() -> Flight:
    return Flight((6.5, 0.3, 1.0), (-18.0, -0.6, 13.0))


def _errors(hit, fl: Flight) -> tuple[float, float]:
    return float(np.linalg.norm(hit.pos_w - fl.p_hit)), abs(hit.t_hit - fl.t_hit)


def _run(ekf: ShuttleEKF, frames) -> list:
    out = []
    for t, p in frames:
        ekf.update(t, p)
        out.append((t, ekf.predict_intercept()))
    return out


# ---------------------------------------------------------------------------------- config


def test_yaml_defaults_equal_dataclass_defaults():
    cfg = yaml.safe_load((ROOT / "conf/ekf/default.yaml").read_text())
    assert EKFConfig.from_dict(cfg) == EKFConfig()


def test_from_config_accepts_omegaconf():
    from omegaconf import OmegaConf

    cfg = OmegaConf.create(yaml.safe_load((ROOT / "conf/ekf/default.yaml").read_text()))
    ekf = ShuttleEKF.from_config(cfg)
    assert ekf.cfg.band == (1.5, 1.6)


def test_unknown_key_fails_with_valid_keys():
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['meas_sdt'\]; valid keys.*meas_std"):
        ShuttleEKF.from_config({"meas_sdt": 0.002})


@pytest.mark.parametrize("key,value,msg", [
    ("meas_std", -0.001, "ekf.meas_std must be > 0"),
    ("meas_std", 0.0, "ekf.meas_std must be > 0"),
    ("meas_std", "2mm", "ekf.meas_std must be a finite number"),
    ("accel_psd", -1.0, "ekf.accel_psd must be >= 0"),
    ("accel_psd", float("nan"), "ekf.accel_psd must be a finite number"),
    ("gate_chi2", True, "ekf.gate_chi2 must be a finite number"),
    ("band", [1.6, 1.5], "ekf.band must be \\[low, high\\]"),
    ("init_samples", 2, "ekf.init_samples must be an integer >= 3"),
    ("reinit_after_rejects", 3, "ekf.reinit_after_rejects must be an integer >= 5"),
    ("inv_length_bounds", [0.5, 1.0], "must hold 1/length"),
    ("frame_period", -0.01, "ekf.frame_period must be > 0 s or null"),
])
def test_bad_values_fail_clearly(key, value, msg):
    with pytest.raises(ValueError, match=msg):
        EKFConfig.from_dict({key: value})


# --------------------------------------------------------------------------- process model


@pytest.mark.parametrize("n", [6, 7])
def test_rk4_jacobian_matches_finite_differences(n):
    s = np.array([1.0, -0.3, 2.0, -9.0, 0.8, 4.0, 0.31])[:n]
    h, eps = 0.013, 1e-6
    _, phi = rk4_with_jacobian(s, h, 0.29)
    fd = np.zeros((n, n))
    for j in range(n):
        d = np.zeros(n)
        d[j] = eps
        fd[:, j] = (rk4_with_jacobian(s + d, h, 0.29)[0] - rk4_with_jacobian(s - d, h, 0.29)[0])
        fd[:, j] /= 2 * eps
    np.testing.assert_allclose(phi, fd, atol=1e-8)


def test_propagate_state_matches_dynamics_rk4():
    s = np.array([6.0, 0.2, 1.0, -20.0, 1.0, 14.0, 1 / 3.1])
    out, _ = propagate(s, 0.025, 0.01, 0.0)  # 3 substeps of 8.33 ms
    p, v = torch.tensor(s[None, :3]), torch.tensor(s[None, 3:6])
    for _ in range(3):
        p, v = rk4_step(p, v, 0.025 / 3, 3.1)
    np.testing.assert_allclose(out[:6], torch.cat((p, v), -1)[0].numpy(), atol=1e-12)


def test_initial_fit_recovers_quadratic_motion():
    ts = np.arange(5) * 0.01
    p0, v0, a = np.array([1.0, 2.0, 3.0]), np.array([-10.0, 1.0, 5.0]), np.array([2.0, 0, -9.8])
    ps = p0 + ts[:, None] * v0 + 0.5 * ts[:, None] ** 2 * a
    x, cov, d2 = fit_initial_state(ts, ps, 0.002)
    np.testing.assert_allclose(x[:3], ps[-1], atol=1e-12)
    np.testing.assert_allclose(x[3:], v0 + ts[-1] * a, atol=1e-9)
    assert np.all(d2 < 1e-12) and np.all(np.linalg.eigvalsh(cov) > 0)


# ------------------------------------------------------------------------- intercept search


def test_quat_scalar_equals_math3d():
    rng = np.random.default_rng(0)
    dirs = np.concatenate((rng.normal(size=(300, 3)), [[0, 1, 0], [0, -1, 0], [0, 0, -1],
                                                       [1e-9, 1, 0], [0.3, 0, -1]]))
    ref = quat_from_z_axis(torch.tensor(dirs)).numpy()
    got = np.array([quat_from_z_axis_scalar(*d) for d in dirs])
    np.testing.assert_allclose(got, ref, atol=1e-12)


@pytest.fixture(scope="module")
def random_flights() -> list[Flight]:
    rng = np.random.default_rng(1)
    return [Flight((rng.uniform(5, 8), rng.uniform(-1, 1), rng.uniform(0, 2)),
                   (rng.uniform(-22, -14), rng.uniform(-2, 2), rng.uniform(11, 17)),
                   L=DEFAULT_L * rng.uniform(0.8, 1.2), t_max=1.6) for _ in range(5)]


@pytest.mark.parametrize("t0", [0.0, 0.36])
def test_search_matches_fine_reference(t0, random_flights):
    prm = SearchParams()
    for fl in random_flights:
        i = round(t0 / FINE_DT)
        st, tau, p, v = find_intercept(tuple(fl.pos[i].tolist()), tuple(fl.vel[i].tolist()),
                                       1 / fl.L, prm)
        assert st == InterceptStatus.OK
        # from launch the 25 m/s phase costs most; the EKF searches from 0.36 s on
        tol_p, tol_t = (3e-3, 0.6e-3) if t0 == 0 else (1e-4, 3e-5)
        assert np.linalg.norm(np.array(p) - fl.p_hit) < tol_p
        assert abs(t0 + tau - fl.t_hit) < tol_t
        assert p[2] == 1.6
        np.testing.assert_allclose(v, fl.v_hit, atol=2e-3)


def test_search_no_crossing_cases():
    prm = SearchParams()
    k = 1 / DEFAULT_L
    # apex below the band
    assert find_intercept((3.0, 0.0, 0.5), (-5.0, 0.0, 3.0), k, prm)[0] == InterceptStatus.NO_CROSSING
    # already below the band top and descending
    assert find_intercept((0.0, 0.0, 1.55), (-3.0, 0.0, -2.0), k, prm)[0] == InterceptStatus.NO_CROSSING
    # starts below the band, rises through it, then descends: valid
    st, _, p, _ = find_intercept((3.0, 0.0, 1.0), (-5.0, 0.0, 6.0), k, prm)
    assert st == InterceptStatus.OK and p[2] == 1.6
    # vertical launch from 1 m: apex = 1 + ln(1 + k v0^2 / g) / (2 k) (quadratic drag, exact)
    def vz_for_apex(h: float) -> float:
        return math.sqrt(9.81 / k * (math.exp(2 * k * (h - 1.0)) - 1))

    for apex, expect in ((1.602, InterceptStatus.OK), (1.598, InterceptStatus.NO_CROSSING)):
        # 2 mm over the band top: the halving retry near the apex must not step over it
        st, _, p, _ = find_intercept((0.0, 0.0, 1.0), (0.0, 0.0, vz_for_apex(apex)), k, prm)
        assert st == expect
    # bad states never raise
    assert find_intercept((math.nan, 0, 2), (1, 0, 0), k, prm)[0] == InterceptStatus.BAD_STATE
    assert find_intercept((0, 0, 2), (1, 0, 0), -0.1, prm)[0] == InterceptStatus.BAD_STATE


# ---------------------------------------------------------------------------- EKF accuracy


@pytest.mark.parametrize("estimate", [True, False])
def test_noise_free_flight_within_1mm_1ms(flight, estimate):
    ekf = ShuttleEKF(dict(EXACT, estimate_inv_length=estimate))
    res = _run(ekf, flight.frames())
    active = [(t, h) for t, h in res if h.status != InterceptStatus.NOT_ACTIVE]
    assert active and all(h.valid for _, h in active)
    assert active[0][0] == pytest.approx(0.36)  # activation after 0.36 s of flight
    worst_p = max(_errors(h, flight)[0] for _, h in active)
    worst_t = max(_errors(h, flight)[1] for _, h in active)
    assert worst_p < 1e-3 and worst_t < 1e-3
    hit = active[-1][1]
    q_ref = quat_from_z_axis(-torch.tensor(flight.v_hit)).numpy()
    np.testing.assert_allclose(hit.quat_w, q_ref, atol=1e-4)
    assert hit.pos_w[2] == 1.6
    assert hit.time_to_hit == pytest.approx(hit.t_hit - ekf.t)
    assert ekf.predict_intercept(t_now=0.5).time_to_hit == pytest.approx(hit.t_hit - 0.5)
    assert ekf.stats["accepted"] == len(res) - 5 and ekf.stats["outlier"] == 0


def test_estimates_inverse_length():
    fl = Flight((6.0, 0.0, 1.0), (-20.0, 0.0, 14.0), L=DEFAULT_L * 1.2)
    rng = np.random.default_rng(3)
    ekf = ShuttleEKF({"meas_std": 0.002})
    for t, p in fl.frames():
        ekf.update(t, p + rng.normal(0, 0.002, 3))
    assert ekf.inv_length == pytest.approx(1 / fl.L, rel=0.03)


def test_band_is_a_parameter(flight):
    ekf = ShuttleEKF(dict(EXACT, band=[1.0, 1.2]))
    _run(ekf, flight.frames()[:60])
    hit = ekf.predict_intercept()
    assert hit.valid and hit.pos_w[2] == 1.2
    assert hit.t_hit > flight.t_hit


def test_no_intercept_flight_is_not_valid():
    fl = Flight((5.0, 0.0, 0.3), (-12.0, 0.0, 5.0), z_cross=1.6)  # apex ~1.1 m
    assert math.isnan(fl.t_hit)
    ekf = ShuttleEKF(EXACT)
    res = _run(ekf, [(j / RATE, fl.at(j / RATE)) for j in range(60)])
    late = [h for t, h in res if t >= 0.36]
    assert late and all(not h.valid and h.status == InterceptStatus.NO_CROSSING for h in late)
    assert all(math.isnan(h.t_hit) and np.isnan(h.pos_w).all() for h in late)


def test_not_active_before_activation_and_after_reset(flight):
    ekf = ShuttleEKF(EXACT)
    assert ekf.predict_intercept().status == InterceptStatus.NOT_ACTIVE
    res = _run(ekf, flight.frames()[:36])  # t = 0 .. 0.35 s
    assert all(h.status == InterceptStatus.NOT_ACTIVE for _, h in res)
    ekf.update(0.36, flight.at(0.36))
    assert ekf.predict_intercept().valid
    ekf.reset()
    assert not ekf.initialized and ekf.predict_intercept().status == InterceptStatus.NOT_ACTIVE


# ---------------------------------------------------------------------------------- faults


def test_dropped_frames_and_irregular_intervals(flight):
    rng = np.random.default_rng(4)
    frames = flight.frames()
    keep = [f for i, f in enumerate(frames) if i < 5 or rng.random() > 0.3]
    ekf = ShuttleEKF(EXACT)
    res = _run(ekf, keep)
    last = round(keep[-1][0] * RATE)
    assert ekf.stats["dropped_frames"] == last + 1 - len(keep)  # trailing drops are unseen
    assert max(_errors(h, flight)[0] for _, h in res if h.valid) < 1e-3
    # irregular stamps: 5..15 ms apart (multiples of the 0.5 ms reference step)
    t, seq = 0.0, []
    while t < flight.t_hit:
        seq.append((t, flight.at(t)))
        t = round(t + rng.integers(10, 31) * FINE_DT, 6)
    ekf = ShuttleEKF(dict(EXACT, frame_period=None))
    res = _run(ekf, seq)
    assert ekf.stats["dropped_frames"] == 0
    assert max(_errors(h, flight)[1] for _, h in res if h.valid) < 1e-3


def test_duplicate_out_of_order_and_nan_are_ignored(flight):
    frames = flight.frames()
    ekf = ShuttleEKF(EXACT)
    _run(ekf, frames[:50])
    x = ekf.state
    t_last = frames[49][0]
    assert ekf.update(t_last, frames[49][1] + 0.05) == MeasStatus.DUPLICATE
    assert ekf.update(frames[40][0], frames[40][1]) == MeasStatus.OUT_OF_ORDER
    assert ekf.update(0.505, [math.nan, 1.0, 1.0]) == MeasStatus.NAN
    assert ekf.update(math.nan, frames[50][1]) == MeasStatus.NAN
    np.testing.assert_array_equal(ekf.state, x)
    assert ekf.t == t_last
    s = ekf.stats
    assert (s["duplicate"], s["out_of_order"], s["nan"]) == (1, 1, 2)
    res = _run(ekf, frames[50:])
    assert max(_errors(h, flight)[0] for _, h in res) < 1e-3


def test_outliers_rejected_by_gate(flight):
    frames = flight.frames()
    ekf = ShuttleEKF(dict(EXACT, meas_std=0.002))
    bad = {45, 60, 61, 80}
    for i, (t, p) in enumerate(frames):
        st = ekf.update(t, p + (np.array([0.0, 0.3, 0.0]) if i in bad else 0.0))
        assert (st == MeasStatus.OUTLIER) == (i in bad)
    assert ekf.stats["outlier"] == len(bad) and ekf.stats["reinits"] == 0
    hit = ekf.predict_intercept()
    assert _errors(hit, flight)[0] < 2e-3


def test_outlier_during_initialisation_is_dropped(flight):
    frames = flight.frames()
    ekf = ShuttleEKF(EXACT)
    for i, (t, p) in enumerate(frames):
        ekf.update(t, p + (np.array([0.2, 0.0, 0.0]) if i == 2 else 0.0))
        if i == 4:
            assert not ekf.initialized  # the fit found the outlier and waits for a clean window
    assert ekf.stats["outlier"] == 1
    assert ekf.initialized and _errors(ekf.predict_intercept(), flight)[0] < 1e-3


def test_consecutive_rejections_restart_the_filter(flight):
    """A different shuttle (or a hit) appears: after 5 gate rejections it becomes the flight."""
    other = Flight((7.0, -0.5, 1.5), (-16.0, 0.5, 12.0))
    ekf = ShuttleEKF(EXACT)
    _run(ekf, flight.frames()[:40])
    codes = [ekf.update(0.40 + j / RATE, other.at(j / RATE)) for j in range(5)]
    assert codes == [MeasStatus.OUTLIER] * 4 + [MeasStatus.REINIT]
    assert ekf.stats["reinits"] == 1 and ekf.initialized and not ekf.active
    for j in range(5, 80):  # the other shuttle's own flight time is j / RATE
        ekf.update(0.40 + j / RATE, other.at(j / RATE))
    hit = ekf.predict_intercept()
    assert hit.valid and abs(hit.t_hit - (0.40 + other.t_hit)) < 1e-3
    np.testing.assert_allclose(ekf.state[:3], other.at(0.79), atol=1e-4)


def test_long_gap_starts_a_new_flight(flight):
    ekf = ShuttleEKF(EXACT)
    _run(ekf, flight.frames()[:50])
    assert ekf.active
    assert ekf.update(5.0, [0.0, 0.0, 1.0]) == MeasStatus.INIT
    assert ekf.stats["resets"] == 1 and not ekf.initialized


def test_garbage_never_raises():
    rng = np.random.default_rng(5)
    ekf = ShuttleEKF()
    for j in range(200):
        ekf.update(j / RATE, rng.normal(0, 50, 3))
        hit = ekf.predict_intercept()
        assert isinstance(hit.valid, bool)
    with pytest.raises(ValueError, match="3 values"):
        ekf.update(3.0, [1.0, 2.0])
