"""rsl-rl's PPO with an update that never waits for the GPU, captured as one CUDA graph.

rsl-rl 5.5.1's ``PPO.update`` runs ``num_learning_epochs x num_mini_batches`` (5 x 2 with our defaults) optimizer
steps, each a few hundred small kernel launches from Python, and synchronises with the GPU four
times per mini-batch: the adaptive learning rate compares the KL on the host, and three
``.item()`` read the losses. The update is therefore bound by the host (on this 2-core CPU the
update of 4 worlds takes as long as the one of 4096 worlds on an H200: ~0.15-0.2 s).

:class:`SyncFreePPO` computes the same update with everything kept on the device:

* the learning rate is a device tensor (``AdamW(fused=True)`` reads it there), adapted from the
  KL with ``torch.where`` exactly as rsl-rl's ``if``/``elif`` does (same thresholds and bounds);
* the losses are summed on the device and read once at the end, with the learning rate, and
  with two diagnostics rsl-rl does not return (``kl``: the mean KL the adaptive rate reads;
  ``clip_fraction``: the share of samples outside the clip range), logged as ``Loss/kl`` and
  ``Loss/clip_fraction``;
* on CUDA (``cuda_graph=True``) the mini-batch steps (forward, KL, learning rate, losses,
  backward, gradient clipping, AdamW) are captured once as a CUDA graph and replayed with one
  launch per update; the first update runs eagerly on a side stream and is the graph's warm-up.

Same mini-batches (one ``torch.randperm`` per update, drawn as rsl-rl draws it), same losses,
same order of operations; the optimizer is rsl-rl's (Adam or AdamW, same hyper-parameters), fused instead of
for-each (rounding differs at ~1e-7; ``tests/test_ppo_update.py`` holds the weights and losses
to rsl-rl's update). Unsupported configurations (recurrent models, RND, symmetry, several GPUs)
use rsl-rl's update unchanged. Select it in ``conf/agent/ppo.yaml``
(``algorithm.class_name: badminton_rl.rl.ppo.SyncFreePPO``).
"""

from __future__ import annotations

import torch
from rsl_rl.algorithms import PPO
from tensordict import TensorDict
from torch import nn

from badminton_rl.capture import no_gc_during_capture

__all__ = ["SyncFreePPO"]

# rsl-rl's three losses, then two diagnostics of each update (means over its mini-batch steps):
# the KL between the rollout's policy and the policy before each step (what the adaptive learning
# rate reads), and the share of samples whose probability ratio left the clip range
_LOSSES = ("value", "surrogate", "entropy", "kl", "clip_fraction")
_STOCK_FLAGS = {"fused": None, "foreach": None, "capturable": False}


def _fused_flags(lr: torch.Tensor) -> dict:
    """The optimizer flags of the sync-free update: fused, and capturable on CUDA (graph
    capture needs it)."""
    return {"fused": True, "foreach": None, "capturable": lr.device.type == "cuda"}


def _fused_adam(old: torch.optim.Optimizer, lr: torch.Tensor) -> torch.optim.Optimizer:
    """The same parameters and hyper-parameters in a fused Adam/AdamW with a tensor lr."""
    cls = type(old)
    if cls not in (torch.optim.Adam, torch.optim.AdamW):
        raise TypeError(f"SyncFreePPO needs algorithm.optimizer adam or adamw, got {cls.__name__}")
    params = [p for g in old.param_groups for p in g["params"]]
    g = old.param_groups[0]
    new = cls(params, lr=lr, betas=g["betas"], eps=g["eps"], weight_decay=g["weight_decay"],
              amsgrad=g["amsgrad"], **_fused_flags(lr))
    if old.state:
        new.load_state_dict(old.state_dict())
    return new


