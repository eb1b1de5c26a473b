"""tools/compare_evals.py: two eval reports on the same targets, B relative to A."""

import pytest


def _report(**kw):
    r = {"dataset_seed": 1, "targets": 1000, "stage_conditions": "s3", "success_rate": 0.5,
         "position_error_m": {"mean": 0.10}, "normal_error_rad": {"mean": 0.2},
         "swing_speed_mps": {"mean": 4.0}, "falls_per_episode": 0.0,
         "energy_per_hit_J": 100.0, "torque_sq_per_hit": 2000.0}
    r.update(kw)
    return r


def test_relative_changes_and_which_side_is_better(load_tool):
    cmp = load_tool("compare_evals")
    rows = {r["label"]: r for r in cmp.compare(_report(), _report(energy_per_hit_J=80.0,
                                                                  success_rate=0.6))}
    assert rows["energy per hit"]["rel"] == pytest.approx(-0.2)
    assert rows["energy per hit"]["better"] is True  # lower energy is better
    assert rows["success"]["rel"] == pytest.approx(0.2) and rows["success"]["better"] is True
    assert rows["torque^2 per hit"]["rel"] == 0.0 and rows["torque^2 per hit"]["better"] is False
    assert rows["falls per episode"]["rel"] is None  # A is 0: no relative change


def test_refuses_reports_on_other_targets(load_tool):
    cmp = load_tool("compare_evals")
    with pytest.raises(ValueError, match="dataset_seed 1 vs 2"):
        cmp.compare(_report(), _report(dataset_seed=2))


def test_pool_adds_counts_and_weights_means_by_targets(load_tool):
    cmp = load_tool("compare_evals")
    one = _report(success_rate=0.7, falls=0, episodes_ended=170)
    two = _report(dataset_seed=2, targets=2000, success_rate=0.85, falls=6, episodes_ended=340,
                  position_error_m={"mean": 0.04})
    pooled = cmp.pool([one, two])
    assert pooled["targets"] == 3000 and pooled["dataset_seed"] == [1, 2]
    assert pooled["success_rate"] == pytest.approx((0.7 * 1000 + 0.85 * 2000) / 3000)
    assert pooled["position_error_m"]["mean"] == pytest.approx((0.1 + 0.08) / 3)
    assert pooled["falls"] == 6 and pooled["falls_per_episode"] == pytest.approx(6 / 510)
    assert cmp.pool([one]) is one
    with pytest.raises(ValueError, match="stage conditions"):
        cmp.pool([one, _report(stage_conditions="s2", falls=0, episodes_ended=1)])
    with pytest.raises(ValueError, match="action noise"):
        cmp.pool([one, _report(action_noise=0.6, falls=0, episodes_ended=1)])
    # pooled sides compare only over the same datasets, in the same order
    other = cmp.pool([two, one])
    with pytest.raises(ValueError, match="dataset_seed"):
        cmp.compare(pooled, other)


def test_success_gap_and_its_standard_error(load_tool):
    cmp = load_tool("compare_evals")
    gap, se = cmp.success_gap(_report(success_rate=0.8), _report(success_rate=0.75))
    assert gap == pytest.approx(-0.05)
    assert se == pytest.approx((0.8 * 0.2 / 1000 + 0.75 * 0.25 / 1000) ** 0.5)
