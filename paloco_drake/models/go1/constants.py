"""Unitree Go1 constants: the one definition that the MuJoCo env and the Drake systems share.

Joint order everywhere in paloco_drake (observations, actions, torques, logs) is
FR, FL, RR, RL x (hip, thigh, calf). Numbers come from the Menagerie values in the
project's reference facts (see the header of ``go1.xml``); the default pose and gains
are the paper's.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import numpy as np

LEG_NAMES: tuple[str, ...] = ("FR", "FL", "RR", "RL")
"""Legs in the project's order: front right, front left, rear right, rear left."""

JOINT_KINDS: tuple[str, ...] = ("hip", "thigh", "calf")
"""Joints of one leg, from the trunk out: hip abduction (x axis), thigh (y), calf/knee (y)."""

NUM_LEGS = len(LEG_NAMES)
NUM_JOINTS = NUM_LEGS * len(JOINT_KINDS)

JOINT_NAMES: tuple[str, ...] = tuple(f"{leg}_{kind}_joint" for leg in LEG_NAMES for kind in JOINT_KINDS)
ACTUATOR_NAMES: tuple[str, ...] = tuple(f"{leg}_{kind}_motor" for leg in LEG_NAMES for kind in JOINT_KINDS)
FLOATING_BASE_JOINT_NAME = "floating_base"

# Bodies and collision geometries, found by name in both simulators.
TRUNK_BODY_NAME = "trunk"
HIP_BODY_NAMES: tuple[str, ...] = tuple(f"{leg}_hip" for leg in LEG_NAMES)
THIGH_BODY_NAMES: tuple[str, ...] = tuple(f"{leg}_thigh" for leg in LEG_NAMES)
CALF_BODY_NAMES: tuple[str, ...] = tuple(f"{leg}_calf" for leg in LEG_NAMES)
TRUNK_GEOM_NAME = "trunk_collision"
THIGH_GEOM_NAMES: tuple[str, ...] = tuple(f"{leg}_thigh_collision" for leg in LEG_NAMES)
CALF_GEOM_NAMES: tuple[str, ...] = tuple(f"{leg}_calf_collision" for leg in LEG_NAMES)
FOOT_GEOM_NAMES: tuple[str, ...] = tuple(f"{leg}_foot" for leg in LEG_NAMES)
ROBOT_GEOM_NAMES: tuple[str, ...] = (TRUNK_GEOM_NAME, *THIGH_GEOM_NAMES, *CALF_GEOM_NAMES, *FOOT_GEOM_NAMES)

FOOT_RADIUS = 0.023
"""m; the foot sphere (Menagerie value; the URDF has 0.02)."""
p_CalfFoot_Calf = np.array([0.0, 0.0, -0.213])
"""m; foot sphere centre in its calf frame."""
p_TrunkHip_Trunk = np.array(
    [[0.1881, -0.04675, 0.0], [0.1881, 0.04675, 0.0], [-0.1881, -0.04675, 0.0], [-0.1881, 0.04675, 0.0]]
)
"""m; hip joint origins in the trunk frame, one row per leg (FR, FL, RR, RL)."""
HIP_LATERAL_OFFSET = 0.08
"""m; thigh joint origin from the hip along y (left legs +, right legs -)."""

TOTAL_MASS = 12.743448
"""kg; trunk 5.204 + 4 x (hip 0.68 + thigh 1.009 + calf 0.195862)."""
STANDARD_GRAVITY = 9.81
"""m/s^2; the gravity both simulators and the models use."""
GROUND_FRICTION = 1.0
"""The nominal ground friction coefficient (MuJoCo's ground plane; S_t's nominal friction)."""

# The paper's default standing pose (hip -0.1 right / +0.1 left, thigh 0.8 front / 1.0 rear, calf -1.5).
_DEFAULT_BY_LEG = {
    "FR": (-0.1, 0.8, -1.5),
    "FL": (0.1, 0.8, -1.5),
    "RR": (-0.1, 1.0, -1.5),
    "RL": (0.1, 1.0, -1.5),
}
DEFAULT_JOINT_ANGLES = np.array([angle for leg in LEG_NAMES for angle in _DEFAULT_BY_LEG[leg]])
"""rad, joint order."""

KP = 20.0
"""N m / rad; PD stiffness of every joint (paper)."""
KD = 0.5
"""N m s / rad; PD damping of every joint (paper)."""
ABDUCTION_DAMPING_FACTOR = 0.5
"""Where a joint loss study gives the thigh and calf joints a viscous damping d, the hip abduction joints get this
times d (published Go1 models: 1-2 N m s/rad on thigh and calf, about half on abduction). The model carries none."""

_PER_KIND = {
    # kind: (lower rad, upper rad, torque limit N m, velocity limit rad/s)
    "hip": (-0.863, 0.863, 23.7, 30.1),
    "thigh": (-0.686, 4.501, 23.7, 30.1),
    "calf": (-2.818, -0.888, 35.55, 20.06),
}
JOINT_LOWER_LIMITS = np.array([_PER_KIND[kind][0] for _ in LEG_NAMES for kind in JOINT_KINDS])
"""rad, joint order (Menagerie ranges)."""
JOINT_UPPER_LIMITS = np.array([_PER_KIND[kind][1] for _ in LEG_NAMES for kind in JOINT_KINDS])
"""rad, joint order (Menagerie ranges)."""
TORQUE_LIMITS = np.array([_PER_KIND[kind][2] for _ in LEG_NAMES for kind in JOINT_KINDS])
"""N m, joint order; the PD output is clamped to +-these."""
VELOCITY_LIMITS = np.array([_PER_KIND[kind][3] for _ in LEG_NAMES for kind in JOINT_KINDS])
"""rad/s, joint order (not enforced by the simulators; used by rewards and checks)."""
JOINT_ARMATURE = 0.01
"""kg m^2; reflected rotor inertia on every joint, as written in go1.xml."""

NOMINAL_TRUNK_HEIGHT = 0.30
"""m; trunk height above flat ground that the paper's robot walks at (its plots show 0.29-0.30 m)."""
INITIAL_TRUNK_HEIGHT = 0.40
"""m; episodes start with the robot in the air at the default pose (paper)."""

SIMULATION_TIME_STEP = 0.005
"""s; physics and PD rate, 200 Hz."""
POLICY_DECIMATION = 4
"""Physics steps per policy step."""
POLICY_TIME_STEP = SIMULATION_TIME_STEP * POLICY_DECIMATION
"""s; policy rate, 50 Hz."""


def go1_mjcf_path() -> Path:
    """Path of the project's Go1 MJCF, inside the installed package."""
    return Path(str(resources.files("paloco_drake.models.go1").joinpath("go1.xml")))
