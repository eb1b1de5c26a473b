"""The badminton task: N batched worlds of the humanoid hitting scheduled targets (rsl-rl VecEnv).

The class only orders the step; the pieces live in ``mdp/`` (state, targets, observations,
terminations, randomisation) and ``rewards/``. One control step (0.02 s):

1. check the actions, ``ctrl = home + action_scale * action``; pushes (when due);
2. ``decimation`` physics steps on the device (one CUDA graph on a GPU);
3. counters (episode step, foot air/contact timers) advance, then the typed state is read;
4. rewards (``RewardManager``, weights from the stage config); hit metrics at the instants;
5. the hit schedule advances; falls / invalid physics terminate, the schedule's end times out;
6. finished worlds reset themselves (fresh spawn, schedule, randomised parameters);
7. observations: ``policy`` (actor, with history and, when the stage says so, noise) and
   ``critic`` (privileged, noise-free).

The step is written as a fixed plan of torch segments and Warp launches (:meth:`_plan`). On a
GPU with ``cuda_graph`` on (the default), the torch segments are captured as CUDA graphs at
the third step and replayed from then on (:mod:`badminton_rl.envs.step_graph`); elsewhere
the same segments run eagerly. Returned tensors are fresh every step in both modes.
"""

from __future__ import annotations

import dataclasses
import time

import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from badminton_rl.cfgutil import ConfigError
from badminton_rl.envs.config import EnvConfig
from badminton_rl.envs.datasets import load_or_generate
from badminton_rl.envs.hitlog import HitLog
from badminton_rl.envs.stage import build_stage, inherited_sigmas
from badminton_rl.envs.step_graph import StepGraphs
from badminton_rl.math3d import quat_from_yaw
from badminton_rl.mdp import observations as obs_mod
from badminton_rl.mdp.randomization import DomainRandomizer
from badminton_rl.mdp.robot_view import RobotView
from badminton_rl.mdp.state import MdpState
from badminton_rl.mdp.targets import TargetSchedule
from badminton_rl.mdp.terminations import fallen
from badminton_rl.mdp.timers import FeetTimers
from badminton_rl.sim.simulator import BatchedSim

OBS_GROUPS = {"actor": ["policy"], "critic": ["critic"]}


