"""tools/solver_study.py: its settings parser, the batch-maximum estimate, and the replay."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest


def test_settings_parse_to_mjoption_fields(load_tool):
    s = load_tool("solver_study")
    assert s.parse_setting("") == {}
    assert s.parse_setting("iterations=5, tolerance=1e-6 cone=elliptic") == {
        "iterations": 5, "tolerance": 1e-6, "cone": int(mujoco.mjtCone.mjCONE_ELLIPTIC)}
    with pytest.raises(SystemExit, match="unknown solver setting"):
        s.parse_setting("iterationz=5")


def test_expected_batch_max(load_tool):
    s = load_tool("solver_study")
    assert s.expected_batch_max(np.array([2, 2, 2]), 4096) == pytest.approx(2.0)
    half = np.array([1, 3])
    assert s.expected_batch_max(half, 1) == pytest.approx(2.0)  # the mean
    assert s.expected_batch_max(half, 2) == pytest.approx(0.25 * 1 + 0.75 * 3)
    assert s.expected_batch_max(half, 4096) == pytest.approx(3.0)


def test_replay_of_a_recorded_step_matches_its_converged_reference(load_tool):
    s = load_tool("solver_study")
    xml = """<mujoco><option timestep="0.002"/><worldbody><geom type="plane" size="1 1 .1"/>
      <body pos="0 0 .05"><freejoint/><geom type="box" size=".05 .05 .05"/></body>
      </worldbody></mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    rec = {k: [] for k in ("qpos", "qvel", "ctrl", "warm")}
    for _ in range(5):
        for _ in range(10):
            mujoco.mj_step(m, d)
        rec["qpos"].append([d.qpos.copy()])
        rec["qvel"].append([d.qvel.copy()])
        rec["ctrl"].append([d.ctrl.copy()])
        rec["warm"].append([d.qacc_warmstart.copy()])
    rec = {k: np.array(v) for k, v in rec.items()}
    run = s.replay(s.apply(m, {}), 10, rec, 1)
    ref = s.replay(s.apply(m, s.REFERENCE), 10, rec, 1)
    assert run["niter"].size == 4 * 10 and run["nefc"].max() > 0  # the box rests on the plane
    row = s.summarise(run, ref, m.opt.iterations, 4096)
    assert row["qvel_rms_err"] < 1e-4
    # a replay reproduces the recorded next state (same model, same start)
    np.testing.assert_allclose(run["qpos"][0], rec["qpos"][1, 0], atol=1e-6)
    loose = s.summarise(s.replay(s.apply(m, {"iterations": 1, "tolerance": 1e-1}), 10, rec, 1),
                        ref, 1, 4096)
    assert loose["cap_hits"] > 0
