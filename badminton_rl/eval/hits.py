"""Run a policy on held-out targets and report the paper's hit metrics.

Success at a scheduled instant: racket-centre position error < 0.10 m and racket-normal error
< 0.2 rad. The report has the success rate, mean and percentiles of both errors, racket speed at
impact (norm and along the target normal), falls per episode (and how many came after the
episode's last instant), and energy (sum |tau * qd| dt) and
torque (sum tau^2 dt) per hit, averaged over the whole run, the energy also per joint and per
group of joints (legs, waist, left arm, racket arm): where S3's saving against S1+S2 is.
"""

from __future__ import annotations

import time
from typing import Any

import torch

from badminton_rl.sim import robot_spec

#: the paper's hit success: position error below POS_TOL (m) and normal error below ORI_TOL (rad)
POS_TOL = 0.10
ORI_TOL = 0.2


def hit_success(pos_err: torch.Tensor, ori_err: torch.Tensor) -> torch.Tensor:
    """Bool per instant: within both bounds (the paper's success)."""
    return (pos_err < POS_TOL) & (ori_err < ORI_TOL)


def success_split(pos_err: torch.Tensor, ori_err: torch.Tensor) -> dict[str, float]:
    """Which bound a hit misses: the fractions of instants within the position bound, within
    the normal bound, and within both (the success rate)."""
    if pos_err.numel() == 0:
        return {"success_rate": 0.0, "position_ok_rate": 0.0, "normal_ok_rate": 0.0}
    p_ok, o_ok = pos_err < POS_TOL, ori_err < ORI_TOL
    return {"success_rate": hit_success(pos_err, ori_err).float().mean().item(),
            "position_ok_rate": p_ok.float().mean().item(),
            "normal_ok_rate": o_ok.float().mean().item()}


#: the joint groups of the energy split, by joint name
JOINT_GROUPS: dict[str, tuple[str, ...]] = {
    "legs": robot_spec.LEG_JOINTS,
    "waist": robot_spec.WAIST_JOINTS,
    "left_arm": tuple(j for j in robot_spec.ARM_JOINTS if j not in robot_spec.RACKET_ARM_JOINTS),
    "racket_arm": robot_spec.RACKET_ARM_JOINTS,
}


def energy_split(per_joint: torch.Tensor, names: list[str], hits: int) -> dict[str, dict]:
    """Energy per hit per joint and per group (``JOINT_GROUPS``) from the run's energy per joint
    (J, in the env's joint order ``names``); a joint of no group is reported alone."""
    per_hit = {n: float(v) / max(hits, 1) for n, v in zip(names, per_joint.tolist())}
    groups = {g: sum(per_hit[j] for j in js if j in per_hit) for g, js in JOINT_GROUPS.items()}
    return {"energy_per_hit_by_joint_J": per_hit, "energy_per_hit_by_group_J": groups}


def _stats(x: torch.Tensor) -> dict[str, float]:
    if x.numel() == 0:
        return {}
    q = torch.quantile(x.double(), torch.tensor([0.5, 0.9, 0.95, 0.99], dtype=torch.float64))
    return {"mean": x.mean().item(), "std": x.std().item() if x.numel() > 1 else 0.0,
            "p50": q[0].item(), "p90": q[1].item(), "p95": q[2].item(), "p99": q[3].item(),
            "max": x.max().item()}


def with_action_noise(policy, std: float, seed: int = 0, device: str | torch.device = "cpu"):
    """``policy`` with Gaussian noise of ``std`` (in action units, like the actor's learned
    ``Policy/mean_std``) added to each action it returns: the actor as it explores in training.
    The noise has its own generator on ``device`` (where the actions are), seeded with ``seed``,
    so a noisy eval repeats exactly; ``std`` 0 returns ``policy`` itself."""
    if std < 0:
        raise ValueError(f"action noise std must be >= 0, got {std}")
    if std == 0:
        return policy
    gen = torch.Generator(device=device)
    gen.manual_seed(seed)

    def noisy(obs: torch.Tensor) -> torch.Tensor:
        a = policy(obs)
        return a + std * torch.randn(a.shape, generator=gen, device=a.device, dtype=a.dtype)

    return noisy


@torch.inference_mode()
def evaluate(env, policy, n_targets: int, max_steps: int | None = None,
             progress: bool = True) -> dict[str, Any]:
    """Step ``env`` with ``policy`` (obs tensor -> action tensor) until ``n_targets`` instants
    have passed and every world has ended at least one episode (so that falls per episode
    counts whole episodes), or ``max_steps``. Errors are reported on the first ``n_targets``
    instants; energy and torque per hit over all steps and instants."""
    dev = env.device
    obs = env.get_observations()
    pos, ori, speed, speed_n = [], [], [], []
    energy = torch.zeros(env.num_actions, device=dev)  # per joint, summed at the end
    torque = torch.zeros((), device=dev)
    episodes = falls = invalid = falls_after_last = 0
    steps, hits = 0, 0
    max_steps = max_steps or 50 * env.max_episode_length
    ended = torch.zeros(env.num_envs, dtype=torch.bool, device=dev)
    t0 = time.perf_counter()
    while (hits < n_targets or not bool(ended.all())) and steps < max_steps:
        actions = policy(obs["policy"].to(dev))
        obs, _, dones, _ = env.step(actions)
        steps += 1
        last = env.hitlog.last
        m = last["mask"]
        s = env.step_state
        energy += (s.robot.joint_torque * s.robot.joint_vel).abs().sum(0) * env.dt
        torque += s.robot.joint_torque.square().sum() * env.dt
        if m.any():
            pos.append(last["pos_err"][m])
            ori.append(last["ori_err"][m])
            speed.append(last["speed"][m])
            speed_n.append(last["speed_normal"][m])
            hits += int(m.sum())
        episodes += int(dones.sum())
        ended |= dones
        falls += int(env.last_fell.sum())
        falls_after_last += int(env.last_fell_after_last.sum())
        invalid += int(env.last_invalid.sum())
        if progress and steps % 250 == 0:
            print(f"  [eval] step {steps}: {hits}/{n_targets} instants, {episodes} episodes, "
                  f"{falls} falls", flush=True)
    cat = lambda xs: torch.cat(xs)[:n_targets].cpu() if xs else torch.zeros(0)
    pe, oe, sp, sn = cat(pos), cat(ori), cat(speed), cat(speed_n)
    n = int(pe.numel())
    return {
        "targets": n,
        **success_split(pe, oe),
        "position_error_m": _stats(pe),
        "normal_error_rad": _stats(oe),
        "swing_speed_mps": _stats(sp),
        "swing_speed_along_normal_mps": _stats(sn),
        "episodes_ended": episodes,
        "worlds_with_an_ended_episode": int(ended.sum()),
        "falls": falls,
        "falls_per_episode": falls / max(episodes, 1),
        "episodes_with_fall_fraction": falls / max(episodes, 1),
        # falls once the episode's last instant has passed (in the recovery before its time-out)
        "falls_after_last_instant": falls_after_last,
        "invalid_physics_resets": invalid,
        "energy_per_hit_J": energy.sum().item() / max(hits, 1),
        **energy_split(energy.cpu(), list(env.info.joint_names), hits),
        "torque_sq_per_hit": torque.item() / max(hits, 1),
        "env_steps": steps * env.num_envs,
        "wall_s": time.perf_counter() - t0,
    }

