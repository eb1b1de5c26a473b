"""Constants of the humanoid21 robot (``robots/humanoid21``) as plain Python data.

The MJCF is the source of truth for the simulator; this module is what the rest of the code
reads names and limits from, and ``tests/test_robot_model.py`` checks that the two agree.
Units: N*m, N*m/rad, N*m*s/rad, rad, rad/s, kg*m^2 unless a name says otherwise.

Sign conventions (see the header of ``humanoid21.xml``): pitch joints turn about +y, except
the elbow (-y, so that positive elbow_pitch is flexion, like the knee); roll about +x; yaw
about +z; the same axes on both sides, so mirroring left <-> right flips roll and yaw.
"""

from __future__ import annotations

import hashlib
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

ROBOT_DIR = Path(__file__).resolve().parents[2] / "robots" / "humanoid21"
ROBOT_XML = ROBOT_DIR / "humanoid21.xml"
SCENE_XML = ROBOT_DIR / "scene.xml"  # what the simulator loads: robot + floor + contact sensors


def mjcf_files_sha256(*paths: str | Path) -> str:
    """First 16 hex digits of the SHA-256 of the MJCF files' canonical XML (C14N 2.0, comments
    and whitespace-only text dropped), so editing a comment does not change it."""
    h = hashlib.sha256()
    for path in paths:
        h.update(ET.canonicalize(from_file=str(path), strip_text=True).encode())
    return h.hexdigest()[:16]


@lru_cache(maxsize=1)
def robot_files_sha256() -> str:
    """:func:`mjcf_files_sha256` of ``humanoid21.xml`` + ``scene.xml``: recorded in each stage of
    a checkpoint, so a policy run on a changed robot (e.g. another racket mount) is noticed
    (``badminton_rl.eval`` warns, a resume starts a new stage record)."""
    return mjcf_files_sha256(ROBOT_XML, SCENE_XML)

_LEG = ("hip_pitch", "hip_roll", "hip_yaw", "knee", "ankle_pitch", "ankle_roll")
_ARM = ("shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow_pitch")

#: The 21 actuated joints, in qpos/qvel order; actuator i drives joint i and has its name.
JOINT_NAMES: tuple[str, ...] = (
    *(f"left_{j}" for j in _LEG),
    *(f"right_{j}" for j in _LEG),
    "waist_yaw",
    *(f"left_{j}" for j in _ARM),
    *(f"right_{j}" for j in _ARM),
)
LEG_JOINTS: tuple[str, ...] = JOINT_NAMES[:12]
WAIST_JOINTS: tuple[str, ...] = ("waist_yaw",)
ARM_JOINTS: tuple[str, ...] = JOINT_NAMES[13:]
RACKET_ARM_JOINTS: tuple[str, ...] = tuple(f"right_{j}" for j in _ARM)


def joint_kind(name: str) -> str:
    """``"left_knee"`` -> ``"knee"``; ``"waist_yaw"`` -> ``"waist_yaw"``."""
    for side in ("left_", "right_"):
        if name.startswith(side):
            return name[len(side):]
    return name


#: Table I of the paper: (stiffness kp N*m/rad, damping kd N*m*s/rad) per joint kind.
PD_GAINS_BY_KIND: dict[str, tuple[float, float]] = {
    "hip_pitch": (100.0, 10.0),
    "hip_roll": (100.0, 10.0),
    "hip_yaw": (100.0, 10.0),
    "knee": (50.0, 10.0),
    "ankle_pitch": (50.0, 5.0),
    "ankle_roll": (5.0, 5.0),
    "waist_yaw": (100.0, 10.0),
    "shoulder_pitch": (50.0, 10.0),
    "shoulder_roll": (50.0, 10.0),
    "shoulder_yaw": (5.0, 5.0),
    "elbow_pitch": (50.0, 10.0),
}
#: (kp, kd) per joint name; the MJCF position actuators use exactly these (kp, kv).
PD_GAINS: dict[str, tuple[float, float]] = {j: PD_GAINS_BY_KIND[joint_kind(j)] for j in JOINT_NAMES}
PD_GAINS_BY_JOINT = PD_GAINS  # alias used by envs/ (deploy metadata)


