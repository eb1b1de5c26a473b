"""Reads the robot's typed state from the simulator views (indices resolved once)."""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import torch

from badminton_rl.mdp.state import FeetState, RacketState, RobotInfo, RobotState, base_frame_terms
from badminton_rl.sim import robot_spec
from badminton_rl.sim.simulator import BatchedSim


@dataclass
class RobotConfig:
    """Names in the MJCF that the task reads (``conf/robot/*.yaml``)."""

    scene: str = "robots/humanoid21/scene.xml"
    base_body: str = "pelvis"
    racket_pos: str = "racket_pos"
    racket_quat: str = "racket_quat"
    racket_linvel: str = "racket_linvel"
    feet_pos: list[str] = field(default_factory=lambda: ["left_foot_pos", "right_foot_pos"])
    feet_quat: list[str] = field(default_factory=lambda: ["left_foot_quat", "right_foot_quat"])
    feet_linvel: list[str] = field(default_factory=lambda: ["left_foot_linvel",
                                                            "right_foot_linvel"])
    feet_contact: list[str] = field(default_factory=lambda: ["left_foot_contact",
                                                             "right_foot_contact"])
    collision: str = "collision_contact"
    com_linvel: str = "com_linvel"
    contact_threshold: float = 1.0  # N: a foot force above this is a contact
    hold_pose: dict[str, float] | None = None  # arm joints; others (and None: all) from home

    def __post_init__(self) -> None:
        self.hold_pose = dict(self.hold_pose or {})  # null in the config: the home pose

    def validate(self, where: str = "robot") -> None:
        unknown = sorted(set(self.hold_pose) - set(robot_spec.JOINT_NAMES))
        if unknown:
            raise ValueError(f"{where}.hold_pose: unknown joint(s) {unknown}")


class RobotView:
    def __init__(self, sim: BatchedSim, cfg: RobotConfig):
        cfg.validate()
        self.sim, self.cfg = sim, cfg
        names = list(robot_spec.JOINT_NAMES)
        self.qadr, self.dadr = sim.joint_ids(names)
        self.act_ids = sim.actuator_ids(names)
        dev = sim.torch_device
        mjm = sim.mjm
        jid = [mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_JOINT, n) for n in names]
        limits = torch.tensor(mjm.jnt_range[jid], dtype=torch.float32, device=dev)
        torque = torch.tensor(mjm.actuator_forcerange[self.act_ids.cpu().numpy(), 1],
                              dtype=torch.float32, device=dev)
        vel = torch.tensor([robot_spec.joint_speed_limit(n) for n in names],
                           dtype=torch.float32, device=dev)
        # the default joint positions are the keyframe's PD targets (its ctrl): the keyframe's
        # qpos is the pose those targets settle to under gravity (knees sag a little)
        home = sim.home_ctrl[self.act_ids].clone()
        hold = home.clone()
        for j, v in cfg.hold_pose.items():
            hold[names.index(j)] = v
        idx = lambda ns: torch.tensor([names.index(n) for n in ns], device=dev)
        left = [n for n in names if n.startswith("left_")]
        self.info = RobotInfo(
            joint_names=names,
            default_joint_pos=home,
            joint_pos_limits=limits,
            joint_vel_limits=vel,
            joint_torque_limits=torque,
            arm_joint_ids=idx(robot_spec.ARM_JOINTS),
            left_joint_ids=idx(left),
            right_joint_ids=idx(["right_" + n[len("left_"):] for n in left]),
            hold_joint_pos=hold,
            base_height_nominal=float(sim.home_qpos[2]),
            total_mass=float(mjm.body_subtreemass[0]),
            control_dt=sim.cfg.control_dt,
        )
        self.s_feet_pos = [sim.sensor(n) for n in cfg.feet_pos]
        self.s_feet_quat = [sim.sensor(n) for n in cfg.feet_quat]
        self.s_feet_vel = [sim.sensor(n) for n in cfg.feet_linvel]
        self.s_feet_contact = [sim.sensor(n) for n in cfg.feet_contact]
        self.s_collision = sim.sensor(cfg.collision)
        self.s_com = sim.sensor(cfg.com_linvel)
        self.s_racket = (sim.sensor(cfg.racket_pos), sim.sensor(cfg.racket_quat),
                         sim.sensor(cfg.racket_linvel))

    # contact sensors with data="found force": [found, fx, fy, fz]
    @staticmethod
    def _contact_force(sensor: torch.Tensor) -> torch.Tensor:
        return sensor[:, 1:4].norm(dim=-1) if sensor.shape[1] >= 4 else sensor[:, -1].abs()

    def robot(self, actions: torch.Tensor, prev_actions: torch.Tensor,
              joint_vel_prev: torch.Tensor) -> RobotState:
        s = self.sim
        quat = s.qpos[:, 3:7]
        lin_w = s.qvel[:, 0:3]
        lin_b, grav, yaw = base_frame_terms(quat, lin_w)
        return RobotState(
            base_pos_w=s.qpos[:, 0:3],
            base_quat_w=quat,
            base_lin_vel_w=lin_w,
            base_lin_vel_b=lin_b,
            base_ang_vel_b=s.qvel[:, 3:6],  # free-joint angular velocity is in the body frame
            projected_gravity_b=grav,
            base_yaw=yaw,
            joint_pos=s.qpos[:, self.qadr],
            joint_vel=s.qvel[:, self.dadr],
            joint_vel_prev=joint_vel_prev,
            joint_torque=s.actuator_force[:, self.act_ids],
            actions=actions,
            prev_actions=prev_actions,
            com_lin_vel_w=self.s_com,
            collision_force=self._contact_force(self.s_collision),
        )

    def contact_forces(self) -> torch.Tensor:
        return torch.stack([self._contact_force(c) for c in self.s_feet_contact], dim=1)

    def feet_raw(self) -> dict[str, torch.Tensor]:
        """Foot sensor values ``(N, F, ...)`` and the contact flags, read once per state."""
        force = self.contact_forces()
        return {"pos_w": torch.stack(self.s_feet_pos, dim=1),
                "quat_w": torch.stack(self.s_feet_quat, dim=1),
                "lin_vel_w": torch.stack(self.s_feet_vel, dim=1),
                "contact_force": force, "contact": force > self.cfg.contact_threshold}

    def feet(self, timers, raw: dict[str, torch.Tensor] | None = None) -> FeetState:
        """Foot state; ``raw`` from :meth:`feet_raw` when the caller already read it."""
        raw = raw or self.feet_raw()
        return FeetState(
            **raw,
            first_contact=timers.first_contact,
            air_time=timers.air_time,
            contact_time=timers.contact_time,
            last_air_time=timers.last_air_time,
            last_contact_time=timers.last_contact_time,
            swing_peak_height=timers.swing_peak_height,
        )

    def racket(self) -> RacketState:
        p, q, v = self.s_racket
        return RacketState(pos_w=p, quat_w=q, lin_vel_w=v)
