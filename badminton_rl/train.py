"""Train a policy: ``python -m badminton_rl.train stage=s1 num_envs=4096 device=cuda``.

Stages continue from each other: ``stage=s2 resume=<s1 checkpoint>``. Everything a run writes
(checkpoints, tensorboard events, the resolved config) goes to its Hydra run directory.
"""

from __future__ import annotations

import copy
import os
import time

import hydra
import torch
from omegaconf import DictConfig, OmegaConf

from badminton_rl.cfgutil import to_plain
from badminton_rl.rl.checkpoint import LAST_NAME

# NVLink multicast stays off in NCCL, PyTorch and NVSHMEM: on shared multi-GPU hosts a program
# using it can take the host's GPUs out of service. Forced, not defaulted.
NO_MULTICAST = {"NCCL_NVLS_ENABLE": "0", "TORCH_SYMM_MEM_DISABLE_MULTICAST": "1",
                "NVSHMEM_DISABLE_NVLS": "1"}
os.environ.update(NO_MULTICAST)


def compose_config(overrides: list[str] | tuple[str, ...] = ()) -> DictConfig:
    """Compose ``conf/train.yaml`` with Hydra overrides, outside a Hydra app (tools, tests)."""
    from hydra import compose, initialize_config_dir

    from badminton_rl.sim.simulator import REPO_ROOT

    with initialize_config_dir(config_dir=str(REPO_ROOT / "conf"), version_base="1.3"):
        return compose("train", overrides=list(overrides))


def agent_cfg(cfg: DictConfig) -> dict:
    """The rsl-rl runner config (a fresh plain copy: OnPolicyRunner mutates what it is given)."""
    agent = copy.deepcopy(to_plain(cfg.agent))
    agent["save_interval"] = int(cfg.save_interval)
    agent["run_name"] = str(cfg.run_name)
    return agent


def apply_backend_flags(cfg: DictConfig) -> None:
    """Process-wide torch switches from the config (``tf32``: TF32 matmuls on NVIDIA GPUs for
    the float32 policy/critic MLPs and the PPO update; on by default, see BENCHMARKS.md)."""
    tf32 = bool(cfg.get("tf32", True))
    torch.backends.cuda.matmul.allow_tf32 = tf32
    torch.backends.cudnn.allow_tf32 = tf32


def run(cfg: DictConfig, log_dir: str | None) -> dict:
    """Build env + runner from a composed config, train, return a summary."""
    from badminton_rl.envs.badminton import BadmintonEnv
    from badminton_rl.envs.config import env_config_from_hydra
    from badminton_rl.rl.runner import BadmintonRunner

    env_cfg = env_config_from_hydra(cfg)
    env_cfg.log_interval = int(cfg.agent.num_steps_per_env)
    rank, world = int(os.getenv("RANK", "0")), int(os.getenv("WORLD_SIZE", "1"))
    if world > 1:
        # one process per GPU, each with its own worlds; different seeds per rank
        env_cfg.seed += 1000 * rank
        if env_cfg.device.startswith("cuda"):
            env_cfg.device = env_cfg.sim.device = f"cuda:{int(os.getenv('LOCAL_RANK', '0'))}"
        if rank != 0:
            log_dir = None  # logs and checkpoints on rank 0 only
    torch.manual_seed(env_cfg.seed)
    apply_backend_flags(cfg)
    env = BadmintonEnv(env_cfg)
    runner = BadmintonRunner(env, agent_cfg(cfg), log_dir=log_dir, device=str(env.device))
    runner.run_config = to_plain(cfg)
    runner.stage_name = str(cfg.stage.name)
    if cfg.resume:
        load_cfg = None
        if cfg.get("resume_reset_optimizer", False):
            load_cfg = {"actor": True, "critic": True, "optimizer": False, "iteration": True}
        runner.load(str(cfg.resume), load_cfg=load_cfg)
        print(f"[badminton_rl] resumed {cfg.resume} at iteration "
              f"{runner.current_learning_iteration}", flush=True)
    t0 = time.time()
    n = runner.learn(int(cfg.max_iterations), max_minutes=cfg.max_minutes,
                     init_at_random_ep_len=bool(cfg.init_at_random_ep_len))
    wall = time.time() - t0
    steps = n * int(cfg.agent.num_steps_per_env) * env.num_envs * world
    summary = {"iterations_run": n, "iteration": runner.current_learning_iteration,
               "wall_s": wall, "env_steps_per_s_all_ranks": steps / max(wall, 1e-9),
               "train_seconds": runner.train_seconds, "wall_seconds": runner.wall_seconds,
               "world_size": world, "log_dir": log_dir, "rank": rank,
               "checkpoint": os.path.join(log_dir, LAST_NAME) if log_dir else None}
    print(f"[badminton_rl] done: {summary}", flush=True)
    return summary


@hydra.main(version_base="1.3", config_path="../conf", config_name="train")
def main(cfg: DictConfig) -> None:
    log_dir = hydra.core.hydra_config.HydraConfig.get().runtime.output_dir
    if int(os.getenv("RANK", "0")) == 0:
        OmegaConf.save(cfg, os.path.join(log_dir, "resolved_config.yaml"), resolve=True)
    run(cfg, log_dir)


if __name__ == "__main__":
    main()
