"""Shuttle-flight EKF for deployment: motion-capture positions in, hitting target out.

State (world frame, SI): ``x = (p, v)`` (6) or ``x = (p, v, k)`` (7) with ``k = 1 / L`` (1/m)
when ``estimate_inv_length`` is on. Process model: the drag law of
:mod:`badminton_rl.shuttle.dynamics`, ``dp/dt = v``, ``dv/dt = g - k |v| v``, ``dk/dt = 0``.
Measurement: the 3-D position, ``z = p + n``, ``n ~ N(0, meas_std^2 I)``.

Prediction over an interval ``dt`` (irregular intervals are fine): ``ceil(dt / max_substep)``
equal RK4 substeps (the same stages as ``dynamics.rk4_step``); the covariance uses the exact
Jacobian of that RK4 map, ``Phi = prod_i dRK4_i/dx``, built from the analytic Jacobian of the
vector field (derivation in ``docs/ekf.md``)::

    d(a)/d(v) = -k (|v| I + v v^T / |v|),    d(a)/d(k) = -|v| v,
    F = [[0, I, 0], [0, d(a)/d(v), d(a)/d(k)], [0, 0, 0]]
    D1 = F(s1), D2 = F(s2)(I + h/2 D1), D3 = F(s3)(I + h/2 D2), D4 = F(s4)(I + h D3)
    Phi_step = I + h/6 (D1 + 2 D2 + 2 D3 + D4)

``P <- Phi P Phi^T + Q(dt)``, Q the continuous white-noise-acceleration model (PSD
``accel_psd``, m^2/s^3) plus a random walk on k (PSD ``inv_length_psd``). The update is
filterpy's ``ExtendedKalmanFilter.update`` (Joseph form), after a chi-square gate on the
innovation. Initialisation: a least-squares fit of ``p(t) = p0 + v0 tau + a tau^2 / 2`` per axis
to the first ``init_samples`` measurements (tau = t - t_last), see :func:`fit_initial_state`.

Faults (counted in :attr:`ShuttleEKF.stats`): NaN measurement, duplicate or out-of-order time
stamp -> ignored; innovation outside the gate -> rejected (``outlier``); ``reinit_after_rejects``
rejections in a row -> the filter restarts from those measurements (a new flight); a gap longer
than ``reset_gap`` -> new flight; longer-than-``frame_period`` intervals count ``dropped_frames``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Any

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter

from badminton_rl.shuttle.dynamics import GRAVITY
from badminton_rl.shuttle.ekf_config import EKFConfig
from badminton_rl.shuttle.intercept import (
    InterceptStatus,
    find_intercept,
    quat_from_z_axis_scalar,
)

__all__ = [
    "STAT_KEYS",
    "EKFConfig",
    "Intercept",
    "MeasStatus",
    "ShuttleEKF",
    "fit_initial_state",
    "process_noise",
    "propagate",
    "rk4_with_jacobian",
]

STAT_KEYS = ("measurements", "init", "accepted", "outlier", "nan", "duplicate", "out_of_order",
             "dropped_frames", "resets", "reinits")


class MeasStatus(IntEnum):
    """What :meth:`ShuttleEKF.update` did with a measurement."""

    INIT = 0  # stored for initialisation (filter not yet running)
    ACCEPTED = 1  # used in a Kalman update
    OUTLIER = 2  # rejected by the Mahalanobis gate (state predicted to t, not updated)
    REINIT = 3  # rejected, and the filter restarted from the last rejected measurements
    NAN = 4  # non-finite time or position: ignored
    DUPLICATE = 5  # same time stamp as the filter's: ignored
    OUT_OF_ORDER = 6  # older than the filter's time: ignored
    SKIPPED = 7  # batch only: masked out by the caller


# ----------------------------------------------------------------------------- process model

_I3 = np.eye(3)


def _field_and_jacobian(s: np.ndarray, k_fixed: float) -> tuple[np.ndarray, np.ndarray]:
    """Vector field f(s) ``(n,)`` and its Jacobian ``(n, n)`` (formulas in the module doc)."""
    n = s.shape[0]
    v = s[3:6]
    k = s[6] if n == 7 else k_fixed
    sp = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    f = np.zeros(n)
    f[:3] = v
    f[3:6] = (-k * sp) * v
    f[5] -= GRAVITY
    jac = _JAC0[n].copy()  # p-rows: [0, I, 0]
    if sp > 0:  # |v| -> 0: v v^T / |v| -> 0, so d(a)/d(v) -> 0
        jac[3:6, 3:6] = (-k / sp) * (v[:, None] * v[None, :])
        jac[3, 3] -= k * sp
        jac[4, 4] -= k * sp
        jac[5, 5] -= k * sp
    if n == 7:
        jac[3:6, 6] = -sp * v
    return f, jac


_JAC0 = {n: np.zeros((n, n)) for n in (6, 7)}
for _j in _JAC0.values():
    _j[0:3, 3:6] = _I3


def rk4_with_jacobian(s: np.ndarray, h: float, k_fixed: float) -> tuple[np.ndarray, np.ndarray]:
    """One RK4 step of the state ``(n,)`` and the exact Jacobian ``(n, n)`` of that step."""
    eye = np.eye(s.shape[0])
    f1, j1 = _field_and_jacobian(s, k_fixed)
    f2, j2 = _field_and_jacobian(s + 0.5 * h * f1, k_fixed)
    f3, j3 = _field_and_jacobian(s + 0.5 * h * f2, k_fixed)
    f4, j4 = _field_and_jacobian(s + h * f3, k_fixed)
    d1 = j1
    d2 = j2 @ (eye + 0.5 * h * d1)
    d3 = j3 @ (eye + 0.5 * h * d2)
    d4 = j4 @ (eye + h * d3)
    s_new = s + (h / 6.0) * (f1 + 2.0 * f2 + 2.0 * f3 + f4)
    return s_new, eye + (h / 6.0) * (d1 + 2.0 * d2 + 2.0 * d3 + d4)


def propagate(s: np.ndarray, dt: float, max_substep: float,
              k_fixed: float) -> tuple[np.ndarray, np.ndarray]:
    """State after ``dt`` s in ``ceil(dt / max_substep)`` equal RK4 substeps, and ``Phi``."""
    n_sub = max(1, math.ceil(dt / max_substep - 1e-9))
    h = dt / n_sub
    phi = None
    for _ in range(n_sub):
        s, j = rk4_with_jacobian(s, h, k_fixed)
        phi = j if phi is None else j @ phi
    return s, phi


def process_noise(dt: float, n: int, accel_psd: float, inv_length_psd: float) -> np.ndarray:
    """Discrete Q ``(n, n)`` of white acceleration (per axis) plus a random walk on k."""
    q = np.zeros((n, n))
    a, b, c = accel_psd * dt**3 / 3.0, accel_psd * dt**2 / 2.0, accel_psd * dt
    for i in range(3):
        q[i, i], q[i, i + 3], q[i + 3, i], q[i + 3, i + 3] = a, b, b, c
    if n == 7:
        q[6, 6] = inv_length_psd * dt
    return q


def fit_initial_state(ts: np.ndarray, ps: np.ndarray, sigma: float
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Least-squares ``p(tau) = p0 + v0 tau + a tau^2 / 2`` per axis, tau = t - t_last.

    Args:
        ts: ``(M,)`` increasing times (s); ps: ``(M, 3)`` positions (m); sigma: per-axis std (m).
    Returns:
        ``(p0, v0)`` at ``t_last`` as a ``(6,)`` vector, its covariance ``(6, 6)``
        (``sigma^2 (A^T A)^-1`` per axis) and the normalised squared residuals ``(M,)``.
    """
    tau = ts - ts[-1]
    a_mat = np.stack((np.ones_like(tau), tau, 0.5 * tau * tau), axis=1)
    ata_inv = np.linalg.inv(a_mat.T @ a_mat)
    coef = ata_inv @ (a_mat.T @ ps)  # (3 terms, 3 axes)
    resid = ps - a_mat @ coef
    cov = np.zeros((6, 6))
    for i in range(3):
        for r, c in ((0, 0), (0, 1), (1, 0), (1, 1)):
            cov[3 * r + i, 3 * c + i] = sigma * sigma * ata_inv[r, c]
    return np.concatenate((coef[0], coef[1])), cov, (resid * resid).sum(1) / (sigma * sigma)


