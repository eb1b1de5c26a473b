"""tools/swing_speed_study.py: the swing search plays the MJCF's PD arm in MuJoCo C."""

import numpy as np


def test_ready_pose_is_at_rest_and_a_driven_arm_swings(load_tool):
    study = load_tool("swing_speed_study")
    sim = study.SwingSim()
    ready = sim.ctrl0[sim.act]
    n = np.array([0.42, -0.07, 0.88]) / np.linalg.norm([0.42, -0.07, 0.88])
    still = sim.play(ready, ready, 0.0, 0.1, n, (0.0, 3.0))
    assert still["peak_speed"] < 0.3 and abs(still["speed_along_n"]) < 0.3  # held at the ready pose
    base = sim.d.qpos[:7].copy()
    drive = ready.copy()
    drive[1] -= 3.0  # right shoulder pitch: lift the arm hard
    moved = sim.play(ready, drive, 0.0, 0.3, n, (0.0, 3.0))
    assert moved["peak_speed"] > 1.0
    np.testing.assert_allclose(sim.d.qpos[:7], base)  # the pelvis held fixed
    # nothing in an empty band
    assert sim.play(ready, drive, 0.0, 0.05, n, (5.0, 6.0))["speed_along_n"] == -np.inf
