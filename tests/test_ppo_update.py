"""SyncFreePPO's update against rsl-rl's PPO.update on the same rollouts (CPU here; the CUDA-graph
form against the eager one: ``pytest -m gpu``)."""

from __future__ import annotations

import copy
from types import SimpleNamespace

import pytest
import torch
from rsl_rl.algorithms import PPO
from tensordict import TensorDict

from badminton_rl.rl.ppo import SyncFreePPO

N_ENVS, N_STEPS, N_ACT = 16, 8, 5


def _cfg(alg_class: str, desired_kl: float, **alg) -> dict:
    dist = {"class_name": "badminton_rl.rl.distributions.GaussianDistribution", "init_std": 1.0,
            "std_type": "scalar"}
    return {
        "num_steps_per_env": N_STEPS, "multi_gpu": None,
        "obs_groups": {"actor": ["policy"], "critic": ["critic"]},
        "actor": {"class_name": "rsl_rl.models.MLPModel", "hidden_dims": [32, 16],
                  "activation": "elu", "obs_normalization": True, "distribution_cfg": dist},
        "critic": {"class_name": "rsl_rl.models.MLPModel", "hidden_dims": [32, 16],
                   "activation": "elu", "obs_normalization": True},
        "algorithm": {"class_name": alg_class, "num_learning_epochs": 3, "num_mini_batches": 4,
                      "clip_param": 0.2, "gamma": 0.99, "lam": 0.95, "value_loss_coef": 1.0,
                      "entropy_coef": 0.005, "learning_rate": 1e-3, "max_grad_norm": 1.0,
                      "optimizer": "adamw", "use_clipped_value_loss": True,
                      "schedule": "adaptive", "desired_kl": desired_kl, **alg},
    }


def _obs(g: torch.Generator, device: str) -> TensorDict:
    return TensorDict({"policy": torch.randn(N_ENVS, 7, generator=g).to(device) * 3 + 1,
                       "critic": torch.randn(N_ENVS, 9, generator=g).to(device)},
                      batch_size=[N_ENVS], device=device)


def _pair(desired_kl: float, device: str = "cpu", **alg) -> tuple[PPO, PPO]:
    env = SimpleNamespace(num_actions=N_ACT, num_envs=N_ENVS)
    obs = _obs(torch.Generator().manual_seed(0), device)
    torch.manual_seed(0)
    ref = PPO.construct_algorithm(obs, env, _cfg("rsl_rl.algorithms.PPO", desired_kl, **alg),
                                  device)
    ours = SyncFreePPO.construct_algorithm(obs, env, _cfg("badminton_rl.rl.ppo.SyncFreePPO",
                                                          desired_kl, **alg), device)
    ours.actor.load_state_dict(ref.actor.state_dict())
    ours.critic.load_state_dict(ref.critic.state_dict())
    return ref, ours


def _rollout(alg: PPO, seed: int, device: str) -> None:
    g = torch.Generator().manual_seed(seed)
    torch.manual_seed(seed)  # the action noise: the same draws for both algorithms
    with torch.inference_mode():
        for _ in range(N_STEPS):
            alg.act(_obs(g, device))
            rew = torch.randn(N_ENVS, generator=g).to(device)
            dones = (torch.rand(N_ENVS, generator=g) < 0.1).to(device)
            extras = {"time_outs": (torch.rand(N_ENVS, generator=g) < 0.05).float().to(device)}
            alg.process_env_step(_obs(g, device), rew, dones, extras)
        alg.compute_returns(_obs(g, device))


def _updates(alg: PPO, n: int, device: str) -> list[tuple[dict, float]]:
    out = []
    for k in range(n):
        _rollout(alg, seed=10 + k, device=device)
        torch.manual_seed(100 + k)  # the mini-batch permutation
        losses = alg.update()
        out.append((losses, float(alg.learning_rate)))
    return out


def _params(alg: PPO) -> list[torch.Tensor]:
    return [p.detach().clone() for p in (*alg.actor.parameters(), *alg.critic.parameters())]


