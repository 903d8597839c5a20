"""The Go1 in MuJoCo: go1.xml plus the MuJoCo-only additions shared by every MuJoCo use.

Additions made here in code (MjSpec), never by editing go1.xml:
- collision bitmasks: robot geoms collide with the ground and terrain but not with each
  other (as the Drake scene's collision filter does);
- a ground plane with priority, so that the ground's friction is the contact's friction
  (MuJoCo otherwise takes the larger of the two; Drake combines them, see paloco_drake.scene);
- the 5 ms time step.
Training adds sensors, height-field terrain and solver options on top (training/).
"""

from __future__ import annotations

import mujoco
import numpy as np

from paloco_drake.models.go1 import constants

ROBOT_CONTYPE = 1
ROBOT_CONAFFINITY = 0
TERRAIN_CONTYPE = 1
TERRAIN_CONAFFINITY = 1
GROUND_GEOM_NAME = "ground"


def go1_spec(time_step: float = constants.SIMULATION_TIME_STEP) -> mujoco.MjSpec:
    """go1.xml as an MjSpec with the robot's collision bitmasks and time step, without terrain."""
    spec = mujoco.MjSpec.from_file(str(constants.go1_mjcf_path()))
    spec.option.timestep = time_step
    for geom in spec.geoms:
        geom.contype = ROBOT_CONTYPE
        geom.conaffinity = ROBOT_CONAFFINITY
    return spec


def add_ground_plane(spec: mujoco.MjSpec, friction: float = constants.GROUND_FRICTION) -> mujoco.MjsGeom:
    """A flat ground plane at z = 0 whose friction coefficient governs every robot contact."""
    ground = spec.worldbody.add_geom()
    ground.name = GROUND_GEOM_NAME
    ground.type = mujoco.mjtGeom.mjGEOM_PLANE
    ground.size = [0.0, 0.0, 0.05]
    ground.friction = [friction, 0.005, 0.0001]
    ground.contype = TERRAIN_CONTYPE
    ground.conaffinity = TERRAIN_CONAFFINITY
    ground.condim = 3
    ground.priority = 1
    return ground


def go1_on_flat_ground(
    friction: float = constants.GROUND_FRICTION, time_step: float = constants.SIMULATION_TIME_STEP
) -> mujoco.MjModel:
    """A compiled MuJoCo model of the Go1 on flat ground."""
    spec = go1_spec(time_step)
    add_ground_plane(spec, friction)
    return spec.compile()


def joint_qpos_indices(model: mujoco.MjModel) -> np.ndarray:
    """qpos address of each joint, joint order (found by name)."""
    return np.array([model.jnt_qposadr[model.joint(name).id] for name in constants.JOINT_NAMES])


def joint_dof_indices(model: mujoco.MjModel) -> np.ndarray:
    """qvel address of each joint, joint order (found by name)."""
    return np.array([model.jnt_dofadr[model.joint(name).id] for name in constants.JOINT_NAMES])


def actuator_indices(model: mujoco.MjModel) -> np.ndarray:
    """ctrl index of each joint's motor, joint order (found by name)."""
    return np.array([model.actuator(name).id for name in constants.ACTUATOR_NAMES])