class BadmintonEnv(VecEnv):
    def __init__(self, cfg: EnvConfig):
        self.cfg = cfg
        self.num_envs = cfg.num_envs
        stage = cfg.stage or {}
        self.randomize = bool(stage.get("domain_rand", False))
        self.obs_noise = bool(stage.get("obs_noise", False))
        if self.randomize:
            fields = set(cfg.sim.randomize_fields) | set(cfg.domain_rand.model_fields())
            cfg.sim.randomize_fields = sorted(fields)
        self.sim = BatchedSim(cfg.sim)
        self.device = self.sim.torch_device
        dev, n = self.device, self.num_envs
        self.use_graph = bool(cfg.cuda_graph) and self.sim.is_cuda
        if self.use_graph:  # a CUDA graph capture registers the default generator
            self.gen = torch.cuda.default_generators[dev.index or 0]
        else:
            self.gen = torch.Generator(device=dev)
        self.gen.manual_seed(int(cfg.seed))

        self.view = RobotView(self.sim, cfg.robot)
        self.info = self.view.info
        self.num_actions = len(self.info.joint_names)
        self.dt = self.sim.cfg.control_dt
        self.dataset = load_or_generate(cfg.dataset)
        self.schedule = TargetSchedule(self.dataset, n, self.dt, cfg.schedule, dev,
                                       need_flights=cfg.obs.variant == "prediction_free")
        self.timers = FeetTimers(n, 2, self.dt, dev)
        self.obs = obs_mod.ObservationBuilder(cfg.obs, n, dev)
        # terms computed per step: the actor's and the history frame's, each once
        self._obs_terms = list(dict.fromkeys(cfg.obs.actor_terms + obs_mod.HISTORY_TERMS))
        self.rewards, self.curriculum = build_stage(stage, n, dev, self.dt)
        self.stage_name = str(stage.get("name", ""))
        # inherit_sigmas (S3): a resume takes the swing sigmas where S2's curriculum left them
        self._inherit_sigmas = bool(stage.get("inherit_sigmas", False))
        self.inherited_sigmas: dict | None = None
        self._compute_rewards = self.rewards.compute
        self._sigmas: dict[str, torch.Tensor] = {}
        self.rand = DomainRandomizer(self.sim, cfg.domain_rand, cfg.robot.base_body,
                                     self.view.dadr, enabled=self.randomize)
        self.hitlog = HitLog(n, dev, self.rewards.term_names)
        if cfg.compile or self.use_graph:
            self._tensor_sigmas()
        if cfg.compile:
            self._compile_hot_path()

        self.actions = torch.zeros(n, self.num_actions, device=dev)
        self.prev_actions = torch.zeros_like(self.actions)
        self.joint_vel_prev = torch.zeros_like(self.actions)
        self._act_in = torch.zeros_like(self.actions)  # the step's input (a fixed address)
        self._joint_vel_now = torch.zeros_like(self.actions)  # carried to the next step
        self._out: dict[str, torch.Tensor] = {}
        self._graphs: StepGraphs | None = None
        self._graph_cls = StepGraphs  # EmulatedGraphs checks graph safety on any device (tests)
        self._eager_steps = 0
        self.episode_length_buf = torch.zeros(n, dtype=torch.long, device=dev)
        self._no_fall = torch.zeros(n, dtype=torch.bool, device=dev)  # MdpState.fell off the step
        max_flight = int(self.schedule.flight_steps.max().item())
        delay = round(cfg.schedule.start_delay_s[1] / self.dt)
        self.max_episode_length = (delay + cfg.schedule.num_targets * max_flight
                                   + self.schedule.recovery_steps)
        self.iteration = 0
        self._steps_since_flush = 0
        self._flush_wall = time.perf_counter()
        # non-finite actions on a GPU: worlds seen since the last log flush (no sync per step)
        self._defer_action_check = self.sim.is_cuda
        self._bad_actions = torch.zeros(n, dtype=torch.bool, device=dev)
        self._reset_begin(torch.ones(n, dtype=torch.bool, device=dev))
        self._reset_physics()
        self._seg_observe()  # finishes the reset, reads the state, observes
        self._obs = self._collect_obs(clone=False)

    # ------------------------------------------------------------------ VecEnv API
    def get_observations(self) -> TensorDict:
        return self._obs

    def step(self, actions: torch.Tensor):
        self._check_actions(actions)
        self._act_in.copy_(actions)
        if self.use_graph and self._graphs is None and self._eager_steps >= 2:
            self._graphs = self._graph_cls(self._plan(), getattr(self.sim, "_stream", None))
            self._graphs.capture_and_run()
        elif self._graphs is not None:
            self._graphs.replay()
        else:
            StepGraphs.run_eager(self._plan())
            self._eager_steps += 1
        graphed = self._graphs is not None
        o = self._out
        reward, dones, time_out = (o[k].clone() if graphed else o[k]
                                   for k in ("reward", "dones", "time_out"))
        self._obs = self._collect_obs(clone=graphed)
        self.hitlog.tick()
        extras = {"time_outs": time_out, "log": self._maybe_flush()}
        return self._obs, reward, dones, extras

    def randomize_episode_phase(self) -> None:
        """Spread the worlds' first episodes over the schedule (rsl-rl's
        ``init_at_random_ep_len``, done so that the schedule stays consistent): each world
        starts at a uniformly drawn one of its ``num_targets`` targets, so its first episode has
        1..num_targets hits and the worlds' resets do not all fall together (a synchronized
        start gives ~20 iterations of rollouts from one episode phase, and the start of every
        resumed chunk had one). Only before the first step, while every world is at step 0.
        """
        if self._eager_steps or self._graphs is not None:
            raise RuntimeError("randomize_episode_phase() must come before the first step()")
        first = torch.randint(0, self.schedule.k_max, (self.num_envs,), device=self.device,
                              generator=self.gen)
        self.schedule.skip_ahead(first)
        self._observe_now(torch.ones(self.num_envs, dtype=torch.bool, device=self.device))
        self._obs = self._collect_obs(clone=False)

    # ------------------------------------------------------------------ the step's plan
    def _plan(self) -> list[tuple[str, object]]:
        s = self.sim
        return [("torch", self._seg_act), ("warp", s.step), ("torch", self._seg_outcome),
                ("warp", s.reset_data), ("torch", self._seg_reset_write), ("warp", s.forward),
                ("torch", self._seg_observe)]

    def _seg_act(self) -> None:
        """Actions in, PD targets out; pushes when due."""
        self.prev_actions.copy_(self.actions)
        self.actions.copy_(self._act_in.clamp(-self.cfg.clip_actions, self.cfg.clip_actions))
        self.joint_vel_prev.copy_(self._joint_vel_now)
        self.sim.ctrl[:, self.view.act_ids] = (self.info.default_joint_pos
                                               + self.cfg.action_scale * self.actions)
        self.rand.push(self.episode_length_buf, self.gen)

    def _seg_outcome(self) -> None:
        """After the physics: state, rewards, hit metrics, terminations; resets staged."""
        self.episode_length_buf += 1
        feet = self.view.feet_raw()
        self.timers.update(feet["contact"], feet["pos_w"][..., 2])
        state = self._read_state(feet)
        invalid = self.sim.invalid_worlds()
        self.sim.tally_overflow()  # before the resets clear the bits
        fell = fallen(state, self.cfg.termination) & ~invalid
        state.fell = fell  # for the termination cost
        reward = torch.nan_to_num(self._compute_rewards(state), nan=0.0, posinf=0.0, neginf=0.0)
        reward = torch.where(invalid, 0.0, reward)
        self.hitlog.record(state, self.dt)
        self.hitlog.record_terms(self.rewards)
        self.schedule.advance(state.target.hit_now)

        time_out = self.schedule.done(self.episode_length_buf) & ~fell & ~invalid
        dones = fell | invalid | time_out
        # after the last instant the last target stays active with its instant in the past
        late = fell & (state.target.targets_left == 1) & (state.target.time_to_hit < 0)
        self.hitlog.end_episodes(dones, fell, invalid, self.rewards, fell_after_last=late)
        self.step_state, self.last_fell, self.last_invalid = state, fell, invalid
        self.last_fell_after_last = late  # (the eval counts these too)
        self._out.update(reward=reward, dones=dones, time_out=time_out)
        self._reset_begin(dones)

    def _seg_reset_write(self) -> None:
        self.sim.reset_write(self._reset_mask, qpos=self._spawn)
        self.sim.mark_overflow_seen()  # after reset_data; bits the forward raises count next step

    def _seg_observe(self) -> None:
        """After the resets: fresh episode bookkeeping, the new state and the observations."""
        self._reset_finish(self._reset_mask)
        self._observe_now(self._reset_mask)

    def _observe_now(self, reset_mask: torch.Tensor) -> None:
        self._state = self._read_state()
        self._joint_vel_now.copy_(self._state.robot.joint_vel)
        policy, critic = self._observe(self._state, reset_mask)
        self._out.update(policy=policy, critic=critic)

    def _collect_obs(self, clone: bool) -> TensorDict:
        pol, cri = self._out["policy"], self._out["critic"]
        if clone:
            pol, cri = pol.clone(), cri.clone()
        return TensorDict({"policy": pol, "critic": cri}, batch_size=[self.num_envs],
                          device=self.device)

    # ------------------------------------------------------------------ pieces
    def _check_actions(self, actions: torch.Tensor) -> None:
        """The shape at once; with ``cfg.check_actions``, non-finite actions (NaN/inf).

        On CPU a non-finite action raises at once, before the step. On a CUDA device that would
        cost a host sync every step, so the check is deferred: the bad worlds are OR-ed into a
        device mask and the ``ValueError`` (naming every world with a non-finite action since
        the last flush) is raised at the next log flush (:meth:`_maybe_flush`, every
        ``log_interval`` steps, which syncs anyway). The steps in between have run with those
        actions (such a world usually goes invalid and is reset).
        """
        if actions.shape != (self.num_envs, self.num_actions):
            raise ValueError(f"actions must have shape ({self.num_envs}, {self.num_actions}), "
                             f"got {tuple(actions.shape)}")
        if self.cfg.check_actions:
            bad = ~torch.isfinite(actions).all(-1)
            if self._defer_action_check:
                self._bad_actions |= bad  # checked in _maybe_flush
            elif bad.any():
                self._raise_bad_actions(bad)

    @staticmethod
    def _raise_bad_actions(bad: torch.Tensor) -> None:
        worlds = bad.nonzero().flatten().tolist()
        raise ValueError(f"non-finite actions in world(s) {worlds[:20]}"
                         f"{' ...' if len(worlds) > 20 else ''}")

    def _read_state(self, feet: dict | None = None) -> MdpState:
        v = self.view
        return MdpState(
            info=self.info,
            robot=v.robot(self.actions, self.prev_actions, self.joint_vel_prev),
            feet=v.feet(self.timers, feet),
            racket=v.racket(),
            target=self.schedule.state(self.episode_length_buf),
            episode_time=self.episode_length_buf.float() * self.dt,
            fell=self._no_fall,
        )

    def _spawn_qpos(self) -> torch.Tensor:
        c, n, dev, g = self.cfg.init, self.num_envs, self.device, self.gen
        u = lambda lo_hi, *shape: (torch.rand(*shape, device=dev, generator=g)
                                   * (lo_hi[1] - lo_hi[0]) + lo_hi[0])
        qpos = self.sim.home_qpos.expand(n, -1).clone()
        qpos[:, 0] = u(c.pos_x, n)
        qpos[:, 1] = u(c.pos_y, n)
        qpos[:, 3:7] = quat_from_yaw(u(c.yaw, n))
        noise = u((-c.joint_noise, c.joint_noise), n, self.num_actions)
        lo, hi = self.info.joint_pos_limits[:, 0], self.info.joint_pos_limits[:, 1]
        qpos[:, self.view.qadr] = torch.clamp(qpos[:, self.view.qadr] + noise, lo, hi)
        return qpos

    def _reset(self, mask: torch.Tensor) -> None:
        """Reset the masked worlds now, outside the step (eagerly; tests and tools)."""
        self._reset_begin(mask)
        self._reset_physics()
        self._reset_finish(mask)

    def _reset_physics(self) -> None:
        """The staged worlds' physics reset, outside the step (the plan has these pieces as
        separate segments, so that a capture keeps the Warp launches out of torch graphs)."""
        self.sim.reset_data()
        self._seg_reset_write()
        self.sim.forward()

    def _reset_begin(self, mask: torch.Tensor) -> None:
        """Stage the reset of the masked worlds: new parameters and spawn (no host sync)."""
        self.rand.sample(mask, self.gen)
        self._spawn = self._spawn_qpos()
        self._reset_mask = mask
        self.sim.reset_begin(mask)

    def _reset_finish(self, mask: torch.Tensor) -> None:
        """After the physics reset: fresh schedule, timers, reward sums, action buffers."""
        self.schedule.resample(mask, self.gen)
        self.timers.reset(mask)
        self.rewards.reset(mask)
        for buf in (self.actions, self.prev_actions, self.joint_vel_prev):
            buf.masked_fill_(mask.unsqueeze(-1), 0.0)
        self.episode_length_buf.masked_fill_(mask, 0)

    def _observe(self, s: MdpState, reset_mask: torch.Tensor
                 ) -> tuple[torch.Tensor, torch.Tensor]:
        terms = obs_mod.compute_terms(s, self._obs_terms)
        if self.obs_noise:
            terms = obs_mod.add_noise(terms, self.cfg.obs.noise, self.gen)
        frame = self.obs.frame(terms)
        self.obs.push(frame)
        self.obs.reset_history(reset_mask, frame)
        shuttle = None
        if self.cfg.obs.variant == "prediction_free":
            shuttle = self.schedule.shuttle_history(self.episode_length_buf,
                                                    self.cfg.obs.shuttle_frames)
        return self.obs.actor(terms, shuttle), self.obs.critic(s)

    def _maybe_flush(self) -> dict:
        self._steps_since_flush += 1
        if self._steps_since_flush < self.cfg.log_interval:
            return {}
        if self._defer_action_check and self.cfg.check_actions:
            bad = self._bad_actions.clone()
            self._bad_actions.zero_()
            if bad.any():  # a host sync once per log interval (the flush below syncs anyway)
                self._raise_bad_actions(bad)
        now = time.perf_counter()
        log = self.hitlog.flush()
        log["Perf/env_steps_per_s"] = (self._steps_since_flush * self.num_envs
                                       / max(now - self._flush_wall, 1e-9))
        # MuJoCo-Warp overflow events since the last flush, per bit that occurred (a fatal bit
        # ends its world's episode as invalid; the solver's and line search's caps do not)
        for flag, n in self.sim.pop_overflow_events().items():
            log[f"Sim/overflow_events_{flag}"] = float(n)
        if self.curriculum is not None:
            self.iteration += 1
            sig = self.curriculum.update(self.iteration, log.get("Hit/success_rate"),
                                         pos_err=log.get("Hit/pos_err"),
                                         ori_err=log.get("Hit/ori_err"))
            for k, v in sig.items():
                log[f"Curriculum/{k}"] = float(v)
            log["Curriculum/progress"] = float(self.curriculum.progress)
            self._set_sigmas(sig)
        self._steps_since_flush = 0
        self._flush_wall = now
        return log

    def deploy_metadata(self) -> dict:
        """What a robot-side loop needs to rebuild observations and apply actions."""
        from badminton_rl.sim import robot_spec

        i = self.info
        return {
            "obs_variant": self.cfg.obs.variant,
            "obs_config": dataclasses.asdict(self.cfg.obs),
            "actor_layout": obs_mod.actor_layout(self.cfg.obs),
            "critic_layout": obs_mod.critic_layout(),
            "joint_names": list(i.joint_names),
            "action_scale": self.cfg.action_scale,
            "clip_actions": self.cfg.clip_actions,
            "home_joint_pos": i.default_joint_pos.tolist(),
            "joint_pos_limits": i.joint_pos_limits.tolist(),
            "joint_torque_limits": i.joint_torque_limits.tolist(),
            "pd_gains": {j: list(robot_spec.PD_GAINS_BY_JOINT[j]) for j in i.joint_names},
            "control_dt": self.dt,
            "physics_dt": self.sim.cfg.dt,
        }

    def _tensor_sigmas(self) -> None:
        """The curriculum's sigmas as 0-d tensors updated in place: tightening them neither
        recompiles (``compile``: a Python float would be a guard) nor needs a new capture
        (``cuda_graph``: a float would be baked into the graph)."""
        if self.curriculum is not None and self.curriculum.term in self.rewards.term_names:
            self._sigmas = {k: torch.tensor(float(v), device=self.device)
                            for k, v in self.curriculum.sigmas().items()}
            self.rewards.set_params(self.curriculum.term, **self._sigmas)

    def _compile_hot_path(self) -> None:
        """``torch.compile`` the reward terms and the hit metrics (``env.compile=true``)."""
        self._compute_rewards = torch.compile(self.rewards.compute, dynamic=False)
        self.hitlog.record = torch.compile(self.hitlog.record, dynamic=False)

    def _set_sigmas(self, sig: dict[str, float]) -> None:
        if self.curriculum is None or self.curriculum.term not in self.rewards.term_names:
            return
        if self._sigmas:
            for k, v in sig.items():
                self._sigmas[k].fill_(float(v))
        else:
            self.rewards.set_params(self.curriculum.term, **sig)

    # ------------------------------------------------------------------ checkpoint helpers
    def state_dict(self) -> dict:
        """Training state of the env that a resume must restore (the S2 curriculum)."""
        return {"iteration": self.iteration,
                "curriculum": None if self.curriculum is None else self.curriculum.state_dict(),
                "inherited_sigmas": self.inherited_sigmas}

    def load_state_dict(self, sd: dict) -> None:
        self.iteration = int(sd.get("iteration", 0))
        if self.curriculum is not None and sd.get("curriculum") is not None:
            self.curriculum.load_state_dict(sd["curriculum"])
            self._set_sigmas(self.curriculum.sigmas())
        elif self._inherit_sigmas:
            (self._inherit if self.curriculum is None else self._curriculum_from_inherited)(sd)

    def _curriculum_from_inherited(self, sd: dict) -> None:
        """A stage with a curriculum and ``inherit_sigmas`` resumed from a checkpoint without a
        curriculum state (an S3 one): the curriculum starts at the level nearest the sigmas that
        checkpoint trained with, not at its loose end."""
        got = inherited_sigmas(sd)
        if got is None:  # an S1 checkpoint: nothing to go on from; the loose start is right
            return
        term, sig = got
        c = self.curriculum
        try:
            if term != c.term:
                raise ConfigError(f"its sigmas are of {term!r}, the curriculum's term is "
                                  f"{c.term!r}")
            level = c.start_near(sig["sigma_p"])
        except ConfigError as why:
            print(f"[badminton_rl] {self.stage_name}: the resumed checkpoint has swing sigmas "
                  f"(sigma_p {sig['sigma_p']:.4g}, sigma_r {sig['sigma_r']:.4g}) but no "
                  f"curriculum state, and {why}: the curriculum starts at its loose end",
                  flush=True)
            return
        now = c.sigmas()
        self._set_sigmas(now)
        print(f"[badminton_rl] {self.stage_name}: the curriculum starts at level {level} of "
              f"{c.cfg.num_levels} (sigma_p {now['sigma_p']:.4g}, sigma_r {now['sigma_r']:.4g}),"
              f" the nearest in sigma_p to the resumed checkpoint's ({sig['sigma_p']:.4g}, "
              f"{sig['sigma_r']:.4g})", flush=True)

    def _inherit(self, sd: dict) -> None:
        """``inherit_sigmas``: the resumed checkpoint's last curriculum sigmas (or the ones it
        inherited itself) replace this stage's fixed params of that term."""
        got = inherited_sigmas(sd)
        if got is None or got[0] not in self.rewards.term_names:
            return
        if self._graphs is not None:
            raise RuntimeError("load_state_dict after the step graphs were captured: the "
                               "inherited sigmas would not reach them; load before stepping")
        term, sig = got
        own = {k: self.rewards.params[term][k] for k in sig}
        self.rewards.set_params(term, **sig)
        self.inherited_sigmas = {"term": term, **sig}
        print(f"[badminton_rl] {self.stage_name}: {term} sigmas from the resumed checkpoint "
              f"(inherit_sigmas): sigma_p {sig['sigma_p']:.4g}, sigma_r {sig['sigma_r']:.4g} "
              f"(this stage's config: {own['sigma_p']:.4g}, {own['sigma_r']:.4g})", flush=True)
