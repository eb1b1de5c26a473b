"""The task's configuration, built strictly from the composed Hydra config."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from badminton_rl.cfgutil import ConfigError, from_mapping, to_plain
from badminton_rl.mdp.observations import ObsConfig
from badminton_rl.mdp.randomization import DomainRandConfig
from badminton_rl.mdp.robot_view import RobotConfig
from badminton_rl.mdp.targets import ScheduleConfig
from badminton_rl.mdp.terminations import TerminationConfig
from badminton_rl.sim.simulator import SimConfig


@dataclass
class InitConfig:
    """Spawn distribution of a reset world (world frame; the hitting box is fixed in the world)."""

    pos_x: tuple[float, float] = (-0.6, 0.0)  # m, pelvis
    pos_y: tuple[float, float] = (-0.2, 0.4)  # m
    yaw: tuple[float, float] = (-0.3, 0.3)  # rad (0 faces the net, +x)
    joint_noise: float = 0.05  # rad, uniform noise on the home joint angles


@dataclass
class DatasetConfig:
    path: str | None = "data/targets_seed0.pt"  # loaded if it exists, else generated and saved
    n_raw: int = 2_000_000  # raw flights when generating
    seed: int = 0
    alpha_range: tuple[float, float] | None = None  # per-flight L scaling (prediction-free)


@dataclass
class EnvConfig:
    num_envs: int = 16
    device: str = "cpu"
    seed: int = 1
    action_scale: float = 0.25
    clip_actions: float = 100.0
    check_actions: bool = True  # NaN/shape check (on a GPU the NaN part is checked at each log flush)
    log_interval: int = 24  # steps between log flushes (the runner sets num_steps_per_env)
    compile: bool = False  # torch.compile the reward terms and hit metrics (fewer GPU kernels)
    cuda_graph: bool = True  # on a GPU, replay the env step's torch work as CUDA graphs
    sim: SimConfig = field(default_factory=SimConfig)
    robot: RobotConfig = field(default_factory=RobotConfig)
    obs: ObsConfig = field(default_factory=ObsConfig)
    schedule: ScheduleConfig = field(default_factory=ScheduleConfig)
    termination: TerminationConfig = field(default_factory=TerminationConfig)
    domain_rand: DomainRandConfig = field(default_factory=DomainRandConfig)
    init: InitConfig = field(default_factory=InitConfig)
    dataset: DatasetConfig = field(default_factory=DatasetConfig)
    stage: dict[str, Any] = field(default_factory=dict)  # rewards, curriculum, switches


_ENV_KEYS = ("action_scale", "clip_actions", "check_actions", "log_interval", "compile",
             "cuda_graph",
             "schedule",
             "termination", "domain_rand", "init", "dataset")


def env_config_from_hydra(cfg: Mapping[str, Any]) -> EnvConfig:
    """Map the composed ``train.yaml`` tree (robot, sim, env, obs, stage, ...) to an EnvConfig.

    Unknown keys anywhere in those groups fail with the list of valid keys.
    """
    cfg = to_plain(cfg)
    env = dict(cfg.get("env") or {})
    unknown = sorted(set(env) - set(_ENV_KEYS))
    if unknown:
        raise ConfigError(f"env: unknown key(s) {unknown}; valid keys are {sorted(_ENV_KEYS)}")
    sim = dict(cfg.get("sim") or {})
    robot = dict(cfg.get("robot") or {})
    if "scene" in robot:
        sim.setdefault("scene", robot["scene"])
    sim["nworld"] = int(cfg.get("num_envs", sim.get("nworld", 16)))
    sim["device"] = str(cfg.get("device", sim.get("device", "cpu")))
    out = EnvConfig(
        num_envs=sim["nworld"], device=sim["device"], seed=int(cfg.get("seed", 1)),
        sim=from_mapping(SimConfig, sim, "sim"),
        robot=from_mapping(RobotConfig, robot, "robot"),
        obs=from_mapping(ObsConfig, cfg.get("obs"), "obs"),
        stage=dict(cfg.get("stage") or {}),
        **{k: v for k, v in env.items() if k in ("action_scale", "clip_actions",
                                                   "check_actions", "log_interval",
                                                   "compile", "cuda_graph")},
    )
    for key, cls in (("schedule", ScheduleConfig), ("termination", TerminationConfig),
                     ("domain_rand", DomainRandConfig), ("init", InitConfig),
                     ("dataset", DatasetConfig)):
        setattr(out, key, from_mapping(cls, env.get(key), f"env.{key}"))
    return out
