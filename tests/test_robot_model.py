"""The humanoid21 MJCF: structure, gains, limits, racket, home stance, sensors; CPU mujoco only.

Also checks that ``badminton_rl.sim.robot_spec`` agrees with the XML and that MuJoCo-Warp
accepts the model (``put_model`` on Warp's CPU device).
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from badminton_rl.sim import robot_spec as rs


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(rs.SCENE_XML))


def _home(m: mujoco.MjModel) -> mujoco.MjData:
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key(rs.HOME_KEY).id)
    mujoco.mj_forward(m, d)
    return d


def _tilt_deg(d: mujoco.MjData, body: str = rs.BASE_BODY) -> float:
    return float(np.degrees(np.arccos(np.clip(d.body(body).xmat[8], -1.0, 1.0))))


def _contact_names(m: mujoco.MjModel, d: mujoco.MjData) -> list[tuple[str, str]]:
    return [(m.geom(g[0]).name, m.geom(g[1]).name) for g in d.contact.geom[: d.ncon]]


# ----------------------------------------------------------------------------- structure
def test_robot_file_compiles_alone() -> None:
    m = mujoco.MjModel.from_xml_path(str(rs.ROBOT_XML))
    assert m.nu == 21 and m.nkey == 1


def test_joints_and_actuators_in_order(model: mujoco.MjModel) -> None:
    m = model
    assert m.njnt == 22 and m.nu == 21 and m.nq == 28 and m.nv == 27
    assert m.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    assert m.body(m.jnt_bodyid[0]).name == rs.BASE_BODY == "pelvis"
    names = [m.joint(i).name for i in range(1, m.njnt)]
    assert tuple(names) == rs.JOINT_NAMES
    assert all(m.jnt_type[i] == mujoco.mjtJoint.mjJNT_HINGE for i in range(1, m.njnt))
    # actuator i is named like joint i and drives it; qpos order = joint order
    assert [m.actuator(i).name for i in range(m.nu)] == list(rs.JOINT_NAMES)
    assert list(m.actuator_trntype) == [mujoco.mjtTrn.mjTRN_JOINT] * 21
    assert list(m.actuator_trnid[:, 0]) == list(range(1, 22))
    assert list(m.jnt_qposadr[1:]) == list(range(7, 28))


def test_options(model: mujoco.MjModel) -> None:
    assert model.opt.timestep == 0.002
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert model.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL


def test_mass_and_inertia(model: mujoco.MjModel) -> None:
    m = model
    total = m.body_subtreemass[0]
    assert abs(total - rs.NOMINAL_MASS) <= 1.5, total
    assert abs(m.body_mass[m.body(rs.RACKET_BODY).id] - 0.1) < 1e-9
    for b in range(1, m.nbody):
        inertia = m.body_inertia[b]
        assert m.body_mass[b] >= 0.05, m.body(b).name
        assert inertia.min() > 1e-5 and inertia.max() / inertia.min() < 50, m.body(b).name
        # triangle inequality: a physically realisable inertia
        a, b2, c = np.sort(inertia)
        assert a + b2 >= c * (1 - 1e-6), m.body(b).name


# ----------------------------------------------------------------------------- actuators
def test_gains_equal_table_one(model: mujoco.MjModel) -> None:
    m = model
    for i, j in enumerate(rs.JOINT_NAMES):
        kp, kd = rs.PD_GAINS[j]
        assert (kp, kd) == rs.PD_GAINS_BY_KIND[rs.joint_kind(j)]
        assert m.actuator_gaintype[i] == mujoco.mjtGain.mjGAIN_FIXED
        assert m.actuator_biastype[i] == mujoco.mjtBias.mjBIAS_AFFINE
        assert m.actuator_gainprm[i, 0] == kp, j
        assert m.actuator_biasprm[i, :3].tolist() == [0.0, -kp, -kd], j
    # Table I itself, written out once more so that a typo in robot_spec is caught too
    table_one = {"hip_pitch": (100, 10), "hip_roll": (100, 10), "hip_yaw": (100, 10),
                 "knee": (50, 10), "ankle_pitch": (50, 5), "ankle_roll": (5, 5),
                 "waist_yaw": (100, 10), "shoulder_pitch": (50, 10), "shoulder_roll": (50, 10),
                 "shoulder_yaw": (5, 5), "elbow_pitch": (50, 10)}
    assert rs.PD_GAINS_BY_KIND == table_one


def test_torque_limits_and_armature(model: mujoco.MjModel) -> None:
    m = model
    sizes = {s.name: (s.peak_torque, s.rated_torque, s.no_load_speed_rpm)
             for s in rs.ACTUATOR_SIZES.values()}
    assert sizes == {"a12": (12, 3, 343.8), "a96": (96, 28, 181.5),
                     "a136": (136, 40, 120.0), "a244": (244, 60, 124.2)}
    for i, j in enumerate(rs.JOINT_NAMES):
        size = rs.ACTUATOR_SIZES[rs.JOINT_ACTUATOR[j]]
        assert m.actuator_forcelimited[i]
        assert m.actuator_forcerange[i].tolist() == [-size.peak_torque, size.peak_torque], j
        assert m.dof_armature[m.jnt_dofadr[i + 1]] == pytest.approx(size.armature, rel=1e-9), j
        assert rs.joint_speed_limit(j) == pytest.approx(size.no_load_speed_rpm * np.pi / 30)
        # ctrl is clamped to the joint range
        assert m.actuator_ctrllimited[i]
        assert np.allclose(m.actuator_ctrlrange[i], m.jnt_range[i + 1])


# ----------------------------------------------------------------------------- ranges
def test_joint_ranges_plausible_and_mirrored(model: mujoco.MjModel) -> None:
    m = model
    rng = {m.joint(i).name: m.jnt_range[i] for i in range(1, m.njnt)}
    for j, (lo, hi) in rng.items():
        assert m.jnt_limited[m.joint(j).id] and lo < 0.0 < hi, j
        assert hi - lo >= 0.6 and hi - lo <= 2 * np.pi, j
    for left, right in rs.LEFT_RIGHT_PAIRS:
        lo, hi = rng[left]
        expect = (lo, hi) if rs.MIRROR_SIGN[left] > 0 else (-hi, -lo)
        assert np.allclose(rng[right], expect), (left, right)
    # the arm can go overhead (pitch near -pi) and abduct past horizontal
    assert rng["right_shoulder_pitch"][0] <= -3.0
    assert rng["right_shoulder_roll"][0] <= -2.0


def test_racket_reaches_the_dataset_targets(small_dataset_path, load_tool) -> None:
    """The mount decides whether a wristless arm can present the face the targets ask for:
    >= 90 % of sampled hit targets (position and mostly-upward normal n*) are reachable within
    5 cm and 0.1 rad with every joint inside 90 % of its range (v1 mount: ~47 %)."""
    rows = load_tool("reach_study").main(["--dataset", str(small_dataset_path), "--targets", "40",
                                "--limit-ratio", "0.9", "--seed", "3"])
    assert rows[0]["reachable"] >= 0.9, rows
    # the actions that hold the reached poses: one per arm joint, |q - q_home| / 0.25, and the
    # mean reached pose is where the arm goes (the shoulder lifts the racket to hitting height)
    r = rows[0]
    assert len(r["action_abs_mean"]) == len(r["arm_joints"]) == 5
    reached = dict(zip(r["arm_joints"], r["reached_arm_mean_rad"]))
    home = dict(zip(r["arm_joints"], r["home_arm_rad"]))
    assert reached["right_shoulder_pitch"] < home["right_shoulder_pitch"] - 1.0
    i = r["arm_joints"].index("right_shoulder_pitch")
    assert r["action_abs_mean"][i] == pytest.approx(
        abs(reached["right_shoulder_pitch"] - home["right_shoulder_pitch"]) / 0.25, rel=0.2)



def test_stance_map_holds_the_pelvis_and_finds_targets_ahead_out_of_reach(small_dataset_path,
                                                                         load_tool) -> None:
    """With the pelvis held at home, the arm reaches targets a little behind the pelvis (the
    mount's region, TRAINING.md "S2, run 4") and none 0.4 m ahead of it; the pelvis never moves."""
    rs = load_tool("reach_study")
    cells = rs.main(["--dataset", str(small_dataset_path), "--targets", "12", "--limit-ratio",
                     "0.9", "--seed", "3", "--pos-tol", "0.1", "--ori-tol", "0.2",
                     "--stance-x", "-0.15", "0.4", "--stance-y", "0.1"])
    reach = {c["x"]: c["reachable"] for c in cells}
    assert reach[-0.15] >= 0.6 and reach[0.4] == 0.0, cells
    ik = rs.ReachIK(limit_ratio=0.9, fix_base=True)
    p_star = np.array([ik.q0[0] + 0.4, ik.q0[1], 1.55])
    ik.solve(p_star, np.array([0.4, 0.0, 0.9165]), 2, 50, np.random.default_rng(0))
    np.testing.assert_allclose(ik.d.qpos[0:7], ik.q0[0:7], atol=1e-12)
    with pytest.raises(ValueError, match="fix_base"):
        rs.stance_map(rs.ReachIK(), np.ones(1), np.ones((1, 3)), [0.0], [0.0], 1, 1,
                      np.random.default_rng(0), 0.1, 0.2)

# ----------------------------------------------------------------------------- racket
def test_racket_geometry_and_site_axes(model: mujoco.MjModel) -> None:
    m = model
    racket = m.body(rs.RACKET_BODY)
    assert m.body(racket.parentid[0]).name == "right_forearm_link"
    assert m.body_jntnum[racket.id] == 0  # welded in the hand
    site = m.site(rs.RACKET_SITE)
    assert site.bodyid[0] == racket.id
    d = _home(m)
    head = m.geom(rs.RACKET_HEAD_GEOM)
    assert head.type[0] == mujoco.mjtGeom.mjGEOM_ELLIPSOID
    a, b, t = head.size
    assert 2 * a == pytest.approx(0.23) and 2 * b == pytest.approx(0.20) and t < 0.02
    s_mat = d.site(rs.RACKET_SITE).xmat.reshape(3, 3)
    h_mat = d.geom(rs.RACKET_HEAD_GEOM).xmat.reshape(3, 3)
    # site at the head centre; z = face normal: perpendicular to the head's long/short axes
    assert np.allclose(d.site(rs.RACKET_SITE).xpos, d.geom(rs.RACKET_HEAD_GEOM).xpos)
    assert abs(s_mat[:, 2] @ h_mat[:, 0]) < 1e-9 and abs(s_mat[:, 2] @ h_mat[:, 1]) < 1e-9
    assert abs(s_mat[:, 2] @ h_mat[:, 2]) == pytest.approx(1.0)
    # x along the shaft, pointing from the handle to the head
    shaft = d.geom("racket_shaft")
    shaft_axis = shaft.xmat.reshape(3, 3)[:, 2]
    assert abs(s_mat[:, 0] @ shaft_axis) == pytest.approx(1.0)
    assert s_mat[:, 0] @ (d.site(rs.RACKET_SITE).xpos - shaft.xpos) > 0
    # overall length 0.67 m: butt of the handle cap to the tip of the head
    handle = m.geom("racket_handle")
    butt = -np.linalg.norm(m.geom_pos[handle.id] - m.site_pos[site.id]) - handle.size[1] \
        - handle.size[0]
    assert a - butt == pytest.approx(0.67, abs=0.005)


# ----------------------------------------------------------------------------- home
def test_home_keyframe(model: mujoco.MjModel) -> None:
    m = model
    key = m.key(rs.HOME_KEY)
    assert np.allclose(key.ctrl, [rs.HOME_CTRL[j] for j in rs.JOINT_NAMES])
    for i in range(1, m.njnt):
        lo, hi = m.jnt_range[i]
        assert lo <= key.qpos[m.jnt_qposadr[i]] <= hi, m.joint(i).name
        assert lo <= key.ctrl[i - 1] <= hi, m.joint(i).name
    # knees slightly bent; qpos is the sagged equilibrium of these targets (README)
    for side in ("left_", "right_"):
        k = key.qpos[m.joint(side + "knee").qposadr[0]]
        assert 0.3 < k < 0.9
    assert np.allclose(key.qpos[3:7], [1, 0, 0, 0], atol=0.01)


def test_home_standing_height_and_pose(model: mujoco.MjModel) -> None:
    m = model
    d = _home(m)
    top = d.geom(rs.HEAD_GEOM).xpos[2] + m.geom(rs.HEAD_GEOM).size[0]
    assert abs(top - rs.NOMINAL_HEIGHT) <= 0.05, top
    # the head is the highest part of the robot (bounding spheres), the racket aside
    for g in range(m.ngeom):
        if m.geom_bodyid[g] not in (0, m.body(rs.RACKET_BODY).id):
            assert d.geom_xpos[g][2] + m.geom_rbound[g] <= top + 1e-9, m.geom(g).name
    # feet flat, soles at the floor
    for s in rs.FOOT_SITES:
        assert abs(d.site(s).xpos[2]) < 0.002
        assert d.site(s).xmat.reshape(3, 3)[2, 2] > 0.999
    # racket held in front at chest/shoulder height, face mostly toward +x
    site = d.site(rs.RACKET_SITE)
    shoulder_z = d.body("right_shoulder_pitch_link").xpos[2]
    assert site.xpos[0] > 0.2 and abs(site.xpos[1]) < 0.2
    assert shoulder_z - 0.15 < site.xpos[2] < top - 0.05
    assert site.xmat.reshape(3, 3)[0, 2] > 0.75  # face mostly forward (mount v2: 0.79)


def test_home_contacts_and_sensors(model: mujoco.MjModel) -> None:
    m = model
    d = _home(m)
    assert d.ncon == rs.CONTACTS_STANDING
    pairs = {frozenset(p) for p in _contact_names(m, d)}
    assert pairs == {frozenset((f, rs.FLOOR_GEOM)) for f in rs.FOOT_GEOMS}
    weight = m.body_subtreemass[0] * 9.81
    fz = [d.sensor(n).data[3] for n in rs.SENSOR_FOOT_CONTACT]
    assert [d.sensor(n).data[0] for n in rs.SENSOR_FOOT_CONTACT] == [4, 4]
    assert sum(fz) == pytest.approx(-weight, rel=1e-3)
    assert all(f < -0.3 * weight for f in fz)
    assert np.all(d.sensor(rs.SENSOR_COLLISION).data == 0)
    for n in rs.SENSOR_KNEE_CONTACT:
        assert np.all(d.sensor(n).data == 0)
    # home is a static equilibrium of the PD law at ctrl = home targets
    assert np.abs(d.qacc).max() < 1e-3


def test_sensors_match_spec(model: mujoco.MjModel) -> None:
    m = model
    names = {m.sensor(i).name: int(m.sensor_dim[i]) for i in range(m.nsensor)}
    assert names == rs.SENSOR_DIMS
    d = _home(m)
    assert np.allclose(d.sensor(rs.SENSOR_RACKET_POS).data, d.site(rs.RACKET_SITE).xpos)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, d.site(rs.RACKET_SITE).xmat)
    assert np.allclose(np.abs(d.sensor(rs.SENSOR_RACKET_QUAT).data @ quat), 1.0)
    for s, p in zip(rs.FOOT_SITES, rs.SENSOR_FOOT_POS, strict=True):
        assert np.allclose(d.sensor(p).data, d.site(s).xpos)
    for b, s in zip(rs.FOOT_BODIES, rs.FOOT_SITES, strict=True):
        assert m.site(s).bodyid[0] == m.body(b).id
    assert m.site(rs.IMU_SITE).bodyid[0] == m.body(rs.BASE_BODY).id