@pytest.mark.parametrize("desired_kl", [0.01, 1e-5, 10.0])  # as configured; lr falls; lr rises
def test_update_matches_rsl_rl(desired_kl):
    ref, ours = _pair(desired_kl)
    a, b = _updates(ref, 3, "cpu"), _updates(ours, 3, "cpu")
    for (la, lra), (lb, lrb) in zip(a, b):
        assert set(lb) == set(la) | {"kl", "clip_fraction"}  # rsl-rl's losses, two diagnostics
        for k in la:
            assert lb[k] == pytest.approx(la[k], rel=1e-4, abs=1e-6), k
        assert lrb == pytest.approx(lra, rel=1e-5)
    if desired_kl == 1e-5:
        assert a[-1][1] < 1e-3  # the schedule did act, both ways
    if desired_kl == 10.0:
        assert a[-1][1] > 1e-3
    for pa, pb in zip(_params(ref), _params(ours)):
        torch.testing.assert_close(pb, pa, rtol=1e-4, atol=1e-5)
    # the normalisers learned the same statistics, and ours kept its buffer
    torch.testing.assert_close(ours.actor.obs_normalizer._std, ref.actor.obs_normalizer._std)
    assert ours.actor.obs_normalizer._std.shape == ref.actor.obs_normalizer._std.shape


@pytest.mark.parametrize("variant", [{"normalize_advantage_per_mini_batch": True},
                                     {"use_clipped_value_loss": False},
                                     {"schedule": "fixed"}, {"optimizer": "adam"}])
def test_update_matches_rsl_rl_in_its_other_settings(variant):
    ref, ours = _pair(0.01, **variant)
    for (la, lra), (lb, lrb) in zip(_updates(ref, 2, "cpu"), _updates(ours, 2, "cpu")):
        for k in la:
            assert lb[k] == pytest.approx(la[k], rel=1e-4, abs=1e-6), k
        assert lrb == pytest.approx(lra, rel=1e-5)
    for pa, pb in zip(_params(ref), _params(ours)):
        torch.testing.assert_close(pb, pa, rtol=1e-4, atol=1e-5)


def _recording_kl(alg: PPO) -> list[float]:
    """Record the mean KL of each of ``alg``'s mini-batch steps (rsl-rl computes it there)."""
    seen, kl_fn = [], alg.actor.get_kl_divergence

    def kl(old, new):
        out = kl_fn(old, new)
        seen.append(float(out.mean()))
        return out
    alg.actor.get_kl_divergence = kl
    return seen


@pytest.mark.parametrize("desired_kl", [0.01, 10.0])
def test_update_reports_the_kl_that_rsl_rl_adapts_to_and_the_clipped_share(desired_kl):
    ref, ours = _pair(desired_kl)
    seen = _recording_kl(ref)
    steps = 3 * 4  # num_learning_epochs x num_mini_batches
    for k, ((_, _), (lb, _)) in enumerate(zip(_updates(ref, 3, "cpu"), _updates(ours, 3, "cpu"))):
        kls = seen[k * steps:(k + 1) * steps]
        assert lb["kl"] == pytest.approx(sum(kls) / steps, rel=1e-4, abs=1e-9)
        assert 0.0 <= lb["clip_fraction"] <= 1.0
    assert len(seen) == 3 * steps
    if desired_kl == 10.0:  # the learning rate rose to 1e-2: the later updates leave the clip range
        assert lb["kl"] > 0.0 and lb["clip_fraction"] > 0.0


def test_clipped_share_is_zero_when_the_policy_cannot_move():
    _, ours = _pair(0.01, schedule="fixed", learning_rate=0.0)
    for losses, _ in _updates(ours, 2, "cpu"):
        assert losses["clip_fraction"] == 0.0
        assert losses["kl"] == pytest.approx(0.0, abs=1e-7)


def test_the_update_moves_the_weights_and_the_rollout_is_cleared():
    _, ours = _pair(0.01)
    before = _params(ours)
    _updates(ours, 1, "cpu")
    assert ours.storage.step == 0
    assert any(not torch.equal(x, y) for x, y in zip(before, _params(ours)))