@dataclass(frozen=True)
class ActuatorSize:
    """One PhyArc actuator module of Table II (all values at the joint, after the reducer)."""

    name: str
    model: str  # PhyArc model / frame size, mm
    peak_torque: float  # N*m; the MJCF forcerange
    rated_torque: float  # N*m
    no_load_speed_rpm: float
    rotor_inertia_kgcm2: float  # Table II gives no unit; read as kg*cm^2 (see README)
    reduction: float = 25.0

    @property
    def no_load_speed(self) -> float:
        """No-load speed in rad/s."""
        return self.no_load_speed_rpm * 2.0 * math.pi / 60.0

    @property
    def armature(self) -> float:
        """Reflected rotor inertia at the joint, kg*m^2: I_rotor * N^2 (the MJCF armature)."""
        return self.rotor_inertia_kgcm2 * 1e-4 * self.reduction**2


ACTUATOR_SIZES: dict[str, ActuatorSize] = {
    "a12": ActuatorSize("a12", "PhyArc 47 (47x68)", 12.0, 3.0, 343.8, 0.00719),
    "a96": ActuatorSize("a96", "PhyArc 68 (68x75)", 96.0, 28.0, 181.5, 0.0339),
    "a136": ActuatorSize("a136", "PhyArc 78 (78x79)", 136.0, 40.0, 120.0, 0.0634),
    "a244": ActuatorSize("a244", "PhyArc 102 (102x54.8)", 244.0, 60.0, 124.2, 0.1734),
}

#: Actuator size per joint kind (README: "Actuator sizes" gives the reasons).
ACTUATOR_BY_KIND: dict[str, str] = {
    "hip_pitch": "a244",
    "knee": "a244",
    "hip_roll": "a136",
    "hip_yaw": "a136",
    "waist_yaw": "a136",
    "ankle_pitch": "a96",
    "shoulder_pitch": "a96",
    "shoulder_roll": "a96",
    "elbow_pitch": "a96",
    "ankle_roll": "a12",
    "shoulder_yaw": "a12",
}
JOINT_ACTUATOR: dict[str, str] = {j: ACTUATOR_BY_KIND[joint_kind(j)] for j in JOINT_NAMES}


def joint_torque_limit(name: str) -> float:
    """Peak torque of the joint's actuator, N*m."""
    return ACTUATOR_SIZES[JOINT_ACTUATOR[name]].peak_torque


def joint_speed_limit(name: str) -> float:
    """No-load speed of the joint's actuator, rad/s (MuJoCo itself does not enforce it)."""
    return ACTUATOR_SIZES[JOINT_ACTUATOR[name]].no_load_speed


#: (left, right) joint pairs, in JOINT_NAMES order.
LEFT_RIGHT_PAIRS: tuple[tuple[str, str], ...] = tuple(
    (j, "right_" + j[len("left_"):]) for j in JOINT_NAMES if j.startswith("left_")
)
#: Sign a joint angle takes when the motion is mirrored left <-> right (roll/yaw flip).
MIRROR_SIGN: dict[str, float] = {
    j: -1.0 if joint_kind(j).endswith(("_roll", "_yaw")) else 1.0 for j in JOINT_NAMES
}

#: Home keyframe joint targets (= key ctrl), JOINT_NAMES order. These are the PD targets of
#: the ready stance; the key's qpos is the (sagged) equilibrium they produce, not equal to them.
HOME_KEY = "home"
HOME_CTRL: dict[str, float] = dict(zip(JOINT_NAMES, (
    -0.25, 0.0, 0.0, 0.5, -0.25, 0.0,
    -0.25, 0.0, 0.0, 0.5, -0.25, 0.0,
    0.0,
    -0.2, 0.25, 0.0, 0.9,
    -0.15, -0.35, -0.1, 1.3,
), strict=True))