def test_spec_names_exist(model: mujoco.MjModel) -> None:
    m = model
    for body in (rs.BASE_BODY, rs.TORSO_BODY, rs.RACKET_BODY, *rs.FOOT_BODIES):
        m.body(body)  # raises KeyError if missing
    for site in (rs.IMU_SITE, rs.RACKET_SITE, *rs.FOOT_SITES):
        m.site(site)
    for geom, body in zip(rs.FOOT_GEOMS, rs.FOOT_BODIES, strict=True):
        assert m.geom(geom).bodyid[0] == m.body(body).id
        assert m.geom(geom).type[0] == mujoco.mjtGeom.mjGEOM_BOX
    assert m.joint(rs.BASE_JOINT).id == 0
    assert set(rs.ARM_JOINTS) == {f"{s}_{k}" for s in ("left", "right")
                                  for k in ("shoulder_pitch", "shoulder_roll", "shoulder_yaw",
                                            "elbow_pitch")}
    assert set(rs.LEG_JOINTS) | set(rs.WAIST_JOINTS) | set(rs.ARM_JOINTS) == set(rs.JOINT_NAMES)
    assert len(rs.LEFT_RIGHT_PAIRS) == 10
    # the racket arm: the chain from the racket up to the torso is exactly these joints
    b, chain = m.body(rs.RACKET_BODY).id, []
    while m.body(b).name != rs.TORSO_BODY:
        chain += [m.joint(j).name for j in range(m.body_jntadr[b], m.body_jntadr[b]
                                                  + m.body_jntnum[b])]
        b = m.body_parentid[b]
    assert tuple(reversed(chain)) == rs.RACKET_ARM_JOINTS