# ----------------------------------------------------------------------------------- filter


@dataclass(frozen=True)
class Intercept:
    """Predicted hitting target; when ``valid`` is False every array/time is NaN."""

    valid: bool
    status: InterceptStatus
    pos_w: np.ndarray  # (3,) m: (x_hit, y_hit, z_target), z_target = band top
    vel_w: np.ndarray  # (3,) m/s, shuttle velocity at the interception
    quat_w: np.ndarray  # (4,) (w, x, y, z): racket frame, local z = -vel/|vel| (as the dataset)
    t_hit: float  # s, absolute, on the clock of update()'s time stamps
    time_to_hit: float  # s, t_hit - t_now (t_now defaults to the filter's time)
    t_state: float = math.nan  # s, time of the filter state the prediction started from


def _no_intercept(status: InterceptStatus, t_state: float = math.nan) -> Intercept:
    nan3 = np.full(3, np.nan)
    return Intercept(False, status, nan3, nan3.copy(), np.full(4, np.nan), math.nan, math.nan,
                     t_state)


@dataclass
class _Window:
    """Last ``maxlen`` measurements ``(t, p, clean)`` (a shift register, as in the batch)."""

    maxlen: int
    items: list = field(default_factory=list)

    def push(self, t: float, p: np.ndarray, clean: bool = True) -> None:
        self.items.append([t, p, clean])
        if len(self.items) > self.maxlen:
            self.items.pop(0)


