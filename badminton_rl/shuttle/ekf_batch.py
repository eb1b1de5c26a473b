"""Batched shuttle EKF in torch: the maths of :mod:`badminton_rl.shuttle.ekf` over B flights.

Every step of :class:`~badminton_rl.shuttle.ekf.ShuttleEKF` (fault checks, initial fit,
RK4 + Jacobian propagation, chi-square gate, Joseph update, re-initialisation, intercept
search) is done here for ``B`` independent flights at once, on CPU or CUDA, with per-flight
masks instead of branches; ``tests/test_ekf_batch.py`` checks both agree in float64.
Used by ``tools/eval_ekf.py`` (thousands of flights) and usable inside training.

Shapes: state ``x`` ``(B, n)`` with n = 6 (p, v) or 7 (p, v, k = 1/L); covariance
``(B, n, n)``; times ``(B,)`` in s; positions ``(B, 3)`` in m, world frame.
Loops run over RK4 substeps and search steps, never over flights (one host sync each).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import torch

from badminton_rl.shuttle.dynamics import GRAVITY
from badminton_rl.shuttle.ekf import STAT_KEYS, EKFConfig, MeasStatus
from badminton_rl.shuttle.intercept import InterceptStatus, find_intercept_batch

__all__ = ["InterceptBatch", "ShuttleEKFBatch", "propagate_batch"]


@dataclass
class InterceptBatch:
    """Batched :class:`~badminton_rl.shuttle.ekf.Intercept`; NaN where not ``valid``."""

    valid: torch.Tensor  # (B,) bool
    status: torch.Tensor  # (B,) long, InterceptStatus values
    pos_w: torch.Tensor  # (B, 3) m, (x_hit, y_hit, z_target)
    vel_w: torch.Tensor  # (B, 3) m/s
    quat_w: torch.Tensor  # (B, 4) (w, x, y, z), local z = -vel/|vel|
    t_hit: torch.Tensor  # (B,) s, absolute
    time_to_hit: torch.Tensor  # (B,) s, t_hit - t_now (default: each filter's time)


def _field_and_jacobian(s: torch.Tensor, k0: float) -> tuple[torch.Tensor, torch.Tensor]:
    n = s.shape[1]
    v = s[:, 3:6]
    k = (s[:, 6] if n == 7 else torch.full_like(s[:, 0], k0)).reshape(-1, 1)
    sp = v.square().sum(-1, keepdim=True).sqrt()
    f = torch.zeros_like(s)
    f[:, :3] = v
    f[:, 3:6] = -k * sp * v
    f[:, 5] -= GRAVITY
    jac = torch.zeros(s.shape[0], n, n, dtype=s.dtype, device=s.device)
    eye3 = torch.eye(3, dtype=s.dtype, device=s.device)
    jac[:, 0:3, 3:6] = eye3
    sp_safe = torch.where(sp > 0, sp, torch.ones_like(sp)).unsqueeze(-1)
    jac[:, 3:6, 3:6] = -k.unsqueeze(-1) * (sp.unsqueeze(-1) * eye3
                                           + v.unsqueeze(-1) * v.unsqueeze(-2) / sp_safe)
    if n == 7:
        jac[:, 3:6, 6] = -sp * v
    return f, jac


def _rk4_with_jacobian(s: torch.Tensor, h: torch.Tensor,
                       k0: float) -> tuple[torch.Tensor, torch.Tensor]:
    eye = torch.eye(s.shape[1], dtype=s.dtype, device=s.device)
    hc, hm = h.reshape(-1, 1), h.reshape(-1, 1, 1)
    f1, j1 = _field_and_jacobian(s, k0)
    f2, j2 = _field_and_jacobian(s + 0.5 * hc * f1, k0)
    f3, j3 = _field_and_jacobian(s + 0.5 * hc * f2, k0)
    f4, j4 = _field_and_jacobian(s + hc * f3, k0)
    d2 = j2 @ (eye + 0.5 * hm * j1)
    d3 = j3 @ (eye + 0.5 * hm * d2)
    d4 = j4 @ (eye + hm * d3)
    return (s + (hc / 6.0) * (f1 + 2.0 * f2 + 2.0 * f3 + f4),
            eye + (hm / 6.0) * (j1 + 2.0 * d2 + 2.0 * d3 + d4))


def propagate_batch(s: torch.Tensor, dt: torch.Tensor, max_substep: float,
                    k0: float) -> tuple[torch.Tensor, torch.Tensor]:
    """:func:`badminton_rl.shuttle.ekf.propagate` per flight (``dt`` ``(B,)``; 0 = identity)."""
    n_sub = torch.ceil(dt / max_substep - 1e-9).clamp_min(1)
    h_all = dt / n_sub
    phi = torch.eye(s.shape[1], dtype=s.dtype, device=s.device).expand(s.shape[0], -1, -1)
    for i in range(int(n_sub.max())):
        h = torch.where(n_sub > i, h_all, torch.zeros_like(h_all))  # h = 0: exact identity
        s, j = _rk4_with_jacobian(s, h, k0)
        phi = j @ phi
    return s, phi


class ShuttleEKFBatch:
    """``B`` independent :class:`~badminton_rl.shuttle.ekf.ShuttleEKF` filters.

    Each :meth:`update` call takes one measurement per flight (``mask`` selects who has one).
    """

    def __init__(self, batch_size: int, config: EKFConfig | Mapping[str, Any] | None = None,
                 device: str | torch.device = "cpu", dtype: torch.dtype = torch.float64) -> None:
        if batch_size < 1:
            raise ValueError(f"batch_size must be >= 1, got {batch_size}")
        self.cfg = EKFConfig.from_dict(config)
        self.B, self.n, self.M = batch_size, self.cfg.dim_x, self.cfg.init_samples
        self.device, self.dtype = torch.device(device), dtype
        self._k0 = 1.0 / self.cfg.length
        self._search = self.cfg.search_params()
        self._sigma_init = math.hypot(self.cfg.meas_std, self.cfg.init_resid_floor)
        z = {"dtype": dtype, "device": self.device}
        B, n, M = self.B, self.n, self.M
        self.x = torch.zeros(B, n, **z)
        self.P = torch.eye(n, **z).repeat(B, 1, 1)
        self.phase = torch.zeros(B, dtype=torch.long, device=self.device)
        self.t = torch.full((B,), math.nan, **z)
        self.t_accept, self.t_first, self.t_first_rej = self.t.clone(), self.t.clone(), \
            self.t.clone()
        self.ibuf, self.rbuf = torch.zeros(B, M, 4, **z), torch.zeros(B, M, 4, **z)
        self.iw = torch.zeros(B, M, dtype=torch.bool, device=self.device)
        self.rw = self.iw.clone()
        self.n_rej = torch.zeros(B, dtype=torch.long, device=self.device)
        self._R = self.cfg.meas_std ** 2 * torch.eye(3, **z)
        self.stats = {k: torch.zeros(B, dtype=torch.long, device=self.device)
                      for k in STAT_KEYS}

    @classmethod
    def from_config(cls, cfg: EKFConfig | Mapping[str, Any] | None, batch_size: int,
                    device: str | torch.device = "cpu",
                    dtype: torch.dtype = torch.float64) -> ShuttleEKFBatch:
        return cls(batch_size, cfg, device, dtype)

    def reset(self, ids: torch.Tensor | None = None) -> None:
        """Forget the flights in ``ids`` (bool mask or indices; all when None)."""
        rows = torch.ones(self.B, dtype=torch.bool, device=self.device) if ids is None else ids
        if rows.dtype != torch.bool:
            rows = torch.zeros(self.B, dtype=torch.bool, device=self.device).index_fill_(
                0, rows.to(self.device), True)
        self._reset_rows(rows)

    def _reset_rows(self, rows: torch.Tensor) -> None:
        self.phase[rows] = 0
        for name in ("t", "t_accept", "t_first", "t_first_rej"):
            getattr(self, name)[rows] = math.nan
        self.iw[rows], self.rw[rows], self.n_rej[rows] = False, False, 0

    @property
    def initialized(self) -> torch.Tensor:
        return self.phase == 2

    @property
    def active(self) -> torch.Tensor:
        """``(B,)`` bool: initialised and ``activation_time`` of flight seen."""
        return (self.phase == 2) & (self.t - self.t_first >= self.cfg.activation_time - 1e-9)

    @property
    def inv_length(self) -> torch.Tensor:
        return self.x[:, 6] if self.n == 7 else torch.full_like(self.x[:, 0], self._k0)

    # ----------------------------------------------------------------------------- update
    def update(self, t: torch.Tensor, pos: torch.Tensor,
               mask: torch.Tensor | None = None) -> torch.Tensor:
        """One measurement per flight: ``t`` ``(B,)`` s, ``pos`` ``(B, 3)`` m.

        Returns ``(B,)`` long :class:`~badminton_rl.shuttle.ekf.MeasStatus` codes.
        """
        B, st = self.B, self.stats
        t = torch.as_tensor(t, dtype=self.dtype, device=self.device).reshape(B)
        pos = torch.as_tensor(pos, dtype=self.dtype, device=self.device)
        if pos.shape != (B, 3):
            raise ValueError(f"pos must be ({B}, 3) in m, got {tuple(pos.shape)}")
        use = (torch.ones(B, dtype=torch.bool, device=self.device) if mask is None
               else mask.to(self.device, torch.bool).reshape(B))
        code = torch.full((B,), int(MeasStatus.SKIPPED), dtype=torch.long, device=self.device)
        st["measurements"] += use
        nan = use & ~(torch.isfinite(t) & torch.isfinite(pos).all(-1))
        live = use & ~nan & (self.phase > 0)
        dup, ooo = live & (t == self.t), live & (t < self.t)
        for name, m, c in (("nan", nan, MeasStatus.NAN), ("duplicate", dup, MeasStatus.DUPLICATE),
                           ("out_of_order", ooo, MeasStatus.OUT_OF_ORDER)):
            st[name] += m
            code[m] = c
        ok = use & ~nan & ~dup & ~ooo
        gap = ok & (self.phase > 0) & (t - self.t_accept > self.cfg.reset_gap)
        if self.cfg.frame_period is not None:
            cont = ok & (self.phase > 0) & ~gap
            n_drop = (torch.round((t - self.t) / self.cfg.frame_period) - 1).clamp_min(0)
            st["dropped_frames"] += torch.where(cont, n_drop, torch.zeros_like(n_drop)).long()
        st["resets"] += gap
        self._reset_rows(gap)
        to_init = ok & (self.phase < 2)
        track = ok & (self.phase == 2)
        if bool(track.any()):
            self._track(t, pos, track, code)
        # initialisation phase: shift the measurement into the window
        new = to_init & (self.phase == 0)
        self.t_first = torch.where(new, t, self.t_first)
        self.phase[to_init] = 1
        meas = torch.cat((t.unsqueeze(-1), pos), -1).unsqueeze(1)
        m3 = to_init.reshape(B, 1, 1)
        self.ibuf = torch.where(m3, torch.cat((self.ibuf[:, 1:], meas), 1), self.ibuf)
        self.iw = torch.where(to_init.unsqueeze(-1), torch.cat(
            (self.iw[:, 1:], torch.ones_like(self.iw[:, :1])), 1), self.iw)
        self.t = torch.where(to_init, t, self.t)
        self.t_accept = torch.where(to_init, t, self.t_accept)
        st["init"] += to_init
        code[to_init] = MeasStatus.INIT
        self._try_fit((self.phase == 1) & self.iw.all(-1))
        return code

    def _track(self, t: torch.Tensor, pos: torch.Tensor, track: torch.Tensor,
               code: torch.Tensor) -> None:
        cfg, B, n, st = self.cfg, self.B, self.n, self.stats
        dt = torch.where(track, t - self.t, torch.zeros_like(t))
        x_pred, phi = propagate_batch(self.x, dt, cfg.max_substep, self._k0)
        P_pred = phi @ self.P @ phi.transpose(1, 2) + self._process_noise(dt)
        y = pos - x_pred[:, :3]
        S = P_pred[:, :3, :3] + self._R
        S_inv = torch.linalg.inv(torch.where(track.reshape(B, 1, 1), S, self._R.expand_as(S)))
        d2 = (y.unsqueeze(1) @ S_inv @ y.unsqueeze(-1)).reshape(B)
        acc = track & (d2 <= cfg.gate_chi2)
        rej = track & ~acc
        K = P_pred[:, :, :3] @ S_inv  # (B, n, 3)
        x_upd = x_pred + (K @ y.unsqueeze(-1)).squeeze(-1)
        H = torch.zeros(3, n, dtype=self.dtype, device=self.device)
        H[:, :3] = torch.eye(3, dtype=self.dtype, device=self.device)
        ikh = torch.eye(n, dtype=self.dtype, device=self.device) - K @ H
        P_upd = ikh @ P_pred @ ikh.transpose(1, 2) + K @ self._R @ K.transpose(1, 2)
        if n == 7:
            lo, hi = cfg.inv_length_bounds
            x_upd[:, 6] = x_upd[:, 6].clamp(lo, hi)
        a2, t2 = acc.reshape(B, 1), track.reshape(B, 1)
        self.x = torch.where(a2, x_upd, torch.where(t2, x_pred, self.x))
        self.P = torch.where(a2.unsqueeze(-1), P_upd, torch.where(t2.unsqueeze(-1), P_pred, self.P))
        self.t = torch.where(track, t, self.t)
        self.t_accept = torch.where(acc, t, self.t_accept)
        st["accepted"] += acc
        st["outlier"] += rej
        code[acc], code[rej] = MeasStatus.ACCEPTED, MeasStatus.OUTLIER
        # consecutive rejections: remember them, restart from them after reinit_after_rejects
        self.t_first_rej = torch.where(rej & (self.n_rej == 0), t, self.t_first_rej)
        self.n_rej = torch.where(acc, torch.zeros_like(self.n_rej), self.n_rej + rej.long())
        meas = torch.cat((t.unsqueeze(-1), pos), -1).unsqueeze(1)
        self.rbuf = torch.where(rej.reshape(B, 1, 1), torch.cat((self.rbuf[:, 1:], meas), 1),
                                self.rbuf)
        shifted = torch.cat((self.rw[:, 1:], torch.ones_like(self.rw[:, :1])), 1)
        self.rw = torch.where(rej.unsqueeze(-1), shifted, self.rw) & ~acc.unsqueeze(-1)
        reinit = rej & (self.n_rej >= cfg.reinit_after_rejects)
        if bool(reinit.any()):
            st["reinits"] += reinit
            code[reinit] = MeasStatus.REINIT
            t_first, rbuf, rw = self.t_first_rej.clone(), self.rbuf.clone(), self.rw.clone()
            self._reset_rows(reinit)
            self.phase[reinit] = 1
            self.t_first = torch.where(reinit, t_first, self.t_first)
            self.ibuf = torch.where(reinit.reshape(B, 1, 1), rbuf, self.ibuf)
            self.iw = torch.where(reinit.unsqueeze(-1), rw, self.iw)
            self.t = torch.where(reinit, t, self.t)
            self.t_accept = torch.where(reinit, t, self.t_accept)

    def _process_noise(self, dt: torch.Tensor) -> torch.Tensor:
        cfg = self.cfg
        q = torch.zeros(self.B, self.n, self.n, dtype=self.dtype, device=self.device)
        a, b, c = cfg.accel_psd * dt**3 / 3.0, cfg.accel_psd * dt**2 / 2.0, cfg.accel_psd * dt
        for i in range(3):
            q[:, i, i], q[:, i, i + 3], q[:, i + 3, i], q[:, i + 3, i + 3] = a, b, b, c
        if self.n == 7:
            q[:, 6, 6] = cfg.inv_length_psd * dt
        return q

    def _try_fit(self, rows: torch.Tensor) -> None:
        """:func:`badminton_rl.shuttle.ekf.fit_initial_state` on the full, clean windows."""
        idx = rows.nonzero().squeeze(-1)
        if idx.numel() == 0:
            return
        buf = self.ibuf[idx]
        tau = buf[:, :, 0] - buf[:, -1:, 0]
        A = torch.stack((torch.ones_like(tau), tau, 0.5 * tau * tau), -1)  # (b, M, 3)
        ata_inv = torch.linalg.inv(A.transpose(1, 2) @ A)
        coef = ata_inv @ (A.transpose(1, 2) @ buf[:, :, 1:])  # (b, 3 terms, 3 axes)
        sig2 = self._sigma_init ** 2
        d2 = (buf[:, :, 1:] - A @ coef).square().sum(-1) / sig2
        worst = d2.argmax(-1)
        bad = d2.gather(1, worst.unsqueeze(-1)).squeeze(-1) > self.cfg.gate_chi2
        if bool(bad.any()):
            self.iw[idx[bad], worst[bad]] = False
            self.stats["outlier"][idx[bad]] += 1
        good, g = idx[~bad], ~bad
        if good.numel() == 0:
            return
        b, n = good.numel(), self.n
        x = torch.zeros(b, n, dtype=self.dtype, device=self.device)
        x[:, :3], x[:, 3:6] = coef[g, 0], coef[g, 1]
        P = torch.zeros(b, n, n, dtype=self.dtype, device=self.device)
        eye3 = torch.eye(3, dtype=self.dtype, device=self.device)
        ai = ata_inv[g]
        for r in range(2):
            for c in range(2):
                P[:, 3 * r:3 * r + 3, 3 * c:3 * c + 3] = sig2 * ai[:, r, c].reshape(-1, 1, 1) * eye3
        if n == 7:
            x[:, 6], P[:, 6, 6] = self._k0, self.cfg.inv_length_std ** 2
        self.x[good], self.P[good] = x, P
        self.t[good] = buf[g, -1, 0]
        self.phase[good] = 2

    # ------------------------------------------------------------------------- prediction
    def predict_intercept(self, t_now: torch.Tensor | float | None = None) -> InterceptBatch:
        """:meth:`ShuttleEKF.predict_intercept` for every flight (``NOT_ACTIVE`` rows NaN)."""
        B, z = self.B, {"dtype": self.dtype, "device": self.device}
        status = torch.full((B,), int(InterceptStatus.NOT_ACTIVE), dtype=torch.long,
                            device=self.device)
        pos, vel = torch.full((B, 3), math.nan, **z), torch.full((B, 3), math.nan, **z)
        quat, tau = torch.full((B, 4), math.nan, **z), torch.full((B,), math.nan, **z)
        idx = self.active.nonzero().squeeze(-1)
        if idx.numel():
            x = self.x[idx]
            r = find_intercept_batch(x[:, :3], x[:, 3:6], self.inv_length[idx], self._search)
            status[idx], pos[idx], vel[idx], quat[idx], tau[idx] = (r.status, r.pos_w, r.vel_w,
                                                                   r.quat_w, r.tau)
        t_hit = self.t + tau
        ref = self.t if t_now is None else torch.as_tensor(t_now, **z)
        return InterceptBatch(valid=status == InterceptStatus.OK, status=status, pos_w=pos,
                              vel_w=vel, quat_w=quat, t_hit=t_hit, time_to_hit=t_hit - ref)
