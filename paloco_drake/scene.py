"""Adds the Go1 and its terrain to a Drake DiagramBuilder: a discrete MultibodyPlant at 200 Hz.

Contact model: point contact solved by SAP (``discrete_contact_approximation="sap"``).
SAP is convex, so a 5 ms step stays stable with stiff contacts, and its linear
Kelvin-Voigt dissipation (``relaxation_time``) behaves like MuJoCo's soft constraints,
whose ``solref`` time constant plays the same role. Point contact matches what the
training simulator does with primitive geometry. The contact properties are set
explicitly on every geometry: left alone, SceneGraph fills in defaults (stiffness 1e6,
dissipation 50, relaxation 0.1) that make the robot much bouncier than in MuJoCo.

Friction: Drake combines two geometries' friction as 2ab/(a+b), MuJoCo takes the
ground's (its geom has priority in the project's MuJoCo scene). A terrain's
``friction`` here is the *effective* robot-terrain coefficient; the terrain geometry
gets the coefficient that, combined with the robot's, yields it.

State layout of a Go1 plant (one model instance): q = [q_WB (w x y z), p_WB (3), joints
(12)], v = [w_WB_W (3), v_WB_W (3), joint rates (12)]; joint columns are found by name
(``Go1StateIndexing``), never assumed.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.geometry import (
    Box,
    CollisionFilterDeclaration,
    GeometryId,
    GeometrySet,
    ProximityProperties,
    Role,
    RoleAssign,
    SceneGraph,
)
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    CoulombFriction,
    MultibodyPlant,
    MultibodyPlantConfig,
)
from pydrake.multibody.tree import Body, JacobianWrtVariable, ModelInstanceIndex
from pydrake.systems.framework import DiagramBuilder

from paloco_drake.go1_state import Go1State
from paloco_drake.models.go1 import constants

DISCRETE_CONTACT_APPROXIMATIONS = ("sap", "tamsi", "similar", "lagged")
GROUND_SIZE = 200.0
"""m; side of the square ground."""
GROUND_THICKNESS = 1.0
"""m."""


@dataclass(frozen=True)
class ContactParameters:
    """Compliant point-contact properties given to every robot and terrain geometry."""

    point_contact_stiffness: float = 2.0e5
    """N/m; a standing Go1 (about 31 N per foot) sinks about 0.2 mm."""
    relaxation_time: float = 0.02
    """s; SAP's dissipation time scale (MuJoCo's default solref time constant is also 0.02 s)."""
    hunt_crossley_dissipation: float = 20.0
    """s/m; the dissipation used by the TAMSI, similar and lagged approximations."""
    robot_friction: float = 1.0
    """Coefficient on every robot geometry (go1.xml); terrain friction is combined with it."""


@dataclass(frozen=True)
class TerrainBox:
    """A box obstacle or step, welded to the world."""

    name: str
    size: tuple[float, float, float]
    """m; full extents along the box's x, y, z."""
    position: tuple[float, float, float]
    """m; box centre in the world."""
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """rad; box orientation in the world."""
    friction: float = 1.0
    """Effective robot-box friction coefficient."""


@dataclass(frozen=True)
class TerrainConfig:
    """The ground (a half space, possibly inclined) and boxes on it."""

    ground_friction: float = 1.0
    """Effective robot-ground friction coefficient."""
    ground_pitch: float = 0.0
    """rad; inclination of the ground about the world y axis (positive: uphill towards +x)."""
    boxes: tuple[TerrainBox, ...] = ()


@dataclass(frozen=True)
class PlantConfig:
    time_step: float = constants.SIMULATION_TIME_STEP
    """s; the discrete plant's step (and the PD rate)."""
    discrete_contact_approximation: str = "sap"
    """One of DISCRETE_CONTACT_APPROXIMATIONS."""
    contact: ContactParameters = field(default_factory=ContactParameters)


def stairs(
    step_height: float,
    step_depth: float,
    num_steps: int,
    start_x: float = 1.0,
    width: float = 2.0,
    friction: float = 1.0,
) -> tuple[TerrainBox, ...]:
    """Stairs up along +x: step k is a box of height (k+1) * step_height starting at start_x + k * step_depth."""
    boxes = []
    for k in range(num_steps):
        height = (k + 1) * step_height
        boxes.append(
            TerrainBox(
                name=f"stair_{k}",
                size=(step_depth, width, height),
                position=(start_x + (k + 0.5) * step_depth, 0.0, height / 2.0),
                friction=friction,
            )
        )
    return tuple(boxes)