class ShuttleEKF:
    """One shuttle flight at a time; see the module docstring for the model and the faults.

    Usage::

        ekf = ShuttleEKF.from_config(cfg.ekf)
        ekf.update(t, pos)                   # every mocap frame: t in s, pos (3,) in m
        hit = ekf.predict_intercept(t_now)   # any time; cached until the next update
        if hit.valid: ...                    # hit.pos_w, hit.quat_w, hit.time_to_hit
    """

    def __init__(self, config: EKFConfig | Mapping[str, Any] | None = None) -> None:
        self.cfg = EKFConfig.from_dict(config)
        self._n = self.cfg.dim_x
        self._k0 = 1.0 / self.cfg.length
        self._search = self.cfg.search_params()
        self._sigma_init = math.hypot(self.cfg.meas_std, self.cfg.init_resid_floor)
        self._H = np.zeros((3, self._n))
        self._H[:, :3] = np.eye(3)
        self.kf = ExtendedKalmanFilter(dim_x=self._n, dim_z=3)
        self.kf.R = self.cfg.meas_std ** 2 * np.eye(3)
        self.kf.predict_x = self._predict_x  # the state is propagated by RK4, not F @ x
        self.stats: dict[str, int] = dict.fromkeys(STAT_KEYS, 0)
        self.reset()

    @classmethod
    def from_config(cls, cfg: EKFConfig | Mapping[str, Any] | None) -> ShuttleEKF:
        return cls(cfg)

    # --------------------------------------------------------------------------- state
    def reset(self) -> None:
        """Forget the flight (the counters in :attr:`stats` are kept; zero them yourself)."""
        self._phase = 0  # 0 no flight, 1 collecting the initial fit, 2 tracking
        self._t = math.nan  # time of the filter state / last processed measurement
        self._t_accept = math.nan
        self._t_first = math.nan
        self._win = _Window(self.cfg.init_samples)
        self._rej = _Window(self.cfg.init_samples)
        self._n_rej = 0
        self._t_first_rej = math.nan
        self._cache: Intercept | None = None

    @property
    def initialized(self) -> bool:
        return self._phase == 2

    @property
    def active(self) -> bool:
        """Initialised and ``activation_time`` of flight seen (predictions are served)."""
        return self._phase == 2 and self._t - self._t_first >= self.cfg.activation_time - 1e-9

    @property
    def t(self) -> float:
        """Time (s) of the current state estimate."""
        return self._t

    @property
    def state(self) -> np.ndarray:
        """``(n,)`` copy of the state (p, v[, k])."""
        return self.kf.x[:, 0].copy()

    @property
    def cov(self) -> np.ndarray:
        return self.kf.P.copy()

    @property
    def inv_length(self) -> float:
        return float(self.kf.x[6, 0]) if self._n == 7 else self._k0

    # -------------------------------------------------------------------------- update
    def update(self, t: float, pos: Any) -> MeasStatus:
        """Feed one measurement: time stamp ``t`` (s) and position ``pos`` (3,) in m, world."""
        self.stats["measurements"] += 1
        t = float(t)
        p = np.asarray(pos, dtype=float).reshape(-1)
        if p.shape != (3,):
            raise ValueError(f"pos must hold 3 values (x, y, z) in m, got shape {p.shape}")
        if not (math.isfinite(t) and np.isfinite(p).all()):
            self.stats["nan"] += 1
            return MeasStatus.NAN
        if self._phase > 0:
            if t == self._t:
                self.stats["duplicate"] += 1
                return MeasStatus.DUPLICATE
            if t < self._t:
                self.stats["out_of_order"] += 1
                return MeasStatus.OUT_OF_ORDER
            if t - self._t_accept > self.cfg.reset_gap:
                self.stats["resets"] += 1
                self.reset()
            elif self.cfg.frame_period is not None:
                self.stats["dropped_frames"] += max(0, round((t - self._t)
                                                             / self.cfg.frame_period) - 1)
        self._cache = None
        if self._phase < 2:
            self._add_init(t, p)
            return MeasStatus.INIT
        return self._track(t, p)

    def _add_init(self, t: float, p: np.ndarray) -> None:
        if self._phase == 0:
            self._phase, self._t_first = 1, t
        self._win.push(t, p)
        self._t = self._t_accept = t
        self.stats["init"] += 1
        self._try_fit()

    def _try_fit(self) -> None:
        items = self._win.items
        if len(items) < self._win.maxlen or not all(it[2] for it in items):
            return
        ts = np.array([it[0] for it in items])
        x6, p6, d2 = fit_initial_state(ts, np.stack([it[1] for it in items]), self._sigma_init)
        worst = int(np.argmax(d2))
        if d2[worst] > self.cfg.gate_chi2:
            items[worst][2] = False
            self.stats["outlier"] += 1
            return
        x = np.zeros((self._n, 1))
        cov = np.zeros((self._n, self._n))
        x[:6, 0], cov[:6, :6] = x6, p6
        if self._n == 7:
            x[6, 0], cov[6, 6] = self._k0, self.cfg.inv_length_std ** 2
        self.kf.x, self.kf.P = x, cov
        self._t = float(ts[-1])
        self._phase = 2

    def _predict_x(self, u: Any = 0) -> None:
        self.kf.x = self._x_prior

    def _track(self, t: float, p: np.ndarray) -> MeasStatus:
        dt = t - self._t
        s, phi = propagate(self.kf.x[:, 0], dt, self.cfg.max_substep, self._k0)
        self._x_prior = s.reshape(-1, 1)
        self.kf.F = phi
        self.kf.Q = process_noise(dt, self._n, self.cfg.accel_psd, self.cfg.inv_length_psd)
        self.kf.predict()
        self._t = t
        y = p - s[:3]
        d2 = float(y @ np.linalg.solve(self.kf.P[:3, :3] + self.kf.R, y))
        if d2 > self.cfg.gate_chi2:
            self.stats["outlier"] += 1
            if self._n_rej == 0:
                self._t_first_rej = t
            self._n_rej += 1
            self._rej.push(t, p)
            if self._n_rej >= self.cfg.reinit_after_rejects:
                self._reinit()
                return MeasStatus.REINIT
            return MeasStatus.OUTLIER
        self.kf.update(p.reshape(3, 1), HJacobian=lambda _x: self._H, Hx=lambda x: x[:3])
        if self._n == 7:
            lo, hi = self.cfg.inv_length_bounds
            self.kf.x[6, 0] = min(max(self.kf.x[6, 0], lo), hi)
        self._t_accept = t
        self._n_rej = 0
        self._rej.items.clear()
        self.stats["accepted"] += 1
        return MeasStatus.ACCEPTED

    def _reinit(self) -> None:
        """Restart as a new flight seeded with the rejected measurements."""
        rej, t_first = self._rej.items, self._t_first_rej
        self.stats["reinits"] += 1
        self.reset()
        self._phase, self._t_first = 1, t_first
        for t, p, _ in rej:
            self._win.push(t, p)
        self._t = self._t_accept = self._win.items[-1][0]
        self._try_fit()

    # ---------------------------------------------------------------------- prediction
    def predict_intercept(self, t_now: float | None = None) -> Intercept:
        """Where and when the predicted flight first descends through the band top.

        Never raises for a flight that misses the band: returns ``valid=False`` with the
        reason in ``status`` (``NOT_ACTIVE`` before ``activation_time`` of flight).
        """
        if not self.active:
            return _no_intercept(InterceptStatus.NOT_ACTIVE, self._t)
        if self._cache is None:
            x = self.kf.x[:, 0]
            status, tau, ph, vh = find_intercept((x[0], x[1], x[2]), (x[3], x[4], x[5]),
                                                 self.inv_length, self._search)
            if status != InterceptStatus.OK:
                self._cache = _no_intercept(status, self._t)
            else:
                q = quat_from_z_axis_scalar(-vh[0], -vh[1], -vh[2])
                self._cache = Intercept(True, status, np.array(ph), np.array(vh), np.array(q),
                                        self._t + tau, tau, self._t)
        hit = self._cache
        if hit.valid and t_now is not None:
            return Intercept(True, hit.status, hit.pos_w, hit.vel_w, hit.quat_w, hit.t_hit,
                             hit.t_hit - float(t_now), hit.t_state)
        return hit
