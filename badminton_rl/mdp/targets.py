"""The episode's hit schedule: six targets drawn from the flight dataset, and their clock.

Each episode draws ``num_targets`` flights. Flight ``k`` is launched when the instant of flight
``k - 1`` passes (flight 0 after a start delay), and its scheduled hit instant follows after the
flight's own time to interception (0.8-1.4 s for most flights), so between two hits the robot
has exactly that lead time to recover and reposition. The episode ends ``recovery_s`` after the
last instant: a fixed time, or one drawn per episode from a range, so that a policy cannot know
when the time-out comes and lunge into a fall that would complete only after it.

Times are kept as integer control steps. A flight's time to interception is rounded to the
control grid (20 ms), so the scheduled instant is exactly one control step and the hit is
judged at the state the policy produced, not interpolated; the target pose is the dataset's.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from badminton_rl.mdp.state import NO_PREVIOUS_HIT_S, TargetState
from badminton_rl.shuttle.dataset import TargetDataset

REQUIRED_FIELDS = ("hit_pos", "hit_quat", "hit_time")
FLIGHT_FIELDS = ("flight_pos", "flight_len")


@dataclass
class ScheduleConfig:
    num_targets: int = 6
    # s after the last instant before the episode times out: a number, or [low, high] for one
    # drawn uniformly per episode (on the control grid)
    recovery_s: float | tuple[float, float] = (1.0, 2.0)
    start_delay_s: tuple[float, float] = (0.0, 0.5)  # s before the first launch, uniform
    # Fast moves, drawn more often (0: the dataset's own mix). Each of targets 2..K is, with
    # probability ``fast_move_share``, the first of ``fast_move_candidates`` uniform draws whose
    # move from the previous target asks at least ``fast_move_speed`` m/s (its horizontal
    # distance over the flight's time to interception), or the fastest of them if none does.
    fast_move_share: float = 0.0
    fast_move_speed: float = 0.75
    fast_move_candidates: int = 8

    def recovery_range(self) -> tuple[float, float]:
        r = self.recovery_s
        if isinstance(r, (int, float)):
            return float(r), float(r)
        lo, hi = r
        return float(lo), float(hi)

    def validate(self, where: str = "env.schedule") -> None:
        if self.num_targets < 1:
            raise ValueError(f"{where}.num_targets must be >= 1, got {self.num_targets}")
        try:
            lo, hi = self.recovery_range()
        except (TypeError, ValueError):
            raise ValueError(f"{where}.recovery_s must be a number or [low, high], "
                             f"got {self.recovery_s!r}") from None
        if lo < 0 or hi < lo:
            raise ValueError(f"{where}.recovery_s must be 0 <= low <= high, got {lo, hi}")
        lo, hi = self.start_delay_s
        if lo < 0 or hi < lo:
            raise ValueError(f"{where}.start_delay_s must be 0 <= low <= high, got {lo, hi}")
        if not 0.0 <= self.fast_move_share <= 1.0:
            raise ValueError(f"{where}.fast_move_share must be in [0, 1], "
                             f"got {self.fast_move_share}")
        if self.fast_move_speed <= 0:
            raise ValueError(f"{where}.fast_move_speed must be > 0 m/s, "
                             f"got {self.fast_move_speed}")
        if self.fast_move_candidates < 1:
            raise ValueError(f"{where}.fast_move_candidates must be >= 1, "
                             f"got {self.fast_move_candidates}")


class TargetSchedule:
    def __init__(self, dataset: TargetDataset, num_envs: int, dt: float, cfg: ScheduleConfig,
                 device: torch.device | str, need_flights: bool = False):
        cfg.validate()
        missing = [f for f in REQUIRED_FIELDS + (FLIGHT_FIELDS if need_flights else ())
                   if getattr(dataset, f, None) is None]
        if missing:
            raise ValueError(f"target dataset lacks field(s) {missing} needed by this env "
                             "(regenerate it with tools/gen_trajectories.py)")
        if len(dataset) == 0:
            raise ValueError("target dataset is empty")
        self.ds = dataset.to(device)
        self.cfg, self.dt, self.n, self.k_max = cfg, dt, num_envs, cfg.num_targets
        self.device = device
        self.flight_steps = torch.round(self.ds.hit_time / dt).long().clamp_min(1)
        K = self.k_max
        self.idx = torch.zeros(num_envs, K, dtype=torch.long, device=device)
        self.hit_step = torch.zeros(num_envs, K, dtype=torch.long, device=device)
        self.launch_step = torch.zeros(num_envs, K, dtype=torch.long, device=device)
        self.active = torch.zeros(num_envs, dtype=torch.long, device=device)
        self.end_step = torch.zeros(num_envs, dtype=torch.long, device=device)
        lo, hi = cfg.recovery_range()
        self.recovery_steps_range = (round(lo / dt), round(hi / dt))
        self._arange = torch.arange(num_envs, device=device)

    @property
    def recovery_steps(self) -> int:
        """The longest recovery in steps (what the env's episode length is sized by)."""
        return self.recovery_steps_range[1]

    # ------------------------------------------------------------------ sampling
    def resample(self, mask: torch.Tensor, generator: torch.Generator | None = None) -> None:
        """Draw a fresh schedule for the worlds in ``mask`` (their episode clock restarts at 0)."""
        n, K = self.n, self.k_max
        idx = torch.randint(0, len(self.ds), (n, K), device=self.device, generator=generator)
        if self.cfg.fast_move_share > 0:  # 0 draws nothing more: the random stream is unchanged
            idx = self._favour_fast_moves(idx, generator)
        steps = self.flight_steps[idx]  # (n, K)
        lo, hi = self.cfg.start_delay_s
        delay = torch.rand(n, device=self.device, generator=generator) * (hi - lo) + lo
        delay = torch.round(delay / self.dt).long()
        hit = delay.unsqueeze(-1) + torch.cumsum(steps, dim=-1)
        launch = hit - steps
        r_lo, r_hi = self.recovery_steps_range
        if r_lo == r_hi:  # no draw: a fixed recovery leaves the random stream as it was
            recovery = r_lo
        else:
            recovery = torch.randint(r_lo, r_hi + 1, (n,), device=self.device,
                                     generator=generator)
        m = mask.unsqueeze(-1)
        self.idx.copy_(torch.where(m, idx, self.idx))
        self.hit_step.copy_(torch.where(m, hit, self.hit_step))
        self.launch_step.copy_(torch.where(m, launch, self.launch_step))
        self.active.masked_fill_(mask, 0)
        self.end_step.copy_(torch.where(mask, hit[:, -1] + recovery, self.end_step))

    def move_speed(self, prev: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
        """The speed (m/s) the move from target ``prev`` to target ``idx`` asks: their horizontal
        distance over the time between the two instants (flight ``idx``'s time to interception)."""
        xy = self.ds.hit_pos[..., :2]
        return (xy[idx] - xy[prev]).norm(dim=-1) / (self.flight_steps[idx].float() * self.dt)

    def _favour_fast_moves(self, idx: torch.Tensor, generator: torch.Generator | None
                           ) -> torch.Tensor:
        """``idx`` (n, K) with some of targets 2..K redrawn as fast moves (ScheduleConfig)."""
        cfg, (n, K), m = self.cfg, idx.shape, self.cfg.fast_move_candidates
        favour = torch.rand(n, K, device=self.device, generator=generator) < cfg.fast_move_share
        cand = torch.randint(0, len(self.ds), (n, K, m), device=self.device, generator=generator)
        idx = idx.clone()
        for k in range(1, K):  # in order: each move starts where the previous draw ended
            speed = self.move_speed(idx[:, k - 1 : k].expand(n, m), cand[:, k])  # (n, m)
            fast = speed >= cfg.fast_move_speed
            pick = torch.where(fast.any(-1), fast.int().argmax(-1), speed.argmax(-1))
            chosen = cand[:, k].gather(1, pick.unsqueeze(-1)).squeeze(-1)
            idx[:, k] = torch.where(favour[:, k], chosen, idx[:, k])
        return idx

    def skip_ahead(self, first: torch.Tensor) -> None:
        """Start each world's current episode at its target ``first`` (N,) in ``[0, K)``.

        The flights before it are dropped and the world's clock is shifted so that flight
        ``first`` launches at step 0, as if the previous instant had just passed there; the
        rest of the schedule keeps its spacing and the episode ends its drawn recovery after the
        last instant as usual. ``first == 0`` leaves a world unchanged. Call it only while the
        worlds are at episode step 0 (right after :meth:`resample`).
        """
        k = first.to(self.active).clamp(0, self.k_max - 1)
        prev = self.hit_step[self._arange, (k - 1).clamp_min(0)]
        offset = torch.where(k > 0, prev, torch.zeros_like(prev))
        self.hit_step.sub_(offset.unsqueeze(-1))
        self.launch_step.sub_(offset.unsqueeze(-1))
        self.end_step.sub_(offset)
        self.active.copy_(k)

    # ------------------------------------------------------------------ per step
    def _gather(self, field: torch.Tensor, k: torch.Tensor) -> torch.Tensor:
        return field[self.idx[self._arange, k]]

    def state(self, step: torch.Tensor) -> TargetState:
        """Target state at episode step ``step`` (N,) (the step just simulated)."""
        k = self.active
        k_next = (k + 1).clamp_max(self.k_max - 1)
        hit_step = self.hit_step[self._arange, k]
        next_hit = self.hit_step[self._arange, k_next]
        has_next = k + 1 < self.k_max
        prev_hit = self.hit_step[self._arange, (k - 1).clamp_min(0)]
        since = torch.where(k > 0, (step - prev_hit).float() * self.dt, NO_PREVIOUS_HIT_S)
        return TargetState(
            pos_w=self._gather(self.ds.hit_pos, k),
            quat_w=self._gather(self.ds.hit_quat, k),
            time_to_hit=(hit_step - step).float() * self.dt,
            hit_now=hit_step == step,
            targets_left=self.k_max - k,
            next_pos_w=self._gather(self.ds.hit_pos, k_next),
            next_quat_w=self._gather(self.ds.hit_quat, k_next),
            next_time_to_hit=torch.where(has_next, (next_hit - step).float() * self.dt, 0.0),
            time_since_hit=since,
        )

    def advance(self, hit_now: torch.Tensor) -> None:
        """After the instant of the active target, the next one becomes active."""
        self.active.add_((hit_now & (self.active + 1 < self.k_max)).long())

    def done(self, step: torch.Tensor) -> torch.Tensor:
        """Bool (N,): the episode's schedule is over (six instants plus recovery)."""
        return step >= self.end_step

    def shuttle_history(self, step: torch.Tensor, frames: int) -> torch.Tensor:
        """World shuttle positions of the active flight now and ``frames - 1`` frames before.

        ``(N, frames, 3)``, newest first, sampled at the control rate (the dataset's 50 Hz).
        Before launch the shuttle is at its launch point; after interception at its last sample.
        """
        k = self.active
        flight = self.idx[self._arange, k]
        rel = (step - self.launch_step[self._arange, k]).unsqueeze(-1) - torch.arange(
            frames, device=self.device)
        T = self.ds.flight_pos.shape[1]
        last = (self.ds.flight_len[flight] - 1).unsqueeze(-1)
        rel = torch.minimum(rel.clamp_min(0), last).clamp_max(T - 1)
        return self.ds.flight_pos[flight.unsqueeze(-1), rel]