def drake_friction_for_effective(effective: float, other: float) -> float:
    """The coefficient b with 2 a b / (a + b) = effective, for a = other (Drake's combination rule)."""
    if not 0.0 < effective < 2.0 * other:
        raise ValueError(
            f"an effective friction of {effective} cannot be reached against a robot friction of {other}: "
            f"Drake's combined friction 2ab/(a+b) stays below {2.0 * other}"
        )
    return effective * other / (2.0 * other - effective)


@dataclass(frozen=True)
class Go1StateIndexing:
    """Where the Go1's quantities sit in the plant's state x = [q, v] (found by name)."""

    num_positions: int
    num_velocities: int
    quaternion: np.ndarray
    """Indices of q_WB (w x y z) in x."""
    position: np.ndarray
    """Indices of p_WB in x."""
    angular_velocity: np.ndarray
    """Indices of w_WB_W in x."""
    linear_velocity: np.ndarray
    """Indices of v_WB_W in x."""
    joint_positions: np.ndarray
    """Indices of the 12 joint angles in x, joint order."""
    joint_velocities: np.ndarray
    """Indices of the 12 joint rates in x, joint order."""

    @property
    def state_size(self) -> int:
        return self.num_positions + self.num_velocities


def decode_state(x: np.ndarray, indexing: Go1StateIndexing) -> Go1State:
    """Split a plant state vector into the Go1's named quantities."""
    x = np.asarray(x)
    return Go1State(
        quaternion_WB=x[indexing.quaternion],
        p_WB=x[indexing.position],
        w_WB_W=x[indexing.angular_velocity],
        v_WB_W=x[indexing.linear_velocity],
        joint_positions=x[indexing.joint_positions],
        joint_velocities=x[indexing.joint_velocities],
    )


def encode_state(state: Go1State, indexing: Go1StateIndexing) -> np.ndarray:
    """The plant state vector of a Go1State (inverse of decode_state)."""
    x = np.zeros(indexing.state_size)
    x[indexing.quaternion] = state.quaternion_WB
    x[indexing.position] = state.p_WB
    x[indexing.angular_velocity] = state.w_WB_W
    x[indexing.linear_velocity] = state.v_WB_W
    x[indexing.joint_positions] = state.joint_positions
    x[indexing.joint_velocities] = state.joint_velocities
    return x


@dataclass
class Go1Scene:
    """Named handles to what add_go1_scene built."""

    plant: MultibodyPlant
    scene_graph: SceneGraph
    model_instance: ModelInstanceIndex
    trunk: Body
    indexing: Go1StateIndexing
    foot_geometry_ids: tuple[GeometryId, ...]
    """Foot spheres, leg order."""
    robot_geometry_ids: tuple[GeometryId, ...]
    p_BoBcm_B: np.ndarray
    """m; the trunk's centre of mass in the trunk frame (where disturbance forces act)."""
    terrain: TerrainConfig


def _contact_properties(parameters: ContactParameters, friction: float) -> ProximityProperties:
    properties = ProximityProperties()
    _set_contact_material(properties, parameters, friction)
    return properties


def _set_contact_material(properties: ProximityProperties, parameters: ContactParameters, friction: float) -> None:
    values = {
        "point_contact_stiffness": parameters.point_contact_stiffness,
        "hunt_crossley_dissipation": parameters.hunt_crossley_dissipation,
        "relaxation_time": parameters.relaxation_time,
        "coulomb_friction": CoulombFriction(friction, friction),
    }
    for name, value in values.items():
        properties.UpdateProperty("material", name, value)


def _go1_indexing(plant: MultibodyPlant, model_instance: ModelInstanceIndex, trunk: Body) -> Go1StateIndexing:
    nq = plant.num_positions()
    q_start = trunk.floating_positions_start()
    v_start = nq + trunk.floating_velocities_start_in_v()
    joints = [plant.GetJointByName(name, model_instance) for name in constants.JOINT_NAMES]
    return Go1StateIndexing(
        num_positions=nq,
        num_velocities=plant.num_velocities(),
        quaternion=np.arange(q_start, q_start + 4),
        position=np.arange(q_start + 4, q_start + 7),
        angular_velocity=np.arange(v_start, v_start + 3),
        linear_velocity=np.arange(v_start + 3, v_start + 6),
        joint_positions=np.array([joint.position_start() for joint in joints]),
        joint_velocities=np.array([nq + joint.velocity_start() for joint in joints]),
    )