def test_collision_bits(model: mujoco.MjModel) -> None:
    """No robot-robot collisions except the racket-head pairs; every robot geom hits the floor."""
    m = model
    floor = m.geom(rs.FLOOR_GEOM).id
    for g in range(m.ngeom):
        if g == floor:
            continue
        assert m.geom_contype[g] & m.geom_conaffinity[floor], m.geom(g).name
        for h in range(m.ngeom):
            if h != floor:
                collide = (m.geom_contype[g] & m.geom_conaffinity[h]) or \
                          (m.geom_contype[h] & m.geom_conaffinity[g])
                assert not collide, (m.geom(g).name, m.geom(h).name)
    pairs = {frozenset((m.geom(m.pair_geom1[i]).name, m.geom(m.pair_geom2[i]).name))
             for i in range(m.npair)}
    assert pairs == {frozenset((rs.RACKET_HEAD_GEOM, g))
                     for g in ("torso", "head", "pelvis", "left_thigh", "right_thigh")}


# ----------------------------------------------------------------------------- dynamics
def test_stands_two_seconds(model: mujoco.MjModel) -> None:
    m = model
    d = _home(m)
    z0 = d.qpos[2]
    max_dz = max_tilt = 0.0
    for _ in range(round(2.0 / m.opt.timestep)):
        mujoco.mj_step(m, d)
        max_dz = max(max_dz, abs(d.qpos[2] - z0))
        max_tilt = max(max_tilt, _tilt_deg(d))
        assert d.ncon <= rs.CONTACTS_STANDING
    assert max_dz < 0.05 and max_tilt < 2.0, (max_dz, max_tilt)
    assert np.linalg.norm(d.qpos[:2]) < 0.01


