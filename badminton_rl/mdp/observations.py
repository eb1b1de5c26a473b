"""Observation terms, the actor's history, noise, and the layout the deploy loop re-uses.

Actor, ``target_known`` (87-D, after the paper's network figure), in this order:

==========================  ===  ===========================================================
term                        dim  definition
==========================  ===  ===========================================================
base_lin_vel_b               3   pelvis linear velocity, base frame (mocap in deployment)
target_xy_err_w              2   target xy - base xy, world frame
base_ang_vel_b               3   IMU gyro, base frame
projected_gravity_b          3   unit gravity in the base frame
base_yaw                     1   heading about world z (0 = facing the net, +x)
joint_pos_rel               21   q - q_home, joint order of ``robot_spec.JOINT_NAMES``
joint_vel                   21   qd
prev_actions                21   the raw action applied in the last step
racket_pos_err_w             3   target position - racket centre, world frame
racket_quat_w                4   racket orientation (w, x, y, z), sign fixed to w >= 0
target_quat_w                4   target racket orientation, w >= 0
time_to_hit                  1   s until the active target's instant (held at ``obs.time_to_hit_floor``)
==========================  ===  ===========================================================

``prediction_free`` drops ``target_xy_err_w``, ``racket_pos_err_w``, ``target_quat_w`` and
``time_to_hit`` (10) and appends ``shuttle_pos_hist_w`` (18): the active flight's world
position now and at the five previous 50 Hz frames, newest first -> 95-D.

History (both variants): frames of ``[joint_pos_rel, joint_vel, prev_actions]`` (63 values,
with the same noise as the current frame). The paper states 1470 history features for "5 + 20
frames", which matches no whole number of 63-value frames; we keep a short history of
``short_history`` frames (default 5, the newest) and a long one of ``long_history`` frames
(default 20) taken every ``long_stride`` steps (default 1), newest first, both config values:
the default adds 25 x 63 = 1575 features, so the actor input is 87 + 1575 = 1662.

Critic (privileged, noise-free, no history): the ``target_known`` terms, plus racket linear
velocity (3), the next hitting time (1) (the active one is already in), the next target's
position (3) and orientation (4), the number of targets left (1), base height (1) and the two
foot contacts (2): 87 + 15 = 102-D.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import torch

from badminton_rl.mdp.state import MdpState

VARIANTS = ("target_known", "prediction_free")


def _canon(q: torch.Tensor) -> torch.Tensor:
    return q * torch.where(q[..., :1] < 0, -1.0, 1.0)


# name -> (dim, function of the state); ``shuttle`` terms take the history tensor instead
_TERMS: dict[str, tuple[int, Callable[[MdpState], torch.Tensor]]] = {
    "base_lin_vel_b": (3, lambda s: s.robot.base_lin_vel_b),
    "target_xy_err_w": (2, lambda s: s.target.pos_w[:, :2] - s.robot.base_pos_w[:, :2]),
    "base_ang_vel_b": (3, lambda s: s.robot.base_ang_vel_b),
    "projected_gravity_b": (3, lambda s: s.robot.projected_gravity_b),
    "base_yaw": (1, lambda s: s.robot.base_yaw.unsqueeze(-1)),
    "joint_pos_rel": (21, lambda s: s.robot.joint_pos - s.info.default_joint_pos),
    "joint_vel": (21, lambda s: s.robot.joint_vel),
    "prev_actions": (21, lambda s: s.robot.actions),
    "racket_pos_err_w": (3, lambda s: s.target.pos_w - s.racket.pos_w),
    "racket_quat_w": (4, lambda s: _canon(s.racket.quat_w)),
    "target_quat_w": (4, lambda s: _canon(s.target.quat_w)),
    "time_to_hit": (1, lambda s: s.target.time_to_hit.unsqueeze(-1)),
    # critic-only
    "racket_lin_vel_w": (3, lambda s: s.racket.lin_vel_w),
    "next_time_to_hit": (1, lambda s: s.target.next_time_to_hit.unsqueeze(-1)),
    "next_target_pos_w": (3, lambda s: s.target.next_pos_w),
    "next_target_quat_w": (4, lambda s: _canon(s.target.next_quat_w)),
    "targets_left": (1, lambda s: s.target.targets_left.float().unsqueeze(-1)),
    "base_height": (1, lambda s: s.robot.base_pos_w[:, 2:3]),
    "feet_contact": (2, lambda s: s.feet.contact.float()),
}

TARGET_KNOWN = ["base_lin_vel_b", "target_xy_err_w", "base_ang_vel_b", "projected_gravity_b",
                "base_yaw", "joint_pos_rel", "joint_vel", "prev_actions", "racket_pos_err_w",
                "racket_quat_w", "target_quat_w", "time_to_hit"]
_TARGET_TERMS = ("target_xy_err_w", "racket_pos_err_w", "target_quat_w", "time_to_hit")
PREDICTION_FREE = [t for t in TARGET_KNOWN if t not in _TARGET_TERMS]
CRITIC_EXTRA = ["racket_lin_vel_w", "next_time_to_hit", "next_target_pos_w",
                "next_target_quat_w", "targets_left", "base_height", "feet_contact"]
HISTORY_TERMS = ["joint_pos_rel", "joint_vel", "prev_actions"]
SHUTTLE_TERM = "shuttle_pos_hist_w"
# term -> noise key of ObsNoise
NOISY = {"joint_pos_rel": "dof_pos", "joint_vel": "dof_vel", "base_lin_vel_b": "lin_vel",
         "base_ang_vel_b": "ang_vel", "projected_gravity_b": "gravity"}


@dataclass
class ObsNoise:
    """Uniform noise half-widths (the paper's Table IV), applied when the stage enables noise."""

    dof_pos: float = 0.05
    dof_vel: float = 0.2
    lin_vel: float = 0.2
    ang_vel: float = 0.1
    gravity: float = 0.1


@dataclass
class ObsConfig:
    variant: str = "target_known"
    short_history: int = 5
    long_history: int = 20
    long_stride: int = 1
    shuttle_frames: int = 6
    clip: float = 100.0
    noise: ObsNoise = field(default_factory=ObsNoise)
    # the actor's time_to_hit is held at this floor (s) once it is that far past the episode's
    # last instant (only there does it run negative), so the policy cannot count down to the
    # time-out and time a fall to land after it; None: not held (the critic always sees it all)
    time_to_hit_floor: float | None = -0.5

    def validate(self, where: str = "obs") -> None:
        if self.variant not in VARIANTS:
            raise ValueError(f"{where}.variant: unknown observation variant {self.variant!r}; "
                             f"valid: {list(VARIANTS)}")
        if self.short_history < 0 or self.long_history < 0 or self.long_stride < 1:
            raise ValueError(f"{where}: history lengths must be >= 0 and long_stride >= 1")
        if self.shuttle_frames < 1:
            raise ValueError(f"{where}.shuttle_frames must be >= 1")
        if self.time_to_hit_floor is not None and not self.time_to_hit_floor <= 0.0:
            raise ValueError(f"{where}.time_to_hit_floor must be <= 0 (s) or null, "
                             f"got {self.time_to_hit_floor}")

    @property
    def actor_terms(self) -> list[str]:
        return TARGET_KNOWN if self.variant == "target_known" else PREDICTION_FREE

    @property
    def history_len(self) -> int:
        """Frames kept in the ring buffer (enough for both histories)."""
        return max(self.short_history, (self.long_history - 1) * self.long_stride + 1, 1)


def term_dim(name: str, cfg: ObsConfig) -> int:
    return 3 * cfg.shuttle_frames if name == SHUTTLE_TERM else _TERMS[name][0]


def actor_layout(cfg: ObsConfig) -> list[tuple[str, int]]:
    """``[(name, dim), ...]`` of the actor vector, history blocks included, in order."""
    frame = sum(_TERMS[t][0] for t in HISTORY_TERMS)
    lay = [(t, _TERMS[t][0]) for t in cfg.actor_terms]
    if cfg.variant == "prediction_free":
        lay.append((SHUTTLE_TERM, term_dim(SHUTTLE_TERM, cfg)))
    if cfg.short_history:
        lay.append((f"short_history[{cfg.short_history}x{'+'.join(HISTORY_TERMS)}]",
                    cfg.short_history * frame))
    if cfg.long_history:
        name = f"long_history[{cfg.long_history}x{'+'.join(HISTORY_TERMS)},stride={cfg.long_stride}]"
        lay.append((name, cfg.long_history * frame))
    return lay


def critic_layout() -> list[tuple[str, int]]:
    return [(t, _TERMS[t][0]) for t in TARGET_KNOWN + CRITIC_EXTRA]


def compute_terms(s: MdpState, names: list[str]) -> dict[str, torch.Tensor]:
    """Noise-free value of each named term, ``(N, dim)``."""
    return {n: _TERMS[n][1](s) for n in names}


def add_noise(terms: dict[str, torch.Tensor], noise: ObsNoise,
              generator: torch.Generator | None = None) -> dict[str, torch.Tensor]:
    out = dict(terms)
    for name, key in NOISY.items():
        if name in out:
            x = out[name]
            u = torch.rand(x.shape, device=x.device, generator=generator) * 2.0 - 1.0
            out[name] = x + u * getattr(noise, key)
    return out


class ObservationBuilder:
    """Builds the ``policy`` and ``critic`` vectors and keeps the actor's joint history."""

    def __init__(self, cfg: ObsConfig, num_envs: int, device: torch.device | str):
        cfg.validate()
        self.cfg = cfg
        self.frame_dim = sum(_TERMS[t][0] for t in HISTORY_TERMS)
        self.history = torch.zeros(num_envs, cfg.history_len, self.frame_dim, device=device)
        self.num_actor = sum(d for _, d in actor_layout(cfg))
        self.num_critic = sum(d for _, d in critic_layout())
        stride = cfg.long_stride
        self._long_idx = torch.arange(cfg.long_history, device=device) * stride
        # where in the actor terms time_to_hit is held at its floor (None: not held)
        terms = cfg.actor_terms
        self._floor_at = (terms.index("time_to_hit") if cfg.time_to_hit_floor is not None
                          and "time_to_hit" in terms else None)

    def reset_history(self, mask: torch.Tensor, frame: torch.Tensor) -> None:
        """Fill the history of masked worlds with ``frame`` ``(N, 63)`` (no stale past)."""
        m = mask.view(-1, 1, 1)
        self.history.copy_(torch.where(m, frame.unsqueeze(1).expand_as(self.history),
                                       self.history))

    def push(self, frame: torch.Tensor) -> None:
        self.history[:, 1:] = self.history[:, :-1].clone()
        self.history[:, 0] = frame

    def frame(self, terms: dict[str, torch.Tensor]) -> torch.Tensor:
        return torch.cat([terms[t] for t in HISTORY_TERMS], dim=-1)

    def actor(self, terms: dict[str, torch.Tensor], shuttle_hist: torch.Tensor | None
              ) -> torch.Tensor:
        """Actor vector from (possibly noisy) current terms and the history (already pushed)."""
        parts = [terms[t] for t in self.cfg.actor_terms]
        if self._floor_at is not None:
            parts[self._floor_at] = parts[self._floor_at].clamp_min(self.cfg.time_to_hit_floor)
        if self.cfg.variant == "prediction_free":
            if shuttle_hist is None:
                raise ValueError("prediction_free observations need the shuttle history")
            parts.append(shuttle_hist.reshape(shuttle_hist.shape[0], -1))
        n = self.history.shape[0]
        if self.cfg.short_history:
            parts.append(self.history[:, : self.cfg.short_history].reshape(n, -1))
        if self.cfg.long_history:
            parts.append(self.history[:, self._long_idx].reshape(n, -1))
        return torch.cat(parts, dim=-1).clamp(-self.cfg.clip, self.cfg.clip)

    def critic(self, s: MdpState) -> torch.Tensor:
        names = TARGET_KNOWN + CRITIC_EXTRA
        terms = compute_terms(s, names)
        return torch.cat([terms[t] for t in names], dim=-1).clamp(-self.cfg.clip, self.cfg.clip)
