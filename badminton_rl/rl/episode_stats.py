"""Rollout bookkeeping on the device, read by the host once per iteration.

rsl-rl's loop syncs the host with the GPU several times per env step: ``check_nan`` calls
``.any()`` on every observation group, the rewards and the dones, and
``Logger.process_env_step`` does ``(dones > 0).nonzero()`` and two ``.cpu()``. Each sync stops
the CPU from queuing the next step's kernels ahead of the GPU. The two classes here do the
same work with device-side accumulation only and one host transfer at the end of the rollout:

* :class:`NanFlags`: one bool per observation group, rewards and dones, OR-ed every step;
  :meth:`NanFlags.check` raises the ``ValueError`` of ``rsl_rl.utils.check_nan`` (same text,
  same order of checks) once per iteration.
* :class:`EpisodeStats`: per-step snapshots of the return and length of the worlds that
  finished at that step in a preallocated ``(2, num_steps, num_envs)`` buffer (NaN / -1
  elsewhere); :meth:`EpisodeStats.flush` moves it to the host once and extends the logger's
  ``rewbuffer`` / ``lenbuffer`` in the order rsl-rl would have (step by step, worlds in
  ascending index). The running sums are the logger's own ``cur_reward_sum`` /
  ``cur_episode_length``, updated in place, so they carry over between iterations as in rsl-rl.
"""

from __future__ import annotations

import torch

_NAN_MESSAGES = {
    "rewards": "The rewards returned by the environment contain NaN values. This usually "
               "indicates a bug in the environment's reward computation.",
    "dones": "The dones returned by the environment contain NaN values. This usually "
             "indicates a bug in the environment's termination logic.",
}


def _obs_nan_message(key: str) -> str:
    return (f"The observation group '{key}' returned by the environment contains NaN values. "
            "This usually indicates a bug in the environment's step() or reset() function.")


class NanFlags:
    """``rsl_rl.utils.check_nan`` without a host sync per step.

    :meth:`update` ORs ``isnan(x).any()`` of each observation group, the rewards and the dones
    into a bool vector on the device; :meth:`check` reads it once (one sync), clears it and
    raises the first of rsl-rl's errors that applies (observation groups in order, then
    rewards, then dones). Build it outside ``torch.inference_mode`` (its buffer is updated in
    place inside and outside).
    """

    def __init__(self, obs_groups, device):
        self.groups = list(obs_groups)
        self.names = self.groups + ["rewards", "dones"]
        self.flags = torch.zeros(len(self.names), dtype=torch.bool, device=device)

    def update(self, obs, rewards: torch.Tensor, dones: torch.Tensor) -> None:
        found = [torch.isnan(obs[k]).any() for k in self.groups]
        found += [torch.isnan(rewards).any(), torch.isnan(dones).any()]
        self.flags |= torch.stack(found).to(self.flags.device)

    def check(self, where: str = "") -> None:
        flags = self.flags.tolist()  # the one host sync
        self.flags.zero_()
        for i, (name, bad) in enumerate(zip(self.names, flags)):
            if bad:
                msg = _obs_nan_message(name) if i < len(self.groups) else _NAN_MESSAGES[name]
                raise ValueError(msg + (f" ({where})" if where else ""))


class EpisodeStats:
    """The episode bookkeeping of ``rsl_rl.utils.logger.Logger.process_env_step``, on the device.

    Call :meth:`process_env_step` where rsl-rl calls ``logger.process_env_step`` (no host
    sync) and :meth:`flush` once at the end of the rollout (one ``.cpu()``). After the flush,
    ``logger.rewbuffer``, ``logger.lenbuffer``, ``logger.cur_reward_sum``,
    ``logger.cur_episode_length`` and ``logger.ep_extras`` hold exactly what rsl-rl's method
    would have left. As there, nothing happens when ``logger.writer`` is None (ranks other than
    0, no log dir). Intrinsic (RND) rewards are not supported (our runner never passes them).
    If more steps come than ``num_steps`` between flushes, the buffer is flushed early.
    """

    def __init__(self, logger, num_steps: int):
        self.logger = logger
        ref = logger.cur_reward_sum
        self.num_steps = int(num_steps)
        # [0]: return of each world that finished at step t (NaN elsewhere); [1]: its length
        # (-1 elsewhere). Allocated here, outside inference mode.
        self.buf = torch.empty((2, self.num_steps, ref.numel()), dtype=ref.dtype,
                               device=ref.device)
        self._fill = torch.tensor([float("nan"), -1.0], dtype=ref.dtype, device=ref.device)
        self.t = 0

    def process_env_step(self, rewards: torch.Tensor, dones: torch.Tensor,
                         extras: dict) -> None:
        lg = self.logger
        if lg.writer is None:
            return
        if "episode" in extras:
            lg.ep_extras.append(extras["episode"])
        elif "log" in extras:
            lg.ep_extras.append(extras["log"])
        lg.cur_reward_sum += rewards
        lg.cur_episode_length += 1
        if self.t == self.num_steps:
            self.flush()
        done = dones > 0
        torch.where(done, lg.cur_reward_sum, self._fill[0], out=self.buf[0, self.t])
        torch.where(done, lg.cur_episode_length, self._fill[1], out=self.buf[1, self.t])
        lg.cur_reward_sum.masked_fill_(done, 0.0)
        lg.cur_episode_length.masked_fill_(done, 0.0)
        self.t += 1

    def flush(self) -> None:
        """Move the snapshots to the host (one sync) and extend the logger's deques."""
        if self.t == 0:
            return
        host = self.buf[:, : self.t].cpu()
        self.t = 0
        ended = host[1] >= 0  # (steps, worlds); a finished episode has length >= 1
        lg = self.logger
        for dq, vals in ((lg.rewbuffer, host[0][ended]), (lg.lenbuffer, host[1][ended])):
            # boolean indexing walks steps first, then worlds in ascending order: rsl-rl's order
            if dq.maxlen is not None:
                vals = vals[-dq.maxlen:]
            dq.extend(vals.tolist())