def test_racket_strike_is_a_collision(model: mujoco.MjModel) -> None:
    m = model
    d = _home(m)
    strike = {"right_shoulder_pitch": -1.5, "right_shoulder_roll": -1.7,
              "right_shoulder_yaw": 2.6, "right_elbow_pitch": 1.2}
    for j, v in strike.items():
        d.qpos[m.joint(j).qposadr[0]] = v
    mujoco.mj_forward(m, d)
    assert frozenset(("racket_head", "right_thigh")) in map(frozenset, _contact_names(m, d))
    assert d.sensor(rs.SENSOR_COLLISION).data[0] >= 1
    assert np.linalg.norm(d.sensor(rs.SENSOR_COLLISION).data[1:]) > 0


def test_fall_is_a_collision_and_contacts_stay_few(model: mujoco.MjModel) -> None:
    m = model
    d = _home(m)
    d.qvel[0] = 1.5  # shove forward
    seen = max_con = 0
    for _ in range(1000):
        mujoco.mj_step(m, d)
        max_con = max(max_con, d.ncon)
        seen = max(seen, d.sensor(rs.SENSOR_COLLISION).data[0])
    assert d.qpos[2] < 0.3  # it fell
    assert seen >= 1
    assert max_con <= rs.CONTACTS_MAX_SEEN


