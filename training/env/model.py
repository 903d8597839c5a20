"""The training model: go1_spec() plus what only training needs, made in code with MjSpec.

Additions to ``paloco_drake.models.go1.mujoco_spec.go1_spec()`` (never edits of go1.xml):

- The 12 torque motors become position servos, force = clip(Kp (q* - q) - Kd qdot, +-tau_max)
  with the paper's Kp 20 and Kd 0.5 and go1.xml's torque limits (the ctrl is q*). With the
  Euler integrator the force is evaluated at the start of each 5 ms step and held, as
  Drake's sampled PD does, so it is ``paloco_drake.action.pd_torque`` at 200 Hz.
- The ground: a plane (flat stage) or one height field holding the whole terrain map
  (training.env.terrain), with priority so that its friction, randomized per world, is the
  contact's friction.
- Sensors, read from the batch's sensordata (they describe the state before the last
  physics substep of a policy step, as MuJoCo computes sensors inside mj_step): per foot the
  net contact force (found, force in the world frame), position, linear and angular velocity; per
  thigh, per calf and for the trunk a contact flag; the 12 actuator forces (N m). The trunk's
  pose and velocities and the joint state are read from qpos / qvel instead of IMU and joint
  sensors: those are current (sensordata lags one substep), noise-free and exactly what the
  Drake side reads, which is what the o_t parity with Drake needs.
- Solver options. Contact realism: thighs and calves collide with the terrain (go1.xml's
  capsules), foot contacts keep MuJoCo's default solref/solimp, and the friction cone is
  pyramidal with impratio 10. Measured on this machine (a Go1 held by the PD at the default
  pose on flat ground, friction 1): with impratio 1 its feet creep about 8 mm/s at rest and
  up to 27 mm under a 20 N sideways push; impratio 10 cuts the creep about 3x and keeps the
  feet within 1 cm under that push, for about 10 % of physics speed (random actions, 1024
  worlds). An elliptic cone with impratio 100 holds the feet no better under that push and
  costs 2.1-2.5x in speed. (The soft Menagerie foot solimp lets the robot sag; the default does not.)
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from paloco_drake.models.go1 import constants
from paloco_drake.models.go1.mujoco_spec import (
    GROUND_GEOM_NAME,
    TERRAIN_CONAFFINITY,
    TERRAIN_CONTYPE,
    actuator_indices,
    add_ground_plane,
    go1_spec,
    joint_dof_indices,
    joint_qpos_indices,
)
from training.env.config import PhysicsConfig
from training.env.terrain import TerrainBox, TerrainMap

TERRAIN_GEOM_NAME = "terrain"
TERRAIN_HFIELD_NAME = "terrain"
TERRAIN_BOX_PREFIX = "terrain_box_"
HFIELD_BASE_DEPTH = 0.5
"""m; thickness of the height field's solid below its lowest point."""

_CONTACT_FOUND = 1 << int(mujoco.mjtConDataField.mjCONDATA_FOUND)
_CONTACT_FORCE = 1 << int(mujoco.mjtConDataField.mjCONDATA_FORCE)
_REDUCE_NONE, _REDUCE_NETFORCE = 0, 3


@dataclass(frozen=True)
class SensorSlices:
    """Where each quantity lies in sensordata (columns of the batch's (N, nsensordata) array)."""

    foot_contact: np.ndarray
    """(4, 4) columns per foot: found, then the net contact force of the foot on the terrain (world)."""
    foot_position: np.ndarray
    """(4, 3) columns per foot: foot sphere centre, world frame."""
    foot_velocity: np.ndarray
    """(4, 3) columns per foot: foot sphere centre velocity, world frame."""
    foot_angular_velocity: np.ndarray
    """(4, 3) columns per foot: angular velocity of the foot (its calf body), world frame."""
    thigh_contact: np.ndarray
    """(4,) columns: number of thigh-terrain contacts, leg order."""
    calf_contact: np.ndarray
    """(4,) columns: number of calf-terrain contacts, leg order."""
    trunk_contact: int
    """Column: number of trunk-terrain contacts."""
    actuator_force: np.ndarray
    """(12,) columns: joint torques, joint order."""


