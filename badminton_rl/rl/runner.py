"""rsl-rl's OnPolicyRunner with what our training needs on short GPU windows.

* a wall-clock budget (``max_minutes``): the loop stops after the iteration that crosses it and
  writes a checkpoint, so one command ends cleanly inside a device call;
* atomic checkpoints (:mod:`badminton_rl.rl.checkpoint`) that also hold the env's training
  state (the S2 curriculum) and the observation sizes, and are read with ``weights_only=True``;
* checkpoints and logs on rank 0 only;
* no host sync per env step in the rollout: the NaN check and the episode bookkeeping
  (rsl-rl's ``check_nan`` and ``Logger.process_env_step``) accumulate on the device and are
  read once at the end of each rollout (:mod:`badminton_rl.rl.episode_stats`), so the CPU
  keeps queuing steps ahead of the GPU. Logged numbers are the same as rsl-rl's.
"""

from __future__ import annotations

import os
import time

import torch
from rsl_rl.runners import OnPolicyRunner

from badminton_rl.rl.checkpoint import LAST_NAME, check_obs_sizes, load_checkpoint, save_atomic
from badminton_rl.rl.episode_stats import EpisodeStats, NanFlags
from badminton_rl.rl.rollout_timer import RolloutTimer
from badminton_rl.sim.robot_spec import robot_files_sha256