def add_go1_scene(
    builder: DiagramBuilder,
    plant_config: PlantConfig | None = None,
    terrain: TerrainConfig | None = None,
) -> Go1Scene:
    """Adds a discrete MultibodyPlant with the Go1, the ground and terrain boxes, finalized."""
    plant_config = plant_config if plant_config is not None else PlantConfig()
    terrain = terrain if terrain is not None else TerrainConfig()
    if plant_config.discrete_contact_approximation not in DISCRETE_CONTACT_APPROXIMATIONS:
        raise ValueError(
            f"unknown discrete_contact_approximation {plant_config.discrete_contact_approximation!r}; "
            f"choose one of {DISCRETE_CONTACT_APPROXIMATIONS}"
        )
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(
            time_step=plant_config.time_step,
            contact_model="point",
            discrete_contact_approximation=plant_config.discrete_contact_approximation,
        ),
        builder,
    )
    (model_instance,) = Parser(plant).AddModels(str(constants.go1_mjcf_path()))
    trunk = plant.GetBodyByName(constants.TRUNK_BODY_NAME, model_instance)
    contact = plant_config.contact

    # Every robot geometry gets explicit contact properties (see the module docstring).
    source_id = plant.get_source_id()
    inspector = scene_graph.model_inspector()
    robot_geometry_ids: list[GeometryId] = []
    for body_index in plant.GetBodyIndices(model_instance):
        frame_id = plant.GetBodyFrameIdOrThrow(body_index)
        for geometry_id in inspector.GetGeometries(frame_id, Role.kProximity):
            properties = ProximityProperties(inspector.GetProximityProperties(geometry_id))
            _set_contact_material(properties, contact, contact.robot_friction)
            scene_graph.AssignRole(source_id, geometry_id, properties, RoleAssign.kReplace)
            robot_geometry_ids.append(geometry_id)
    names_to_ids = {inspector.GetName(geometry_id).split("::")[-1]: geometry_id for geometry_id in robot_geometry_ids}
    missing = [name for name in constants.ROBOT_GEOM_NAMES if name not in names_to_ids]
    if missing:
        raise RuntimeError(f"go1.xml lacks the collision geometries {missing}")
    foot_geometry_ids = tuple(names_to_ids[name] for name in constants.FOOT_GEOM_NAMES)

    # The robot collides with the terrain only, as in the MuJoCo scene.
    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeWithin(GeometrySet(robot_geometry_ids))
    )

    world = plant.world_body()
    # The ground is a large box whose top face passes through the world origin. (A HalfSpace
    # would do for point contact, but Drake then warns that half spaces are not supported
    # for deformable contact.)
    R_WG = RollPitchYaw(0.0, -terrain.ground_pitch, 0.0).ToRotationMatrix()
    ground_pose = RigidTransform(R_WG, R_WG.multiply(np.array([0.0, 0.0, -0.5 * GROUND_THICKNESS])))
    ground_shape = Box(GROUND_SIZE, GROUND_SIZE, GROUND_THICKNESS)
    ground_friction = drake_friction_for_effective(terrain.ground_friction, contact.robot_friction)
    plant.RegisterCollisionGeometry(
        world, ground_pose, ground_shape, "ground", _contact_properties(contact, ground_friction)
    )
    plant.RegisterVisualGeometry(world, ground_pose, ground_shape, "ground_visual", np.array([0.55, 0.6, 0.55, 1.0]))
    for box in terrain.boxes:
        pose = RigidTransform(RollPitchYaw(*box.rpy), np.asarray(box.position, dtype=float))
        shape = Box(*box.size)
        box_friction = drake_friction_for_effective(box.friction, contact.robot_friction)
        plant.RegisterCollisionGeometry(world, pose, shape, box.name, _contact_properties(contact, box_friction))
        plant.RegisterVisualGeometry(world, pose, shape, f"{box.name}_visual", np.array([0.6, 0.5, 0.4, 1.0]))

    plant.Finalize()
    actuator_joints = [
        plant.get_joint_actuator(index).joint().name() for index in plant.GetJointActuatorIndices(model_instance)
    ]
    if tuple(actuator_joints) != constants.JOINT_NAMES:
        raise RuntimeError(
            f"go1.xml's actuators must follow the joint order {constants.JOINT_NAMES}, got {actuator_joints}"
        )

    return Go1Scene(
        plant=plant,
        scene_graph=scene_graph,
        model_instance=model_instance,
        trunk=trunk,
        indexing=_go1_indexing(plant, model_instance, trunk),
        foot_geometry_ids=foot_geometry_ids,
        robot_geometry_ids=tuple(robot_geometry_ids),
        p_BoBcm_B=np.asarray(trunk.default_com()),
        terrain=terrain,
    )


