"""Hit metrics at the scheduled instants and episode statistics, accumulated on the device.

Nothing here syncs with the host per step: sums and counts stay on the device and
:meth:`HitLog.flush` turns them into floats once per logging interval (one sync).
A hit succeeds when the racket-centre position error is < ``pos_tol`` (0.10 m) and the
racket-normal error is < ``ori_tol`` (0.2 rad) at the scheduled instant (the paper's criterion).
"""

from __future__ import annotations

import torch

from badminton_rl.mdp.state import MdpState
from badminton_rl.rewards.hit import racket_errors

HIT_KEYS = ("pos_err", "ori_err", "speed", "speed_normal", "success")
EP_KEYS = ("episodes", "falls", "invalid", "energy", "torque_sq", "hits")


def hit_errors(s: MdpState) -> dict[str, torch.Tensor]:
    """Per-world errors of the racket against the active target, ``(N,)`` each."""
    r, t = s.racket, s.target
    return racket_errors(r.pos_w, r.quat_w, r.lin_vel_w, t.pos_w, t.quat_w)


class HitLog:
    def __init__(self, num_envs: int, device, pos_tol: float = 0.10, ori_tol: float = 0.2):
        self.pos_tol, self.ori_tol = pos_tol, ori_tol
        self.hit_sum = torch.zeros(len(HIT_KEYS), device=device)
        self.hit_count = torch.zeros((), device=device)
        self.ep_sum = torch.zeros(len(EP_KEYS), device=device)
        self.reward_sum: torch.Tensor | None = None
        self.energy = torch.zeros(num_envs, device=device)  # J this episode
        self.torque_sq = torch.zeros(num_envs, device=device)  # sum of tau^2 dt this episode
        self.hits = torch.zeros(num_envs, device=device)  # scheduled instants this episode
        self.last: dict[str, torch.Tensor] = {}
        self.term_sum: torch.Tensor | None = None  # per-term reward summed over worlds and steps
        self.steps = 0

    def record(self, s: MdpState, dt: float) -> None:
        tau, qd = s.robot.joint_torque, s.robot.joint_vel
        # a world whose physics went invalid (NaN) this step must not poison the sums
        self.energy += torch.nan_to_num((tau * qd).abs().sum(-1) * dt, nan=0.0, posinf=0.0)
        self.torque_sq += torch.nan_to_num(tau.square().sum(-1) * dt, nan=0.0, posinf=0.0)
        e = hit_errors(s)
        e["success"] = ((e["pos_err"] < self.pos_tol) & (e["ori_err"] < self.ori_tol)).float()
        mask = s.target.hit_now
        self.last = {"mask": mask, **e}
        m = mask.float()
        self.hits += m
        vals = torch.stack([e[k] for k in HIT_KEYS], dim=1)
        self.hit_sum += torch.where(mask.unsqueeze(1), vals, 0.0).nan_to_num(0.0).sum(0)
        self.hit_count += m.sum()

    def record_terms(self, rewards) -> None:
        """Add this step's weighted per-term rewards (summed over worlds)."""
        vals = rewards.last_weighted.nan_to_num(0.0).sum(0)  # (T,)
        if self.term_sum is None:
            self.term_sum = torch.zeros_like(vals)
        self.term_sum += vals  # in place: a captured step keeps adding into the same buffer
        self._names_for_terms = list(rewards.term_names)

    def tick(self) -> None:
        """Count one env step (outside any CUDA graph: a replay runs no Python)."""
        self.steps += 1

    def end_episodes(self, dones, fell, invalid, rewards) -> None:
        d = dones.float()
        self.ep_sum += torch.stack([d.sum(), (fell.float()).sum(), invalid.float().sum(),
                                    (self.energy * d).sum(), (self.torque_sq * d).sum(),
                                    (self.hits * d).sum()])
        sums = rewards.episode_sums  # (N, T) weighted, dt-scaled
        acc = torch.where(dones.unsqueeze(-1), sums, 0.0).nan_to_num(0.0).sum(0)
        if self.reward_sum is None:
            self.reward_sum = torch.zeros_like(acc)
        self.reward_sum += acc
        self._term_names = list(rewards.term_names)
        for buf in (self.energy, self.torque_sq, self.hits):
            buf.masked_fill_(dones, 0.0)

    def flush(self) -> dict[str, float]:
        parts = [self.hit_sum, self.hit_count.view(1), self.ep_sum]
        if self.reward_sum is not None:
            parts.append(self.reward_sum)
        nterm = 0 if self.term_sum is None else self.term_sum.numel()
        if nterm:
            parts.append(self.term_sum)
        vals = torch.cat(parts).tolist()  # the one host sync of the interval
        nh = len(HIT_KEYS)
        hit, count = vals[:nh], vals[nh]
        ep = dict(zip(EP_KEYS, vals[nh + 1: nh + 1 + len(EP_KEYS)]))
        log: dict[str, float] = {"Hit/count": count}
        if count > 0:
            log.update({f"Hit/{k}" + ("_rate" if k == "success" else ""): v / count
                        for k, v in zip(HIT_KEYS, hit)})
        if ep["episodes"] > 0:
            n = ep["episodes"]
            log["Episode/falls_per_episode"] = ep["falls"] / n
            log["Episode/invalid_per_episode"] = ep["invalid"] / n
            log["Episode/count"] = n
            if ep["hits"] > 0:
                log["Episode/energy_per_hit"] = ep["energy"] / ep["hits"]
                log["Episode/torque_sq_per_hit"] = ep["torque_sq"] / ep["hits"]
            if self.reward_sum is not None:
                base = nh + 1 + len(EP_KEYS)
                rs = vals[base: base + len(self._term_names)]
                log.update({f"Episode_Reward/{t}": v / n for t, v in zip(self._term_names, rs)})
        if nterm and self.steps:
            denom = self.steps * self.energy.numel()
            log.update({f"Reward_step/{t}": v / denom
                        for t, v in zip(self._names_for_terms, vals[len(vals) - nterm:])})
        self.hit_sum.zero_()
        self.hit_count.zero_()
        self.ep_sum.zero_()
        if self.reward_sum is not None:
            self.reward_sum.zero_()
        if self.term_sum is not None:
            self.term_sum.zero_()
        self.steps = 0
        return log