class BadmintonRunner(OnPolicyRunner):
    def __init__(self, env, train_cfg: dict, log_dir: str | None = None, device: str = "cpu"):
        super().__init__(env, train_cfg, log_dir=log_dir, device=device)
        self.train_seconds = 0.0  # learning-loop wall time, summed over resumed runs
        # the loop's whole wall clock (logging, checkpoints and any wait for a shared card in
        # it, which train_seconds leaves out), summed over resumed runs from iteration
        # wall_from_iter on; before it (a checkpoint older than this count) train_seconds' part
        self.wall_seconds = 0.0
        self.wall_from_iter = 0
        self.iteration_times: list[tuple[float, float]] = []  # (collect s, learn s) per iteration
        self.run_config: dict = {}  # the resolved config of this run (stored in checkpoints)
        self.stage_name = "unnamed"
        self.stage_history: list[dict] = []  # finished stages of the checkpoint we resumed
        self.graft: dict | None = None  # tools/graft_actor.py's record of a resumed graft
        self._stage_start_iter = 0
        self._stage_start_seconds = 0.0
        self.episode_stats = EpisodeStats(self.logger, self.cfg["num_steps_per_env"])
        # off in training; tools/bench_train.py turns it on for the rollout's breakdown
        self.rollout_timer = RolloutTimer(self.device, enabled=False)

    def _device_name(self) -> str:
        """The card this runner trains on (its name), or "cpu"."""
        dev = str(self.device)
        return torch.cuda.get_device_name(dev) if dev.startswith("cuda") else "cpu"

    def _stages(self) -> list[dict]:
        cur = {"stage": self.stage_name, "start_iteration": self._stage_start_iter,
               "iterations": self.current_learning_iteration - self._stage_start_iter,
               "seconds": self.train_seconds - self._stage_start_seconds,
               "num_envs": int(self.env.num_envs), "device": self._device_name(),
               "robot_sha256": robot_files_sha256()}
        return self.stage_history + [cur]

    def obs_sizes(self) -> dict[str, int]:
        obs = self.env.get_observations()
        return {k: int(obs[k].shape[-1]) for k in obs.keys()}  # noqa: SIM118 (TensorDict)

    # ------------------------------------------------------------------ distributed
    def _configure_multi_gpu(self) -> None:
        """rsl-rl's multi-GPU set-up, plus the same path on CPU with the gloo backend.

        ``torchrun --nproc_per_node=N -m badminton_rl.train ...``: one process per GPU
        (``device`` must be ``cuda:<LOCAL_RANK>``, which the trainer sets), NCCL; with
        ``device=cpu`` the processes use gloo, so the code path is testable without GPUs.
        """
        world = int(os.getenv("WORLD_SIZE", "1"))
        if world <= 1 or str(self.device).startswith("cuda"):
            super()._configure_multi_gpu()
            return
        self.gpu_world_size, self.is_distributed = world, True
        self.gpu_local_rank = int(os.getenv("LOCAL_RANK", "0"))
        self.gpu_global_rank = int(os.getenv("RANK", "0"))
        self.cfg["multi_gpu"] = {"global_rank": self.gpu_global_rank,
                                 "local_rank": self.gpu_local_rank, "world_size": world}
        if not torch.distributed.is_initialized():
            torch.distributed.init_process_group(backend="gloo", rank=self.gpu_global_rank,
                                                 world_size=world)

    # ------------------------------------------------------------------ checkpoints
    def save(self, path: str, infos: dict | None = None) -> None:
        if getattr(self, "gpu_global_rank", 0) != 0:
            return
        data = self.alg.save()
        data["iter"] = self.current_learning_iteration
        env_sd = self.env.state_dict() if hasattr(self.env, "state_dict") else {}
        data["infos"] = {"obs_sizes": self.obs_sizes(), "env": env_sd,
                         "num_actions": int(self.env.num_actions),
                         "train_seconds": float(self.train_seconds),
                         "wall_seconds": float(self.wall_seconds),
                         "wall_from_iter": int(self.wall_from_iter),
                         "config": self.run_config, "stages": self._stages(),
                         "deploy": self.env.deploy_metadata()
                         if hasattr(self.env, "deploy_metadata") else {},
                         "graft": self.graft,  # a graft this run descends from, passed on
                         **(infos or {})}
        save_atomic(data, path)

    def load(self, path: str, load_cfg: dict | None = None, strict: bool = True,
             map_location: str | None = None) -> dict:
        data = load_checkpoint(path, map_location=map_location or self.device)
        check_obs_sizes(data, self.obs_sizes(), path)
        if self.alg.load(data, load_cfg, strict):
            self.current_learning_iteration = int(data["iter"])
        infos = data.get("infos") or {}
        if hasattr(self.env, "load_state_dict") and infos.get("env"):
            self.env.load_state_dict(infos["env"])
        self.train_seconds = float(infos.get("train_seconds", 0.0))
        if "wall_seconds" in infos:
            self.wall_seconds = float(infos["wall_seconds"])
            self.wall_from_iter = int(infos.get("wall_from_iter", 0))
        else:  # an older checkpoint: its past counts by the loop's timers, the wall clock from here
            self.wall_seconds = self.train_seconds
            self.wall_from_iter = self.current_learning_iteration
        self.graft = infos.get("graft")
        stages = list(infos.get("stages") or [])
        robot = robot_files_sha256()
        trained_on = stages[-1].get("robot_sha256", robot) if stages else robot
        if trained_on != robot:
            print(f"[badminton_rl] note: this checkpoint was trained on robot files {trained_on}, "
                  f"these are {robot} (robots/humanoid21 changed); a new stage record starts",
                  flush=True)
        # the same stage resumed on the same robot, card and world count (a chunk of a long
        # run) continues its record; a new stage, or the same one on changed robot files, on
        # another card or with another number of worlds, starts a new one (so that each record's
        # device and num_envs hold for all of its iterations)
        dev, n_envs = self._device_name(), int(self.env.num_envs)
        last = stages[-1] if stages else {}
        continues = last.get("stage") == self.stage_name and trained_on == robot
        if continues and (last.get("device", dev), int(last.get("num_envs", n_envs))) != (dev, n_envs):
            print(f"[badminton_rl] note: this checkpoint's {self.stage_name} ran on "
                  f"{last.get('device')} with {last.get('num_envs')} worlds, this run on {dev} "
                  f"with {n_envs}; a new stage record starts", flush=True)
            continues = False
        if continues:
            last = stages.pop()
            self._stage_start_iter = int(last["start_iteration"])
            self._stage_start_seconds = self.train_seconds - float(last["seconds"])
        else:
            self._stage_start_iter = self.current_learning_iteration
            self._stage_start_seconds = self.train_seconds
        self.stage_history = stages
        return infos

    # ------------------------------------------------------------------ training loop
    def learn(self, num_learning_iterations: int, init_at_random_ep_len: bool = False,
              max_minutes: float | None = None) -> int:
        """rsl-rl's loop plus a time budget; returns the number of iterations run.

        Unlike rsl-rl, a NaN from the env (``check_for_nan``) is raised at the end of the
        rollout in which it appeared, before the returns and the update, not at its step.
        ``init_at_random_ep_len`` asks the env to spread its first episodes over the schedule
        (``BadmintonEnv.randomize_episode_phase``; rsl-rl's own version, a random episode
        clock, would skip the scheduled instants).
        """
        if init_at_random_ep_len:
            if not hasattr(self.env, "randomize_episode_phase"):
                raise TypeError(f"init_at_random_ep_len needs an env with randomize_episode_phase(); "
                                f"{type(self.env).__name__} has none")
            self.env.randomize_episode_phase()
        obs = self.env.get_observations().to(self.device)
        check_nan = self.cfg.get("check_for_nan", True)
        nan_flags = NanFlags(obs.keys(), self.device) if check_nan else None
        self.alg.train_mode()
        if self.is_distributed:
            self.alg.broadcast_parameters()
        self.logger.init_logging_writer()
        t0 = time.time()
        start_it = self.current_learning_iteration
        total_it = start_it + num_learning_iterations
        done = 0
        wall_mark = t0
        for it in range(start_it, total_it):
            start = time.time()
            timer = self.rollout_timer
            with torch.inference_mode():
                timer.start()
                for _ in range(self.cfg["num_steps_per_env"]):
                    actions = self.alg.act(obs)
                    timer.mark("policy")
                    obs, rewards, dones, extras = self.env.step(actions.to(self.env.device))
                    timer.mark("env")
                    obs, rewards, dones = (obs.to(self.device), rewards.to(self.device),
                                           dones.to(self.device))
                    if nan_flags is not None:
                        nan_flags.update(obs, rewards, dones)  # no host sync
                    self.alg.process_env_step(obs, rewards, dones, extras)
                    self.episode_stats.process_env_step(rewards, dones, extras)  # no host sync
                    timer.mark("storage_and_stats")
                # the rollout's host syncs: NaN flags, then the finished episodes
                if nan_flags is not None:
                    nan_flags.check(f"seen in the rollout of iteration {it}; not trained on")
                self.episode_stats.flush()
                timer.flush()
                collect_time = time.time() - start
                start = time.time()
                self.alg.compute_returns(obs)
            loss_dict = self.alg.update()
            if os.getenv("BADMINTON_RL_DUMP_WEIGHTS"):  # test hook: per-rank weights per update
                d = os.environ["BADMINTON_RL_DUMP_WEIGHTS"]
                os.makedirs(d, exist_ok=True)
                torch.save(self.alg.get_policy().state_dict(),
                           os.path.join(d, f"rank{self.gpu_global_rank}_it{it + 1}.pt"))
            learn_time = time.time() - start
            self.current_learning_iteration = it + 1
            self.train_seconds += collect_time + learn_time
            self.iteration_times.append((collect_time, learn_time))
            done += 1
            self.logger.log(it=it, start_it=start_it, total_it=total_it,
                            collect_time=collect_time, learn_time=learn_time,
                            loss_dict=loss_dict, learning_rate=self.alg.learning_rate,
                            action_std=self.alg.get_policy().output_std, rnd_weight=None)
            now = time.time()  # the previous iteration's checkpoint write falls in this interval
            self.wall_seconds += now - wall_mark
            wall_mark = now
            out_of_time = max_minutes is not None and (now - t0) / 60.0 >= max_minutes
            if self.logger.writer is not None and (
                    (it + 1) % self.cfg["save_interval"] == 0 or out_of_time):
                self.save(os.path.join(self.logger.log_dir, f"model_{it + 1}.pt"))
            if out_of_time:
                print(f"[badminton_rl] time budget of {max_minutes} min reached after "
                      f"{done} iterations", flush=True)
                break
        if self.logger.writer is not None:
            self.save(os.path.join(self.logger.log_dir, LAST_NAME))
            self.logger.stop_logging_writer()
        return done