def test_mujoco_warp_accepts_model(model: mujoco.MjModel) -> None:
    wp = pytest.importorskip("warp")
    mjw = pytest.importorskip("mujoco_warp")
    wp.init()
    with wp.ScopedDevice("cpu"):
        mw = mjw.put_model(model)
    assert mw.nu == 21 and mw.nsensor == model.nsensor


def test_robot_files_are_well_formed_and_their_hash_ignores_comments(tmp_path) -> None:
    """MuJoCo's parser accepts some malformed XML (e.g. '--' inside a comment); the robot's hash
    (recorded in checkpoints) parses strictly, and a comment edit must not change it while a
    value edit must."""
    import xml.etree.ElementTree as ET

    for path in (rs.ROBOT_XML, rs.SCENE_XML):
        ET.parse(path)  # raises on malformed XML
    text = rs.ROBOT_XML.read_text()
    commented = tmp_path / "commented.xml"
    commented.write_text(text.replace("<mujoco", "<!-- a new comment -->\n<mujoco", 1))
    changed = tmp_path / "changed.xml"
    changed.write_text(text.replace('iterations="10"', 'iterations="11"', 1))
    base = rs.mjcf_files_sha256(rs.ROBOT_XML, rs.SCENE_XML)
    assert base == rs.robot_files_sha256()
    assert rs.mjcf_files_sha256(commented, rs.SCENE_XML) == base
    assert rs.mjcf_files_sha256(changed, rs.SCENE_XML) != base
