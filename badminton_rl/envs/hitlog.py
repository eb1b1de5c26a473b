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
EP_KEYS = ("episodes", "falls", "invalid", "energy", "torque_sq", "hits", "falls_after_last")


def hit_errors(s: MdpState) -> dict[str, torch.Tensor]:
    """Per-world errors of the racket against the active target, ``(N,)`` each."""
    r, t = s.racket, s.target
    return racket_errors(r.pos_w, r.quat_w, r.lin_vel_w, t.pos_w, t.quat_w)


class HitLog:
    def __init__(self, num_envs: int, device, term_names: list[str] | tuple[str, ...] = (),
                 pos_tol: float = 0.10, ori_tol: float = 0.2):
        self.pos_tol, self.ori_tol = pos_tol, ori_tol
        self.term_names = list(term_names)  # the reward manager's, in its column order
        self.hit_sum = torch.zeros(len(HIT_KEYS), device=device)
        self.hit_count = torch.zeros((), device=device)
        self.ep_sum = torch.zeros(len(EP_KEYS), device=device)
        # per-term weighted reward of the finished episodes, and of every step (summed over worlds)
        self.reward_sum = torch.zeros(len(self.term_names), device=device)
        self.term_sum = torch.zeros(len(self.term_names), device=device)
        self.energy = torch.zeros(num_envs, device=device)  # J this episode
        self.torque_sq = torch.zeros(num_envs, device=device)  # sum of tau^2 dt this episode
        self.hits = torch.zeros(num_envs, device=device)  # scheduled instants this episode
        self.last: dict[str, torch.Tensor] = {}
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
        # in place: a captured step keeps adding into the same buffer
        self.term_sum += rewards.last_weighted.nan_to_num(0.0).sum(0)  # (T,)

    def tick(self) -> None:
        """Count one env step (outside any CUDA graph: a replay runs no Python)."""
        self.steps += 1

    def end_episodes(self, dones, fell, invalid, rewards, fell_after_last) -> None:
        """Count the episodes that end now (``dones``), their falls, invalid resets and falls
        after the episode's last instant (``fell_after_last``)."""
        d = dones.float()
        self.ep_sum += torch.stack([d.sum(), (fell.float()).sum(), invalid.float().sum(),
                                    (self.energy * d).sum(), (self.torque_sq * d).sum(),
                                    (self.hits * d).sum(), fell_after_last.float().sum()])
        sums = rewards.episode_sums  # (N, T) weighted, dt-scaled
        self.reward_sum += torch.where(dones.unsqueeze(-1), sums, 0.0).nan_to_num(0.0).sum(0)
        for buf in (self.energy, self.torque_sq, self.hits):
            buf.masked_fill_(dones, 0.0)

    def flush(self) -> dict[str, float]:
        parts = [self.hit_sum, self.hit_count.view(1), self.ep_sum, self.reward_sum, self.term_sum]
        vals = torch.cat(parts).tolist()  # the one host sync of the interval
        nh, ne, nt = len(HIT_KEYS), len(EP_KEYS), len(self.term_names)
        hit, count = vals[:nh], vals[nh]
        ep = dict(zip(EP_KEYS, vals[nh + 1: nh + 1 + ne]))
        episode_rewards = vals[nh + 1 + ne: nh + 1 + ne + nt]
        step_rewards = vals[nh + 1 + ne + nt:]
        log: dict[str, float] = {"Hit/count": count}
        if count > 0:
            log.update({f"Hit/{k}" + ("_rate" if k == "success" else ""): v / count
                        for k, v in zip(HIT_KEYS, hit)})
        if ep["episodes"] > 0:
            n = ep["episodes"]
            log["Episode/falls_per_episode"] = ep["falls"] / n
            log["Episode/falls_after_last_instant_per_episode"] = ep["falls_after_last"] / n
            log["Episode/invalid_per_episode"] = ep["invalid"] / n
            log["Episode/count"] = n
            if ep["hits"] > 0:
                log["Episode/energy_per_hit"] = ep["energy"] / ep["hits"]
                log["Episode/torque_sq_per_hit"] = ep["torque_sq"] / ep["hits"]
            log.update({f"Episode_Reward/{t}": v / n
                        for t, v in zip(self.term_names, episode_rewards)})
        if self.steps:
            denom = self.steps * self.energy.numel()
            log.update({f"Reward_step/{t}": v / denom
                        for t, v in zip(self.term_names, step_rewards)})
        for buf in parts:
            buf.zero_()
        self.steps = 0
        return log
