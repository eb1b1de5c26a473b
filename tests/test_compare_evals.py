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