@dataclass(frozen=True)
class TrainingModel:
    model: mujoco.MjModel
    sensors: SensorSlices
    joint_qpos: np.ndarray
    """qpos index of each joint, joint order."""
    joint_dof: np.ndarray
    """qvel index of each joint, joint order."""
    actuators: np.ndarray
    """ctrl index of each joint's servo, joint order."""
    trunk_body: int
    ground_geom: int
    """The plane or height-field geom whose friction governs every contact."""
    terrain: TerrainMap | None
    """The height map of the height field, None for the flat plane."""
    terrain_box_geoms: np.ndarray
    """Ids of the box geoms standing on the map (stairs with vertical risers; none by default): terrain, as the
    height field is, with its friction."""


def _replace_motors_by_servos(spec: mujoco.MjSpec) -> None:
    for actuator in spec.actuators:
        torque_limit = float(actuator.ctrlrange[1])
        actuator.set_to_position(kp=constants.KP, kv=constants.KD)
        # The ctrl is now a joint angle target, unbounded; the torque limit moves to the force.
        actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        actuator.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        actuator.forcerange = [-torque_limit, torque_limit]


def _add_height_field(spec: mujoco.MjSpec, terrain: TerrainMap) -> tuple[float, float]:
    """Adds the map as a height field geom; returns (lowest height, elevation range) for its data."""
    ny, nx = terrain.heights.shape
    size_x, size_y = terrain.size_W
    lowest = float(terrain.heights.min())
    elevation_range = max(float(terrain.heights.max()) - lowest, 1.0e-3)
    hfield = spec.add_hfield()
    hfield.name = TERRAIN_HFIELD_NAME
    hfield.nrow, hfield.ncol = ny, nx
    hfield.size = [size_x / 2.0, size_y / 2.0, elevation_range, HFIELD_BASE_DEPTH]
    # The compiler rescales given data to 0..1; the real (already normalized) data goes in after compiling.
    hfield.userdata = np.zeros(ny * nx, dtype=np.float32).tolist()
    geom = spec.worldbody.add_geom()
    geom.name = TERRAIN_GEOM_NAME
    geom.type = mujoco.mjtGeom.mjGEOM_HFIELD
    geom.hfieldname = TERRAIN_HFIELD_NAME
    geom.pos = [size_x / 2.0, size_y / 2.0, lowest]
    geom.friction = [1.0, 0.005, 0.0001]
    geom.contype = TERRAIN_CONTYPE
    geom.conaffinity = TERRAIN_CONAFFINITY
    geom.condim = 3
    geom.priority = 1
    return lowest, elevation_range


def _add_terrain_boxes(spec: mujoco.MjSpec, boxes: list[TerrainBox], like: mujoco.MjsGeom) -> None:
    """Adds each box as a world geom with the contact settings of the height field geom `like`."""
    for index, box in enumerate(boxes):
        geom = spec.worldbody.add_geom()
        geom.name = f"{TERRAIN_BOX_PREFIX}{index}"
        geom.type = mujoco.mjtGeom.mjGEOM_BOX
        geom.pos, geom.size = list(box.center_W), list(box.half_size)
        geom.friction, geom.contype, geom.conaffinity = list(like.friction), like.contype, like.conaffinity
        geom.condim, geom.priority = like.condim, like.priority


def _add_contact_sensor(spec: mujoco.MjSpec, name: str, geom_name: str, with_force: bool) -> None:
    sensor = spec.add_sensor()
    sensor.name = name
    sensor.type = mujoco.mjtSensor.mjSENS_CONTACT
    sensor.objtype = mujoco.mjtObj.mjOBJ_GEOM
    sensor.objname = geom_name
    # intprm = (data fields, reduction, slots). Robot-robot contacts are filtered out, so any match is terrain.
    if with_force:
        sensor.intprm[:3] = [_CONTACT_FOUND | _CONTACT_FORCE, _REDUCE_NETFORCE, 1]
    else:
        sensor.intprm[:3] = [_CONTACT_FOUND, _REDUCE_NONE, 1]


def _add_frame_sensor(spec: mujoco.MjSpec, name: str, kind: mujoco.mjtSensor, geom_name: str) -> None:
    sensor = spec.add_sensor()
    sensor.name = name
    sensor.type = kind
    sensor.objtype = mujoco.mjtObj.mjOBJ_GEOM
    sensor.objname = geom_name


