"""rsl-rl's Gaussian action distribution without the host sync in ``sample``.

``torch.distributions.Normal.sample`` calls ``torch.normal(mean, std)``, which checks on the host
that every std is >= 0: one GPU->CPU synchronisation per env step in the rollout, which stops
the CPU from queuing the next step's work while the GPU runs. The std here is already clamped
to ``std_range`` (>= 1e-6) by rsl-rl's ``update``, so the check can never fail;
:class:`GaussianDistribution` draws the same numbers the same way (``normal_(0, 1)``, then
``* std + mean``, which is how ``torch.normal`` computes them) without it.

Select it in ``conf/agent/*.yaml``: ``distribution_cfg.class_name:
badminton_rl.rl.distributions.GaussianDistribution`` (same parameters and state-dict keys as
``rsl_rl.modules.GaussianDistribution``, so checkpoints of either load into the other).
"""

from __future__ import annotations

import torch
from rsl_rl.modules import GaussianDistribution as _RslGaussian

__all__ = ["GaussianDistribution"]


class GaussianDistribution(_RslGaussian):
    def sample(self) -> torch.Tensor:
        d = self._distribution
        if d is None:
            raise RuntimeError("sample() before update(): no distribution parameters yet")
        mean, std = d.loc, d.scale
        shape = torch.broadcast_shapes(mean.shape, std.shape)
        with torch.no_grad():
            eps = torch.empty(shape, dtype=mean.dtype, device=mean.device).normal_()
            return eps.mul_(std).add_(mean)