def test_checkpoint_round_trip_with_plain_float_learning_rate():
    ref, ours = _pair(1e-5)
    _updates(ours, 2, "cpu")
    data = ours.save()
    group = data["optimizer_state_dict"]["param_groups"][0]
    assert type(group["lr"]) is float and group["lr"] == pytest.approx(ours.learning_rate)
    assert not group["fused"] and not group["capturable"]  # a stock optimizer's state
    # rsl-rl's PPO reads our checkpoint, ours reads rsl-rl's (stock optimizer state)
    ref.load(copy.deepcopy(data), None, True)
    assert ref.learning_rate == pytest.approx(ours.learning_rate)
    _updates(ref, 1, "cpu")
    _, fresh = _pair(1e-5)
    fresh.load(ref.save(), None, True)
    assert type(fresh.learning_rate) is float
    assert all(g["fused"] is True for g in fresh.optimizer.param_groups)  # not the saved flags
    _updates(fresh, 1, "cpu")  # the fused optimizer accepts the stock state


def test_unsupported_configurations_use_rsl_rls_update(monkeypatch):
    _, ours = _pair(0.01)
    assert ours.fallback_reason() is None
    monkeypatch.setattr(ours, "is_multi_gpu", True)
    assert "GPUs" in ours.fallback_reason()
    called = []
    monkeypatch.setattr(PPO, "update", lambda self: called.append(1) or {})
    ours.update()
    assert called == [1]


def test_agent_config_selects_it():
    from badminton_rl.train import compose_config

    cfg = compose_config(["num_envs=2"])
    assert cfg.agent.algorithm.class_name == "badminton_rl.rl.ppo.SyncFreePPO"
    assert cfg.agent.algorithm.cuda_graph is True


@pytest.mark.gpu
def test_cuda_graph_update_matches_eager_on_gpu():
    if not torch.cuda.is_available():
        pytest.skip("needs CUDA")  # deselected by the marker on CPU machines anyway
    _, ours = _pair(1e-3, "cuda")
    eager = copy.deepcopy(ours)
    eager.cuda_graph = False
    a, b = _updates(eager, 4, "cuda"), _updates(ours, 4, "cuda")  # ours: warm-up, capture, replays
    assert ours._graph is not None
    for (la, lra), (lb, lrb) in zip(a, b):
        for k in la:
            assert lb[k] == pytest.approx(la[k], rel=1e-3, abs=1e-5), k
        assert lrb == pytest.approx(lra, rel=1e-5)
    for pa, pb in zip(_params(eager), _params(ours)):
        torch.testing.assert_close(pb, pa, rtol=1e-3, atol=1e-4)
    # a resumed run captures its own graph (the checkpoint's optimizer flags are not ours)
    _, resumed = _pair(1e-3, "cuda")
    resumed.load(ours.save(), None, True)
    _updates(resumed, 2, "cuda")
    assert resumed._graph is not None


def test_update_matches_rsl_rl_with_bf16_autocast():
    """``use_mixed_precision`` (bf16 autocast, an issue-8 candidate) is honoured by both, in the
    same way: the same losses and weights as rsl-rl's bf16 update (to ~1e-7 here), not the fp32
    ones (bf16 changes the surrogate loss by up to ~30 % on these small rollouts)."""
    ref, ours = _pair(0.01, use_mixed_precision=True)
    fp32, _ = _pair(0.01)
    a, b, c = _updates(ref, 2, "cpu"), _updates(ours, 2, "cpu"), _updates(fp32, 2, "cpu")
    for (la, _), (lb, _) in zip(a, b):
        for k in la:
            assert lb[k] == pytest.approx(la[k], rel=1e-4, abs=1e-6), k
    for pa, pb in zip(_params(ref), _params(ours)):
        torch.testing.assert_close(pb, pa, rtol=1e-4, atol=1e-5)
    # and the flag does act: the bf16 losses are not the fp32 ones
    assert any(a[i][0][k] != c[i][0][k] for i in range(2) for k in a[i][0])