def _add_sensors(spec: mujoco.MjSpec) -> None:
    for leg, foot in zip(constants.LEG_NAMES, constants.FOOT_GEOM_NAMES):
        _add_contact_sensor(spec, f"{leg}_foot_contact", foot, with_force=True)
        _add_frame_sensor(spec, f"{leg}_foot_position", mujoco.mjtSensor.mjSENS_FRAMEPOS, foot)
        _add_frame_sensor(spec, f"{leg}_foot_velocity", mujoco.mjtSensor.mjSENS_FRAMELINVEL, foot)
        _add_frame_sensor(spec, f"{leg}_foot_angular_velocity", mujoco.mjtSensor.mjSENS_FRAMEANGVEL, foot)
    for leg, thigh in zip(constants.LEG_NAMES, constants.THIGH_GEOM_NAMES):
        _add_contact_sensor(spec, f"{leg}_thigh_contact", thigh, with_force=False)
    for leg, calf in zip(constants.LEG_NAMES, constants.CALF_GEOM_NAMES):
        _add_contact_sensor(spec, f"{leg}_calf_contact", calf, with_force=False)
    _add_contact_sensor(spec, "trunk_contact", constants.TRUNK_GEOM_NAME, with_force=False)
    for name in constants.ACTUATOR_NAMES:
        sensor = spec.add_sensor()
        sensor.name = f"{name}_force"
        sensor.type = mujoco.mjtSensor.mjSENS_ACTUATORFRC
        sensor.objtype = mujoco.mjtObj.mjOBJ_ACTUATOR
        sensor.objname = name


def _sensor_columns(model: mujoco.MjModel, name: str) -> np.ndarray:
    sensor = model.sensor(name)
    return np.arange(sensor.adr[0], sensor.adr[0] + sensor.dim[0])


def _sensor_slices(model: mujoco.MjModel) -> SensorSlices:
    legs = constants.LEG_NAMES
    return SensorSlices(
        foot_contact=np.stack([_sensor_columns(model, f"{leg}_foot_contact") for leg in legs]),
        foot_position=np.stack([_sensor_columns(model, f"{leg}_foot_position") for leg in legs]),
        foot_velocity=np.stack([_sensor_columns(model, f"{leg}_foot_velocity") for leg in legs]),
        foot_angular_velocity=np.stack([_sensor_columns(model, f"{leg}_foot_angular_velocity") for leg in legs]),
        thigh_contact=np.array([_sensor_columns(model, f"{leg}_thigh_contact")[0] for leg in legs]),
        calf_contact=np.array([_sensor_columns(model, f"{leg}_calf_contact")[0] for leg in legs]),
        trunk_contact=int(_sensor_columns(model, "trunk_contact")[0]),
        actuator_force=np.array([_sensor_columns(model, f"{name}_force")[0] for name in constants.ACTUATOR_NAMES]),
    )


def build_training_model(
    physics: PhysicsConfig, terrain: TerrainMap | None = None, boxes: list[TerrainBox] | None = None
) -> TrainingModel:
    """The compiled Go1 training model on a plane (terrain None) or on the terrain map's height field, with
    `boxes` standing on it (training.env.terrain.stair_boxes; on the plane, a script's own)."""
    spec = go1_spec(physics.time_step)
    _replace_motors_by_servos(spec)
    boxes = list(boxes or [])
    if terrain is None:
        add_ground_plane(spec)
        ground_name = GROUND_GEOM_NAME
    else:
        lowest, elevation_range = _add_height_field(spec, terrain)
        ground_name = TERRAIN_GEOM_NAME
    _add_terrain_boxes(spec, boxes, spec.geom(ground_name))
    _add_sensors(spec)
    if physics.cone not in ("pyramidal", "elliptic"):
        raise ValueError(f"physics.cone must be 'pyramidal' or 'elliptic', got {physics.cone!r}")
    spec.option.cone = (
        mujoco.mjtCone.mjCONE_PYRAMIDAL if physics.cone == "pyramidal" else mujoco.mjtCone.mjCONE_ELLIPTIC
    )
    spec.option.impratio = physics.impratio
    spec.option.iterations = physics.solver_iterations
    spec.option.tolerance = physics.solver_tolerance
    spec.option.ls_iterations = physics.line_search_iterations
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
    model = spec.compile()
    if terrain is not None:
        model.hfield_data[:] = ((terrain.heights - lowest) / elevation_range).astype(np.float32).ravel()
    return TrainingModel(
        model=model,
        sensors=_sensor_slices(model),
        joint_qpos=joint_qpos_indices(model),
        joint_dof=joint_dof_indices(model),
        actuators=actuator_indices(model),
        trunk_body=model.body(constants.TRUNK_BODY_NAME).id,
        ground_geom=model.geom(ground_name).id,
        terrain=terrain,
        terrain_box_geoms=np.array([model.geom(f"{TERRAIN_BOX_PREFIX}{k}").id for k in range(len(boxes))], dtype=int),
    )
