"""The loop a robot runs at 50 Hz: shuttle EKF + observation + TorchScript policy + PD targets.

Each :meth:`DeployLoop.step`:

1. read the robot; feed every new shuttle measurement to the EKF (timestamps may be irregular,
   duplicated or out of order; NaNs and outliers are rejected and counted by the filter);
2. ask the EKF for the hitting target (position, racket quaternion, time to hit); until it is
   active, or when the flight will not reach the band, the *idle target* is used (the last
   valid target, or a configured ready position far in time, so the policy holds);
3. build the actor observation with the very functions training used
   (:mod:`badminton_rl.mdp.observations`), from the layout in the policy's metadata JSON;
4. run the policy; ``targets = home + action_scale * action``, clamped to the joint limits;
   hand them to the robot interface.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from badminton_rl.cfgutil import from_mapping
from badminton_rl.math3d import quat_from_z_axis
from badminton_rl.mdp import observations as om
from badminton_rl.mdp.state import MdpState, RobotInfo, base_frame_terms, default_robot_info
from badminton_rl.shuttle.ekf import ShuttleEKF

from .interfaces import RobotInterface, RobotReading, ShuttleSource


@dataclass
class IdleTarget:
    pos_w: tuple[float, float, float] = (0.0, -0.4, 1.55)  # centre of the hitting box
    normal_w: tuple[float, float, float] = (1.0, 0.0, 0.0)  # racket face towards the net
    time_to_hit: float = 2.0  # s: far enough that the policy holds its ready pose


@dataclass
class DeployConfig:
    ekf: dict = field(default_factory=dict)
    idle: IdleTarget = field(default_factory=IdleTarget)
    keep_last_target: bool = True  # after a valid prediction, hold it while the filter is lost


def load_metadata(policy_path: str | Path) -> dict:
    meta_path = Path(policy_path).with_name("metadata.json")
    if not meta_path.is_file():
        raise FileNotFoundError(f"policy metadata not found next to the policy: {meta_path}")
    meta = json.loads(meta_path.read_text())
    for key in ("obs_config", "joint_names", "action_scale", "home_joint_pos",
                "joint_pos_limits", "actor_layout"):
        if key not in meta:
            raise ValueError(f"policy metadata {meta_path} lacks {key!r}")
    return meta


def info_from_metadata(meta: dict) -> RobotInfo:
    info = default_robot_info("cpu")
    info.joint_names = list(meta["joint_names"])
    info.default_joint_pos = torch.tensor(meta["home_joint_pos"], dtype=torch.float32)
    info.joint_pos_limits = torch.tensor(meta["joint_pos_limits"], dtype=torch.float32)
    info.control_dt = float(meta.get("control_dt", 0.02))
    return info


class DeployLoop:
    def __init__(self, policy: torch.jit.ScriptModule | torch.nn.Module, meta: dict,
                 robot: RobotInterface, shuttle: ShuttleSource | None,
                 cfg: DeployConfig | dict | None = None):
        self.cfg = from_mapping(DeployConfig, cfg, "deploy")
        self.policy, self.meta, self.robot, self.shuttle = policy, meta, robot, shuttle
        # a policy exported before obs.time_to_hit_floor existed was trained without it
        obs_meta = {"time_to_hit_floor": None, **meta["obs_config"]}
        self.obs_cfg = from_mapping(om.ObsConfig, obs_meta, "metadata.obs_config")
        if self.obs_cfg.variant != "target_known":
            raise ValueError("the EKF deploy loop drives target_known policies; "
                             f"this policy is {self.obs_cfg.variant!r}")
        self.info = info_from_metadata(meta)
        self.builder = om.ObservationBuilder(self.obs_cfg, 1, "cpu")
        want = sum(d for _, d in meta["actor_layout"])
        if self.builder.num_actor != want:
            raise ValueError(f"observation layout mismatch: metadata says {want}, "
                             f"config builds {self.builder.num_actor}")
        self.ekf = ShuttleEKF.from_config(self.cfg.ekf)
        self.scale = float(meta["action_scale"])
        self.actions = torch.zeros(1, len(self.info.joint_names))
        self.target: tuple[np.ndarray, np.ndarray, float] | None = None  # pos, quat, t_hit
        self._first = True
        self.timings: list[float] = []
        idle = self.cfg.idle
        self._idle_quat = quat_from_z_axis(
            torch.tensor([idle.normal_w], dtype=torch.float32))[0].numpy()
        self._state = MdpState.zeros(1, self.info)  # reused: only actor fields are rewritten

    # ------------------------------------------------------------------ target
    def _target(self, t: float) -> tuple[np.ndarray, np.ndarray, float]:
        if self.shuttle is not None:
            for ts, p in self.shuttle.poll(t):
                self.ekf.update(ts, p)
        pred = self.ekf.predict_intercept(t) if self.ekf.active else None
        if pred is not None and pred.valid:
            self.target = (pred.pos_w, pred.quat_w, pred.t_hit)
        if self.target is not None and self.cfg.keep_last_target and self.target[2] > t - 0.5:
            pos, quat, t_hit = self.target
            return pos, quat, t_hit - t
        idle = self.cfg.idle
        return np.asarray(idle.pos_w, dtype=np.float32), self._idle_quat, idle.time_to_hit

    # ------------------------------------------------------------------ observation
    def state(self, r: RobotReading, target: tuple[np.ndarray, np.ndarray, float]) -> MdpState:
        """An :class:`MdpState` holding what the actor observes (the rest stays zero)."""
        s = self._state
        # one float32 buffer per step, then views: fewer small torch ops on the 20 ms budget
        flat = np.concatenate((r.base_pos_w, r.base_quat_w, r.base_lin_vel_w, r.base_ang_vel_b,
                               r.joint_pos, r.joint_vel, r.racket_pos_w, r.racket_quat_w,
                               target[0], target[1], (float(target[2]),)))
        x = torch.from_numpy(flat.astype(np.float32)).unsqueeze(0)
        nj = len(self.info.joint_names)
        cut = np.cumsum([0, 3, 4, 3, 3, nj, nj, 3, 4, 3, 4, 1])
        part = [x[:, cut[i]:cut[i + 1]] for i in range(len(cut) - 1)]
        quat = part[1]
        s.robot.base_pos_w, s.robot.base_quat_w, s.robot.base_lin_vel_w = part[0], quat, part[2]
        (s.robot.base_lin_vel_b, s.robot.projected_gravity_b,
         s.robot.base_yaw) = base_frame_terms(quat, part[2])
        s.robot.base_ang_vel_b = part[3]
        s.robot.joint_pos, s.robot.joint_vel = part[4], part[5]
        s.robot.actions = self.actions
        s.racket.pos_w, s.racket.quat_w = part[6], part[7]
        s.target.pos_w, s.target.quat_w = part[8], part[9]
        s.target.time_to_hit = part[10][:, 0]
        return s

    def observe(self, s: MdpState) -> torch.Tensor:
        names = list(dict.fromkeys(self.obs_cfg.actor_terms + om.HISTORY_TERMS))
        terms = om.compute_terms(s, names)
        frame = self.builder.frame(terms)
        self.builder.push(frame)
        if self._first:
            self.builder.reset_history(torch.ones(1, dtype=torch.bool), frame)
            self._first = False
        return self.builder.actor(terms, None)

    # ------------------------------------------------------------------ step
    @torch.inference_mode()
    def step(self) -> np.ndarray:
        t0 = time.perf_counter()
        r = self.robot.read()
        obs = self.observe(self.state(r, self._target(r.t)))
        action = self.policy(obs)
        clip = float(self.meta.get("clip_actions", 100.0))
        self.actions = action.clamp(-clip, clip).reshape(1, -1)
        lo, hi = self.info.joint_pos_limits[:, 0], self.info.joint_pos_limits[:, 1]
        targets = torch.clamp(self.info.default_joint_pos + self.scale * self.actions[0], lo, hi)
        out = targets.numpy().astype(np.float64)
        self.robot.apply(out)
        self.timings.append(time.perf_counter() - t0)
        return out