class SyncFreePPO(PPO):
    def __init__(self, *args, cuda_graph: bool = True, **kwargs):
        super().__init__(*args, **kwargs)
        self.cuda_graph = bool(cuda_graph) and torch.device(self.device).type == "cuda"
        self._lr = torch.tensor(float(self.learning_rate), dtype=torch.float32, device=self.device)
        self.optimizer = _fused_adam(self.optimizer, self._lr)
        self._sums = torch.zeros(len(_LOSSES), device=self.device)
        self._buf: TensorDict | None = None  # the rollout, flattened, at fixed addresses
        self._perm: torch.Tensor | None = None  # the update's mini-batch permutation
        self._graph: torch.cuda.CUDAGraph | None = None
        self._updates_done = 0

    # ------------------------------------------------------------------ which update
    def fallback_reason(self) -> str | None:
        """Why rsl-rl's own update runs instead (None: the sync-free one runs)."""
        if self.actor.is_recurrent or self.critic.is_recurrent:
            return "recurrent models"
        if self.rnd is not None:
            return "RND"
        if self.symmetry is not None:
            return "symmetry augmentation"
        if self.is_multi_gpu:
            return "several GPUs (gradients are all-reduced between mini-batch steps)"
        return None

    def update(self) -> dict[str, float]:
        if self.fallback_reason() is not None:
            return super().update()
        self._stage_rollout()
        self._lr.fill_(float(self.learning_rate))
        for group in self.optimizer.param_groups:
            group["lr"] = self._lr
        self._sums.zero_()
        if not self.cuda_graph:
            self._run_epochs()
        elif self._graph is None and self._updates_done == 0:
            # the first update is the graph's warm-up (lazy optimizer state, cuBLAS workspaces,
            # autograd's stream set-up), on a side stream as torch.cuda.graph asks
            side = torch.cuda.Stream()
            side.wait_stream(torch.cuda.current_stream())
            with torch.cuda.stream(side):
                self._run_epochs()
            torch.cuda.current_stream().wait_stream(side)
        else:
            if self._graph is None:
                self._capture()
            self._graph.replay()
        self._updates_done += 1
        self._update_normalizers()
        self.storage.clear()
        vals = torch.cat([self._sums, self._lr.view(1)]).tolist()  # the update's one host sync
        self.learning_rate = vals[-1]
        n = self.num_learning_epochs * self.num_mini_batches
        return {k: v / n for k, v in zip(_LOSSES, vals[:-1])}

    def _capture(self) -> None:
        self.optimizer.zero_grad(set_to_none=True)
        torch.cuda.synchronize()
        graph = torch.cuda.CUDAGraph()
        with no_gc_during_capture(), torch.cuda.graph(graph):
            self._run_epochs()
        self._graph = graph

    # ------------------------------------------------------------------ the update's pieces
    def _stage_rollout(self) -> None:
        """Copy the rollout into buffers at fixed addresses (the graph reads them) and draw the
        mini-batch permutation as rsl-rl's ``mini_batch_generator`` does."""
        st = self.storage
        n = st.num_envs * st.num_transitions_per_env
        rollout = TensorDict({
            "obs": st.observations.flatten(0, 1), "actions": st.actions.flatten(0, 1),
            "values": st.values.flatten(0, 1), "returns": st.returns.flatten(0, 1),
            "advantages": st.advantages.flatten(0, 1),
            "old_log_prob": st.actions_log_prob.flatten(0, 1),
            "old_params": {str(i): p.flatten(0, 1) for i, p in enumerate(st.distribution_params)},
        }, batch_size=[n], device=self.device)
        mb = n // self.num_mini_batches
        if self._buf is None:
            self._buf = rollout.clone()
            self._perm = torch.empty(self.num_mini_batches * mb, dtype=torch.long,
                                     device=self.device)
        else:
            self._buf.update_(rollout)
        self._perm.copy_(torch.randperm(self.num_mini_batches * mb, device=self.device))

    def _run_epochs(self) -> None:
        mb = self._perm.shape[0] // self.num_mini_batches
        for _ in range(self.num_learning_epochs):
            for i in range(self.num_mini_batches):
                self._mini_batch_step(self._perm[i * mb:(i + 1) * mb])

    def _adapt_lr(self, kl_mean: torch.Tensor) -> None:
        """rsl-rl's adaptive schedule, on the device: lr / 1.5 (>= 1e-5) above 2 x the KL
        target, lr * 1.5 (<= 1e-2) below half of it (and above 0), else unchanged."""
        lr, d = self._lr, self.desired_kl
        down = torch.clamp(lr / 1.5, min=1e-5)
        up = torch.clamp(lr * 1.5, max=1e-2)
        lr.copy_(torch.where(kl_mean > d * 2.0, down,
                             torch.where((kl_mean < d / 2.0) & (kl_mean > 0.0), up, lr)))

    def _mini_batch_step(self, idx: torch.Tensor) -> None:
        """One of rsl-rl's mini-batch steps (``PPO.update``'s loop body, feed-forward case)."""
        b = self._buf[idx]
        obs, actions, values_old, returns = b["obs"], b["actions"], b["values"], b["returns"]
        advantages, old_log_prob = b["advantages"], b["old_log_prob"]
        params_td = b["old_params"]  # keys "0", "1", ...: rsl-rl's order of the parameters
        old_params = tuple(params_td[k] for k in sorted(params_td.keys(), key=int))
        if self.normalize_advantage_per_mini_batch:
            with torch.no_grad():
                advantages = (advantages - advantages.mean()) / (advantages.std() + 1e-8)
        with torch.amp.autocast(device_type=torch.device(self.device).type,
                                enabled=self.use_mixed_precision, dtype=torch.bfloat16):
            self.actor(obs, stochastic_output=True)
            log_prob = self.actor.get_output_log_prob(actions)
            values = self.critic(obs)
            params = tuple(self.actor.output_distribution_params)
            entropy = self.actor.output_entropy
            with torch.no_grad():
                kl_mean = self.actor.get_kl_divergence(old_params, params).mean()
            if self.desired_kl is not None and self.schedule == "adaptive":
                self._adapt_lr(kl_mean)
            adv = torch.squeeze(advantages)
            ratio = torch.exp(log_prob - torch.squeeze(old_log_prob))
            surrogate = torch.max(-adv * ratio, -adv * torch.clamp(
                ratio, 1.0 - self.clip_param, 1.0 + self.clip_param)).mean()
            if self.use_clipped_value_loss:
                clipped = values_old + (values - values_old).clamp(-self.clip_param, self.clip_param)
                value_loss = torch.max((values - returns).pow(2), (clipped - returns).pow(2)).mean()
            else:
                value_loss = (returns - values).pow(2).mean()
            loss = surrogate + self.value_loss_coef * value_loss - self.entropy_coef * entropy.mean()
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        nn.utils.clip_grad_norm_(self.actor.parameters(), self.max_grad_norm)
        nn.utils.clip_grad_norm_(self.critic.parameters(), self.max_grad_norm)
        self.optimizer.step()
        with torch.no_grad():
            clipped_share = ((ratio - 1.0).abs() > self.clip_param).float().mean()
            self._sums += torch.stack([value_loss.detach(), surrogate.detach(),
                                       entropy.mean().detach(), kl_mean.float(),
                                       clipped_share]).float()

    def _update_normalizers(self) -> None:
        """rsl-rl's normaliser update, keeping each ``_std`` buffer at its address (rsl-rl
        assigns a new tensor, which a captured graph would not see)."""
        obs = self.storage.observations.flatten(0, 1)
        for model in (self.actor, self.critic):
            norm = getattr(model, "obs_normalizer", None)
            old = getattr(norm, "_std", None)
            model.update_normalization(obs)
            if isinstance(old, torch.Tensor) and norm._std is not old:
                old.copy_(norm._std)
                norm._std = old

    # ------------------------------------------------------------------ checkpoints
    def save(self) -> dict:
        data = super().save()
        for group in data["optimizer_state_dict"]["param_groups"]:
            # as rsl-rl's optimizer saves it (a plain float lr, no fused/capturable flags), so
            # that either PPO class reads the checkpoint on either device
            group.update(lr=float(group["lr"]), **_STOCK_FLAGS)
        return data

    def load(self, loaded_dict: dict, load_cfg: dict | None, strict: bool) -> bool:
        out = super().load(loaded_dict, load_cfg, strict)
        self.learning_rate = float(self.learning_rate)
        for group in self.optimizer.param_groups:  # load_state_dict took the saved flags
            group.update(**_fused_flags(self._lr))
        # the optimizer's state tensors are new objects now: a graph captured before would
        # update the old ones, so the next updates warm up and capture again
        self._graph, self._updates_done = None, 0
        return out