# Bodies and sites.
BASE_BODY = "pelvis"  # carries the free joint ("floating_base")
BASE_JOINT = "floating_base"
TORSO_BODY = "torso"
IMU_SITE = "imu"  # pelvis origin, pelvis orientation
FOOT_BODIES: tuple[str, str] = ("left_foot_link", "right_foot_link")
FOOT_SITES: tuple[str, str] = ("left_foot", "right_foot")  # sole centre, foot orientation
FOOT_GEOMS: tuple[str, str] = ("left_foot", "right_foot")  # the box soles
HEAD_GEOM = "head"
RACKET_BODY = "racket"  # welded to right_forearm_link
RACKET_SITE = "racket_center"  # head centre; x along the shaft (handle -> tip), z = face normal
RACKET_HEAD_GEOM = "racket_head"
FLOOR_GEOM = "floor"  # in scene.xml

# Sensor names (dimension in the comment); frame sensors are world-frame unless noted.
SENSOR_IMU_GYRO = "imu_gyro"  # 3, rad/s, imu frame
SENSOR_IMU_VEL = "imu_vel"  # 3, m/s, imu frame
SENSOR_IMU_QUAT = "imu_quat"  # 4, wxyz, world frame
SENSOR_RACKET_POS = "racket_pos"  # 3
SENSOR_RACKET_QUAT = "racket_quat"  # 4
SENSOR_RACKET_LINVEL = "racket_linvel"  # 3
SENSOR_FOOT_POS: tuple[str, str] = ("left_foot_pos", "right_foot_pos")  # 3 each
SENSOR_FOOT_QUAT: tuple[str, str] = ("left_foot_quat", "right_foot_quat")  # 4 each
SENSOR_FOOT_LINVEL: tuple[str, str] = ("left_foot_linvel", "right_foot_linvel")  # 3 each
# Contact sensors, data="found force", reduce="netforce": [number of contacts, fx, fy, fz],
# the net force in the world frame exerted by the named body on the other object (a foot
# standing on the floor reads fz < 0).
SENSOR_FOOT_CONTACT: tuple[str, str] = ("left_foot_contact", "right_foot_contact")  # 4 each
SENSOR_COLLISION = "collision_contact"  # 4: any contact of the torso subtree (incl. racket)
SENSOR_KNEE_CONTACT: tuple[str, str] = ("left_knee_contact", "right_knee_contact")  # 4 each
SENSOR_COM_LINVEL = "com_linvel"  # 3, whole-robot centre-of-mass velocity

SENSOR_DIMS: dict[str, int] = {
    SENSOR_IMU_GYRO: 3,
    SENSOR_IMU_VEL: 3,
    SENSOR_IMU_QUAT: 4,
    SENSOR_RACKET_POS: 3,
    SENSOR_RACKET_QUAT: 4,
    SENSOR_RACKET_LINVEL: 3,
    **{n: 3 for n in SENSOR_FOOT_POS},
    **{n: 4 for n in SENSOR_FOOT_QUAT},
    **{n: 3 for n in SENSOR_FOOT_LINVEL},
    SENSOR_COM_LINVEL: 3,
    **{n: 4 for n in SENSOR_FOOT_CONTACT},
    SENSOR_COLLISION: 4,
    **{n: 4 for n in SENSOR_KNEE_CONTACT},
}

# Nominal figures (paper: Phybot C1) and what the model measures (README; tested).
NOMINAL_MASS = 30.0  # kg
NOMINAL_HEIGHT = 1.28  # m, top of the head at home
#: Contacts per world: 8 standing (4 per box sole); at most 17 seen in push/drop falls
#: (CPU mujoco, tests + README). Size MuJoCo-Warp buffers with margin over that.
CONTACTS_STANDING = 8
CONTACTS_MAX_SEEN = 17
SUGGESTED_NCONMAX = 48  # per world
SUGGESTED_NJMAX = 200  # per world: pyramidal condim-3 contact = 4 rows, + joint-limit rows
