"""Our sync-free Gaussian draws exactly what rsl-rl's draws (same generator state)."""

from __future__ import annotations

import pytest
import torch
from rsl_rl.modules import GaussianDistribution as RslGaussian

from badminton_rl.rl.distributions import GaussianDistribution


@pytest.mark.parametrize("std_type", ["scalar", "log"])
def test_samples_log_prob_and_state_dict_match_rsl_rl(std_type):
    ours, theirs = GaussianDistribution(21, 0.7, std_type=std_type), RslGaussian(21, 0.7, std_type=std_type)
    ours.load_state_dict(theirs.state_dict())  # same keys both ways
    mean = torch.randn(64, 21)
    ours.update(mean)
    theirs.update(mean)
    torch.manual_seed(3)
    a = ours.sample()
    torch.manual_seed(3)
    b = theirs.sample()
    assert torch.equal(a, b)
    assert torch.equal(ours.log_prob(a), theirs.log_prob(a))
    assert not a.requires_grad
    # the samples do spread with the std
    assert (a - mean).std().item() == pytest.approx(0.7, rel=0.1)


def test_sample_before_update_is_a_clear_error():
    with pytest.raises(RuntimeError, match="before update"):
        GaussianDistribution(3).sample()


def test_agent_config_uses_it():
    from badminton_rl.train import compose_config

    cfg = compose_config(["num_envs=2"])
    assert cfg.agent.actor.distribution_cfg.class_name == (
        "badminton_rl.rl.distributions.GaussianDistribution")