class _KinematicGo1:
    """A throw-away continuous plant of the Go1 alone, for kinematic and static computations."""

    def __init__(self) -> None:
        self.plant = MultibodyPlant(0.0)
        (self.model_instance,) = Parser(self.plant).AddModels(str(constants.go1_mjcf_path()))
        self.plant.Finalize()
        self.context = self.plant.CreateDefaultContext()
        self.trunk = self.plant.GetBodyByName(constants.TRUNK_BODY_NAME, self.model_instance)
        self.calves = [self.plant.GetBodyByName(name, self.model_instance) for name in constants.CALF_BODY_NAMES]
        self.joints = [self.plant.GetJointByName(name, self.model_instance) for name in constants.JOINT_NAMES]

    def set_level_pose(self, joint_positions: np.ndarray) -> None:
        for joint, angle in zip(self.joints, joint_positions):
            joint.set_angle(self.context, float(angle))
        self.plant.SetFreeBodyPose(self.context, self.trunk, RigidTransform())

    def foot_heights(self) -> np.ndarray:
        return np.array(
            [calf.EvalPoseInWorld(self.context).multiply(constants.p_CalfFoot_Calf)[2] for calf in self.calves]
        )


def standing_trunk_height(
    joint_positions: np.ndarray = constants.DEFAULT_JOINT_ANGLES, clearance: float = 0.0
) -> float:
    """Trunk height (m) at which the lowest foot sphere touches flat ground, for a level trunk."""
    go1 = _KinematicGo1()
    go1.set_level_pose(np.asarray(joint_positions, dtype=float))
    return float(-go1.foot_heights().min() + constants.FOOT_RADIUS + clearance)


def loaded_standing_pose(
    q_desired: np.ndarray = constants.DEFAULT_JOINT_ANGLES,
    kp: float = constants.KP,
    iterations: int = 8,
) -> np.ndarray:
    """Joint angles (rad) at which a PD holding q_desired carries the robot's weight at rest.

    A robot placed on the ground at q_desired itself sags and bounces, because the PD only
    pushes back once the joints have deflected by tau / Kp. Starting at this pose instead
    (foot forces that balance gravity on the trunk, by least squares, mapped to joint
    torques through the foot Jacobians, q = q* - tau / Kp, iterated) makes a closed-loop
    run begin at rest. The foot forces are vertical and only the thigh and calf joints
    deflect: how the weight splits between friction and hip abduction torque is not
    determined by statics, and in simulation a standing Go1's feet stay put and friction
    holds the hips near their targets.
    """
    go1 = _KinematicGo1()
    plant, context = go1.plant, go1.context
    q_desired = np.asarray(q_desired, dtype=float)
    q = q_desired.copy()
    v_joint = np.array([joint.velocity_start() for joint in go1.joints])
    v_base = np.arange(go1.trunk.floating_velocities_start_in_v(), go1.trunk.floating_velocities_start_in_v() + 6)
    sagittal = np.array([kind != "hip" for _ in constants.LEG_NAMES for kind in constants.JOINT_KINDS])
    for _ in range(iterations):
        go1.set_level_pose(q)
        tau_gravity = plant.CalcGravityGeneralizedForces(context)
        J_feet = np.vstack(
            [
                plant.CalcJacobianTranslationalVelocity(
                    context,
                    JacobianWrtVariable.kV,
                    calf.body_frame(),
                    constants.p_CalfFoot_Calf,
                    plant.world_frame(),
                    plant.world_frame(),
                )
                for calf in go1.calves
            ]
        )
        # Static balance M vdot = tau_act + tau_gravity + J^T F = 0; the base has no actuator.
        J_vertical = J_feet[2::3]
        f_vertical, *_ = np.linalg.lstsq(J_vertical[:, v_base].T, -tau_gravity[v_base], rcond=None)
        tau_act = -(tau_gravity[v_joint] + J_vertical[:, v_joint].T @ f_vertical)
        q = q_desired - np.where(sagittal, tau_act / kp, 0.0)
    return q
