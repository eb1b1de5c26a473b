"""Simulator-backed robot and a simulated motion-capture shuttle source (replay and tests)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from badminton_rl.mdp.robot_view import RobotConfig, RobotView
from badminton_rl.shuttle.dynamics import DEFAULT_L, rollout
from badminton_rl.sim.simulator import BatchedSim, SimConfig

from .interfaces import RobotReading


class SimRobot:
    """One MuJoCo-Warp world (CPU by default) behind the :class:`RobotInterface` protocol."""

    def __init__(self, sim_cfg: SimConfig | None = None, robot_cfg: RobotConfig | None = None,
                 world: int = 0, *, sim: BatchedSim | None = None, view: RobotView | None = None):
        self.sim = sim or BatchedSim(sim_cfg or SimConfig(nworld=1, device="cpu"))
        self.view = view or RobotView(self.sim, robot_cfg or RobotConfig())
        self.world = world

    @classmethod
    def of_env(cls, env, world: int = 0) -> SimRobot:
        """Read (and drive) world ``world`` of a running :class:`BadmintonEnv`."""
        return cls(sim=env.sim, view=env.view, world=world)

    @property
    def t(self) -> float:
        return float(self.sim.time[self.world])

    def read(self) -> RobotReading:
        s = self.sim
        w = self.world
        n = lambda x: x[w].detach().cpu().numpy().astype(np.float64)
        rp, rq, _ = self.view.s_racket
        return RobotReading(
            t=self.t, base_pos_w=n(s.qpos[:, 0:3]), base_quat_w=n(s.qpos[:, 3:7]),
            base_lin_vel_w=n(s.qvel[:, 0:3]), base_ang_vel_b=n(s.qvel[:, 3:6]),
            joint_pos=n(s.qpos[:, self.view.qadr]), joint_vel=n(s.qvel[:, self.view.dadr]),
            racket_pos_w=n(rp), racket_quat_w=n(rq))

    def apply(self, joint_targets: np.ndarray) -> None:
        self.sim.ctrl[self.world, self.view.act_ids] = torch.as_tensor(joint_targets,
                                                                       dtype=torch.float32)
        self.sim.step()


@dataclass
class MocapConfig:
    rate_hz: float = 100.0
    latency_s: float = 0.01  # a measurement of time t arrives at t + latency
    noise_std: float = 0.002  # m per axis
    drop_prob: float = 0.0  # fraction of frames lost
    seed: int = 0


class MocapShuttle:
    """A shuttle flight sampled like a motion-capture system (noise, latency, dropped frames)."""

    def __init__(self, pos0, vel0, t_launch: float, cfg: MocapConfig | None = None,
                 L: float = DEFAULT_L, duration: float = 2.5):
        self.cfg = cfg or MocapConfig()
        dt = 1.0 / self.cfg.rate_hz
        n = int(duration / dt)
        p, _ = rollout(torch.tensor([pos0], dtype=torch.float64),
                       torch.tensor([vel0], dtype=torch.float64), dt, n, L)
        self.times = t_launch + dt * np.arange(n + 1)
        self.truth = p[0].numpy()
        rng = np.random.default_rng(self.cfg.seed)
        self.meas = self.truth + rng.normal(0.0, self.cfg.noise_std, self.truth.shape)
        self.keep = rng.random(n + 1) >= self.cfg.drop_prob
        self._next = 0

    def poll(self, t: float) -> list[tuple[float, np.ndarray]]:
        out = []
        while (self._next < len(self.times)
               and self.times[self._next] + self.cfg.latency_s <= t + 1e-12):
            i = self._next
            self._next += 1
            if self.keep[i] and self.truth[i, 2] > 0.0:
                out.append((float(self.times[i]), self.meas[i].copy()))
        return out
