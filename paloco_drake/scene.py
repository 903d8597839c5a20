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

Composition (Drake's ``AddIiwa(plant)`` pattern): ``add_plant`` makes the plant, ``add_go1``
and ``add_terrain`` add models to it before the caller finalizes it (after adding whatever
else it wants), and ``make_go1_scene`` gathers the handles afterwards. ``add_go1_scene`` does
all four for a plant with the Go1 and its terrain alone.

Joint PD. By default (``PlantConfig.joint_pd = "system"``) the Go1's actuators are plain torque inputs and
the 200 Hz PD is a system outside the plant (``PrimitivePdController``, C++ primitives): the training PD
(MuJoCo's explicit position servo, ``paloco_drake.action.pd_torque``) to round-off. With ``joint_pd =
"plant"`` they are Drake PD-controlled actuators instead: the plant computes the PD inside its step, clamped
by the actuators' effort limits (go1.xml's ctrlrange, the training torque limits), from the desired state
``[q*, 0]`` on ``plant.get_desired_state_input_port(model_instance)``. SAP solves that PD implicitly, with the
end-of-step joint angle q_n + h v_{n+1}, which adds h Kp to the damping; the plant is given Kd - h Kp
(``plant_pd_gains``), so its law is Kp (q* - q_n) - Kd v_{n+1}, the training PD's with the end-of-step rate
for the start-of-step one (within 0.03 rad of it over 0.4 s of large swings in the air,
tests/test_sim_to_sim_parity.py). It is not the default because it is not faster here: measured in one
process, alternating, on this 2-core machine with a training job running, the plant PD made a standing plant
6-9 % slower and the closed PA-LOCO walk about 7 % slower than the PD system.

State: the systems read the Go1 through its own model instance's state port,
x = [q_WB (w x y z), p_WB (3), joints (12), w_WB_W (3), v_WB_W (3), joint rates (12)];
the indices are found by name (``go1_state_indexing``), never assumed, so other models
in the plant do not shift them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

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
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    CoulombFriction,
    MultibodyPlant,
    MultibodyPlantConfig,
)
from pydrake.multibody.tree import Body, JacobianWrtVariable, ModelInstanceIndex, PdControllerGains
from pydrake.systems.framework import Context, DiagramBuilder, InputPort, OutputPort

from paloco_drake.go1_model import (
    Go1ModelError,
    Go1ModelFile,
    find_go1_parts,
    load_go1_model,
    set_go1_actuators,
    set_go1_joint_damping,
)
from paloco_drake.go1_state import Go1State, Go1StateIndexing, decode_state, encode_state
from paloco_drake.models.go1 import constants
from paloco_drake.terrain import SceneTerrain, TerrainBox, stairs, terrain_height_and_normal

__all__ = [
    "ContactParameters",
    "Go1ModelError",
    "Go1ModelFile",
    "Go1Model",
    "Go1Scene",
    "Go1State",
    "Go1StateIndexing",
    "PlantConfig",
    "SceneTerrain",
    "TerrainBox",
    "TerrainModel",
    "add_go1",
    "add_go1_scene",
    "add_plant",
    "add_terrain",
    "contact_properties",
    "decode_state",
    "drake_friction_for_effective",
    "encode_state",
    "go1_state_indexing",
    "loaded_standing_pose",
    "make_go1_scene",
    "plant_pd_gains",
    "set_contact_material",
    "stairs",
    "terrain_height_and_normal",
    "standing_trunk_height",
]

DISCRETE_CONTACT_APPROXIMATIONS = ("sap", "tamsi", "similar", "lagged")
JOINT_PD_LOCATIONS = ("plant", "system")
"""Where the joint PD runs: inside the plant (PD-controlled actuators) or in a system feeding its actuation."""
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
class PlantConfig:
    time_step: float = constants.SIMULATION_TIME_STEP
    """s; the discrete plant's step (and the PD rate)."""
    discrete_contact_approximation: str = "sap"
    """One of DISCRETE_CONTACT_APPROXIMATIONS."""
    contact: ContactParameters = field(default_factory=ContactParameters)
    joint_pd: str = "system"
    """One of JOINT_PD_LOCATIONS (module docstring): "system" (the default) or "plant"."""
    sampled_output_ports: bool = False
    """Whether the plant's output ports (contact results, net actuation) are sampled (True, Drake's own default):
    computed at every step and holding that step's results, or live (False, the default here): computed only
    when a system reads them, for the step about to be taken from the current state, which that step then
    reuses. Live ports make the loop about a tenth faster. What reads the contact forces of the last step, as
    the training env's sensors do, asks for sampled ones: a teacher's S_t (PrivilegedState), so
    build_evaluation_diagram rejects a teacher on a live plant, and makes a sampled one for a teacher when it
    makes the plant itself (paloco_drake.evaluation.needs_sampled_output_ports)."""

    go1_model: Go1ModelFile | None = None
    """The Go1 model file add_go1_scene loads (None: the project's go1.xml; paloco_drake.go1_model)."""

    def __post_init__(self) -> None:
        if self.joint_pd not in JOINT_PD_LOCATIONS:
            raise ValueError(f"unknown joint_pd {self.joint_pd!r}; choose one of {JOINT_PD_LOCATIONS}")


def drake_friction_for_effective(effective: float, other: float) -> float:
    """The coefficient b with 2 a b / (a + b) = effective, for a = other (Drake's combination rule)."""
    if not 0.0 < effective < 2.0 * other:
        raise ValueError(
            f"an effective friction of {effective} cannot be reached against a robot friction of {other}: "
            f"Drake's combined friction 2ab/(a+b) stays below {2.0 * other}"
        )
    return effective * other / (2.0 * other - effective)


@dataclass(frozen=True, eq=False)
class Go1Model:
    """What add_go1 added to a plant that is not finalized yet."""

    model_instance: ModelInstanceIndex
    trunk: Body
    """The hip joints' parent body (disturbance forces act at its centre of mass)."""
    robot_geometry_ids: tuple[GeometryId, ...]
    """Every collision geometry of the Go1."""
    foot_geometry_ids: tuple[GeometryId, ...]
    """Foot spheres, leg order."""
    trunk_geometry_ids: tuple[GeometryId, ...]
    """The trunk's collision geometries."""
    thigh_geometry_ids: tuple[tuple[GeometryId, ...], ...]
    """Per leg (leg order), the thigh's collision geometries."""
    calf_geometry_ids: tuple[tuple[GeometryId, ...], ...]
    """Per leg (leg order), the calf's collision geometries without the foot sphere."""
    joint_pd: str = "system"
    """Where the joint PD runs (JOINT_PD_LOCATIONS): "plant" if the actuators are PD-controlled."""
    joint_names: tuple[str, ...] = constants.JOINT_NAMES
    """The model's names of the 12 joints, in the project's joint order."""
    floating_body_name: str = constants.TRUNK_BODY_NAME
    """The body that floats (the trunk, or a body welded to it without offset)."""
    p_CalfFoot_Calf: np.ndarray = field(default_factory=lambda: np.tile(constants.p_CalfFoot_Calf, (4, 1)))
    """m; (4, 3) foot sphere centres in the calf frames, leg order."""
    foot_radii: np.ndarray = field(default_factory=lambda: np.full(4, constants.FOOT_RADIUS))
    """m; (4,) foot sphere radii, leg order."""
    trunk_half_width: float = float(-constants.p_TrunkHip_Trunk[0, 1])
    """m; how far the trunk's collision geometry reaches along -y of the trunk frame (its right side)."""
    model_file: Go1ModelFile | None = None
    """The file it came from (None: the project's go1.xml)."""
    notes: tuple[str, ...] = ()
    """What the loader adapted (paloco_drake.go1_model), for the user to read."""


@dataclass(frozen=True)
class TerrainModel:
    """What add_terrain added: the terrain's collision geometries, welded to the world."""

    terrain: SceneTerrain
    ground_geometry_id: GeometryId
    box_geometry_ids: tuple[GeometryId, ...]
    """One per terrain box, in the order of terrain.boxes."""

    @property
    def geometry_ids(self) -> tuple[GeometryId, ...]:
        return (self.ground_geometry_id, *self.box_geometry_ids)


@dataclass
class Go1Scene:
    """Named handles to a finalized plant with the Go1 and its terrain in it (make_go1_scene)."""

    plant: MultibodyPlant
    scene_graph: SceneGraph
    model_instance: ModelInstanceIndex
    trunk: Body
    indexing: Go1StateIndexing
    """Indices into the Go1 instance's own state, plant.get_state_output_port(model_instance)."""
    foot_geometry_ids: tuple[GeometryId, ...]
    """Foot spheres, leg order."""
    robot_geometry_ids: tuple[GeometryId, ...]
    p_BoBcm_B: np.ndarray
    """m; the trunk's centre of mass in the trunk frame (where disturbance forces act)."""
    terrain: SceneTerrain
    go1: Go1Model
    terrain_model: TerrainModel

    @property
    def trunk_geometry_ids(self) -> tuple[GeometryId, ...]:
        return self.go1.trunk_geometry_ids

    @property
    def ground_geometry_id(self) -> GeometryId:
        return self.terrain_model.ground_geometry_id

    def get_go1_state_output_port(self) -> OutputPort:
        """The Go1's own [q, v] (indexing), whatever else the plant holds."""
        return self.plant.get_state_output_port(self.model_instance)

    @property
    def joint_pd(self) -> str:
        """Where the joint PD runs ("plant" or "system", JOINT_PD_LOCATIONS)."""
        return self.go1.joint_pd

    def get_desired_state_input_port(self) -> InputPort:
        """[q* (12), v* (12)] of the plant's joint PD, actuator (= joint) order; only with joint_pd "plant"."""
        if self.joint_pd != "plant":
            raise RuntimeError('the Go1\'s actuators have no PD in the plant (joint_pd "system")')
        return self.plant.get_desired_state_input_port(self.model_instance)

    def get_actuation_input_port(self) -> InputPort:
        """N m, joint order: the torque on the Go1's actuators (added to the plant PD's, if any, before the limits)."""
        return self.plant.get_actuation_input_port(self.model_instance)

    def get_net_actuation_output_port(self) -> OutputPort:
        """N m, joint order: the actuation the plant applied, its PD's included (sampled at each plant step)."""
        return self.plant.get_net_actuation_output_port(self.model_instance)


def set_contact_material(properties: ProximityProperties, parameters: ContactParameters, friction: float) -> None:
    """Writes the point-contact material of `parameters`, with Coulomb friction `friction`, into `properties`."""
    values = {
        "point_contact_stiffness": parameters.point_contact_stiffness,
        "hunt_crossley_dissipation": parameters.hunt_crossley_dissipation,
        "relaxation_time": parameters.relaxation_time,
        "coulomb_friction": CoulombFriction(friction, friction),
    }
    for name, value in values.items():
        properties.UpdateProperty("material", name, value)


def contact_properties(parameters: ContactParameters, friction: float) -> ProximityProperties:
    """New ProximityProperties with the contact material of `parameters` and friction `friction`."""
    properties = ProximityProperties()
    set_contact_material(properties, parameters, friction)
    return properties


def plant_pd_gains(time_step: float, kp: float = constants.KP, kd: float = constants.KD) -> PdControllerGains:
    """The gains that make SAP's implicit PD the training PD at step `time_step` (module docstring).

    SAP's force is Kp (q* - q_n - h v_{n+1}) - Kd' v_{n+1}; with Kd' = Kd - h Kp it is Kp (q* - q_n) - Kd v_{n+1}.
    """
    damping = float(kd) - float(time_step) * float(kp)
    if not damping >= 0.0:
        raise ValueError(f"a plant PD needs Kd >= h Kp: Kd {kd}, h {time_step} s, Kp {kp}")
    return PdControllerGains(p=float(kp), d=damping)


def set_joint_damping(
    plant: MultibodyPlant,
    context: Context,
    model_instance: ModelInstanceIndex,
    damping: float,
    joint_names: tuple[str, ...] = constants.JOINT_NAMES,
) -> None:
    """Sets, in `context`, the viscous damping of the Go1's joints: `damping` (N m s/rad) on thigh and calf,
    constants.ABDUCTION_DAMPING_FACTOR of it on hip abduction. Joints found by name (the model's names, in the
    project's joint order: Go1Model.joint_names)."""
    for name, kind in zip(joint_names, constants.JOINT_KINDS * constants.NUM_LEGS):
        joint = plant.GetJointByName(name, model_instance)
        factor = constants.ABDUCTION_DAMPING_FACTOR if kind == "hip" else 1.0
        joint.SetDampingVector(context, np.array([factor * damping]))


def go1_state_indexing(
    plant: MultibodyPlant,
    model_instance: ModelInstanceIndex,
    floating_body_name: str = constants.TRUNK_BODY_NAME,
    joint_names: tuple[str, ...] = constants.JOINT_NAMES,
) -> Go1StateIndexing:
    """The Go1's indices in its instance's own state vector, found by name on a finalized plant.

    Each whole-plant position and velocity index is tagged with its own number, then read back
    through the instance's selector, so the result holds whatever the order of the plant's models.
    """
    nq, nv = plant.num_positions(), plant.num_velocities()
    instance_q = plant.GetPositionsFromArray(model_instance, np.arange(nq, dtype=float)).astype(int)
    instance_v = plant.GetVelocitiesFromArray(model_instance, np.arange(nv, dtype=float)).astype(int)
    q_local = {int(global_index): k for k, global_index in enumerate(instance_q)}
    v_local = {int(global_index): k for k, global_index in enumerate(instance_v)}
    nq_go1 = instance_q.size
    trunk = plant.GetBodyByName(floating_body_name, model_instance)
    if not trunk.is_floating_base_body():
        raise RuntimeError(f"the Go1's {floating_body_name!r} must be a floating body")
    q_start = q_local[trunk.floating_positions_start()]
    v_start = nq_go1 + v_local[trunk.floating_velocities_start_in_v()]
    joints = [plant.GetJointByName(name, model_instance) for name in joint_names]
    return Go1StateIndexing(
        num_positions=nq_go1,
        num_velocities=instance_v.size,
        quaternion=np.arange(q_start, q_start + 4),
        position=np.arange(q_start + 4, q_start + 7),
        angular_velocity=np.arange(v_start, v_start + 3),
        linear_velocity=np.arange(v_start + 3, v_start + 6),
        joint_positions=np.array([q_local[joint.position_start()] for joint in joints]),
        joint_velocities=np.array([nq_go1 + v_local[joint.velocity_start()] for joint in joints]),
    )


def add_plant(builder: DiagramBuilder, plant_config: PlantConfig | None = None) -> tuple[MultibodyPlant, SceneGraph]:
    """A discrete MultibodyPlant (not finalized) with its SceneGraph, configured as the project evaluates."""
    plant_config = plant_config if plant_config is not None else PlantConfig()
    if plant_config.discrete_contact_approximation not in DISCRETE_CONTACT_APPROXIMATIONS:
        raise ValueError(
            f"unknown discrete_contact_approximation {plant_config.discrete_contact_approximation!r}; "
            f"choose one of {DISCRETE_CONTACT_APPROXIMATIONS}"
        )
    return AddMultibodyPlant(
        MultibodyPlantConfig(
            time_step=plant_config.time_step,
            contact_model="point",
            use_sampled_output_ports=plant_config.sampled_output_ports,
            discrete_contact_approximation=plant_config.discrete_contact_approximation,
        ),
        builder,
    )


def _check_not_finalized(plant: MultibodyPlant) -> None:
    if plant.is_finalized():
        raise RuntimeError("add the Go1, the terrain and other models before plant.Finalize()")
    if not plant.geometry_source_is_registered():
        raise RuntimeError("the plant has no SceneGraph: make it with AddMultibodyPlant or add_plant")


def add_go1(
    plant: MultibodyPlant,
    scene_graph: SceneGraph,
    contact: ContactParameters | None = None,
    model_name: str | None = None,
    joint_pd: str = "system",
    model_file: Go1ModelFile | str | Path | None = None,
) -> Go1Model:
    """Adds the Go1 to a plant that is not finalized, with explicit contact properties and no self-collision.

    `scene_graph` is the plant's (AddMultibodyPlant's second result): pydrake offers no way to reach it
    from the plant before Finalize, and the robot's contact properties are replaced there.
    `model_name` renames the model instance (needed for a second Go1 in one plant).
    `joint_pd` "plant" makes the actuators PD-controlled (plant_pd_gains), "system" leaves them torque inputs.
    `model_file` (a Go1ModelFile or a path) loads a URDF, SDF or MJCF Go1 instead of the project's go1.xml; its
    joints, feet and actuators are found and adapted as paloco_drake.go1_model says (both go through that path),
    and a file that is not a Go1 raises a Go1ModelError naming what is missing.
    """
    contact = contact if contact is not None else ContactParameters()
    if joint_pd not in JOINT_PD_LOCATIONS:
        raise ValueError(f"unknown joint_pd {joint_pd!r}; choose one of {JOINT_PD_LOCATIONS}")
    _check_not_finalized(plant)
    if model_file is not None and not isinstance(model_file, Go1ModelFile):
        model_file = Go1ModelFile(Path(model_file))
    model_instance, notes = load_go1_model(plant, model_file, model_name)
    parts = find_go1_parts(plant, scene_graph, model_instance, dict(model_file.feet) if model_file else None)
    notes += parts.notes
    notes += set_go1_actuators(plant, model_instance, parts)
    notes += set_go1_joint_damping(parts, model_file)

    # Every robot geometry gets explicit contact properties (see the module docstring).
    source_id = plant.get_source_id()
    inspector = scene_graph.model_inspector()
    robot_geometry_ids: list[GeometryId] = []
    for body_index in plant.GetBodyIndices(model_instance):
        frame_id = plant.GetBodyFrameIdOrThrow(body_index)
        for geometry_id in inspector.GetGeometries(frame_id, Role.kProximity):
            properties = ProximityProperties(inspector.GetProximityProperties(geometry_id))
            set_contact_material(properties, contact, contact.robot_friction)
            scene_graph.AssignRole(source_id, geometry_id, properties, RoleAssign.kReplace)
            robot_geometry_ids.append(geometry_id)

    # The robot does not collide with itself, as in the MuJoCo scene.
    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeWithin(GeometrySet(robot_geometry_ids))
    )

    if joint_pd == "plant":
        gains = plant_pd_gains(plant.time_step())
        for index in plant.GetJointActuatorIndices():  # (per instance only after Finalize)
            if plant.get_joint_actuator(index).model_instance() == model_instance:
                plant.get_joint_actuator(index).set_controller_gains(gains)

    return Go1Model(
        model_instance=model_instance,
        trunk=parts.trunk,
        robot_geometry_ids=tuple(robot_geometry_ids),
        foot_geometry_ids=parts.foot_geometry_ids,
        trunk_geometry_ids=parts.trunk_geometry_ids,
        thigh_geometry_ids=parts.thigh_geometry_ids,
        calf_geometry_ids=parts.calf_geometry_ids,
        joint_pd=joint_pd,
        joint_names=tuple(joint.name() for joint in parts.joints),
        floating_body_name=parts.floating_body.name(),
        p_CalfFoot_Calf=parts.p_CalfFoot_Calf,
        foot_radii=parts.foot_radii,
        trunk_half_width=parts.trunk_half_width,
        model_file=model_file,
        notes=tuple(notes),
    )


def add_terrain(
    plant: MultibodyPlant, terrain: SceneTerrain | None = None, contact: ContactParameters | None = None
) -> TerrainModel:
    """Welds the ground (a large box, maybe inclined) and the terrain boxes to the world of an unfinalized plant."""
    terrain = terrain if terrain is not None else SceneTerrain()
    contact = contact if contact is not None else ContactParameters()
    _check_not_finalized(plant)
    world = plant.world_body()
    # The ground is a large box whose top face passes through the world origin. (A HalfSpace
    # would do for point contact, but Drake then warns that half spaces are not supported
    # for deformable contact.)
    R_WG = RollPitchYaw(0.0, -terrain.ground_pitch, 0.0).ToRotationMatrix()
    ground_pose = RigidTransform(R_WG, R_WG.multiply(np.array([0.0, 0.0, -0.5 * GROUND_THICKNESS])))
    ground_shape = Box(GROUND_SIZE, GROUND_SIZE, GROUND_THICKNESS)
    ground_friction = drake_friction_for_effective(terrain.ground_friction, contact.robot_friction)
    ground_id = plant.RegisterCollisionGeometry(
        world, ground_pose, ground_shape, "ground", contact_properties(contact, ground_friction)
    )
    plant.RegisterVisualGeometry(world, ground_pose, ground_shape, "ground_visual", np.array([0.55, 0.6, 0.55, 1.0]))
    box_ids = []
    for box in terrain.boxes:
        pose = RigidTransform(RollPitchYaw(*box.rpy), np.asarray(box.position, dtype=float))
        shape = Box(*box.size)
        box_friction = drake_friction_for_effective(box.friction, contact.robot_friction)
        box_ids.append(
            plant.RegisterCollisionGeometry(world, pose, shape, box.name, contact_properties(contact, box_friction))
        )
        plant.RegisterVisualGeometry(world, pose, shape, f"{box.name}_visual", np.array([0.6, 0.5, 0.4, 1.0]))
    return TerrainModel(terrain=terrain, ground_geometry_id=ground_id, box_geometry_ids=tuple(box_ids))


def make_go1_scene(
    plant: MultibodyPlant, scene_graph: SceneGraph, go1: Go1Model, terrain_model: TerrainModel
) -> Go1Scene:
    """The Go1Scene handles of a finalized plant (state indexing through the Go1's own model instance)."""
    if not plant.is_finalized():
        raise RuntimeError("make_go1_scene needs the finalized plant: call plant.Finalize() first")
    actuator_joints = [
        plant.get_joint_actuator(index).joint().name() for index in plant.GetJointActuatorIndices(go1.model_instance)
    ]
    if tuple(actuator_joints) != go1.joint_names:
        raise RuntimeError(f"the Go1's actuators must follow the joint order {go1.joint_names}, got {actuator_joints}")
    return Go1Scene(
        plant=plant,
        scene_graph=scene_graph,
        model_instance=go1.model_instance,
        trunk=go1.trunk,
        indexing=go1_state_indexing(plant, go1.model_instance, go1.floating_body_name, go1.joint_names),
        foot_geometry_ids=go1.foot_geometry_ids,
        robot_geometry_ids=go1.robot_geometry_ids,
        p_BoBcm_B=np.asarray(go1.trunk.default_com()),
        terrain=terrain_model.terrain,
        go1=go1,
        terrain_model=terrain_model,
    )


def add_go1_scene(
    builder: DiagramBuilder,
    plant_config: PlantConfig | None = None,
    terrain: SceneTerrain | None = None,
) -> Go1Scene:
    """The Go1 and its terrain alone in a new plant, finalized: add_plant, add_go1, add_terrain, Finalize.

    A script that wants other models in the plant calls those pieces itself (README, "Composing a scene").
    """
    plant_config = plant_config if plant_config is not None else PlantConfig()
    plant, scene_graph = add_plant(builder, plant_config)
    go1 = add_go1(
        plant, scene_graph, plant_config.contact, joint_pd=plant_config.joint_pd, model_file=plant_config.go1_model
    )
    terrain_model = add_terrain(plant, terrain, plant_config.contact)
    plant.Finalize()
    return make_go1_scene(plant, scene_graph, go1, terrain_model)


class _KinematicGo1:
    """A throw-away continuous plant of the Go1 alone, for kinematic and static computations."""

    def __init__(self, model_file: Go1ModelFile | None = None) -> None:
        self.plant = MultibodyPlant(0.0)
        self.scene_graph = SceneGraph()  # the feet are found among the collision geometries
        self.plant.RegisterAsSourceForSceneGraph(self.scene_graph)
        self.model_instance, _ = load_go1_model(self.plant, model_file)
        parts = find_go1_parts(
            self.plant, self.scene_graph, self.model_instance, dict(model_file.feet) if model_file else None
        )
        self.plant.Finalize()
        self.context = self.plant.CreateDefaultContext()
        self.trunk = parts.floating_body
        self.calves = list(parts.calves)
        self.joints = list(parts.joints)
        self.p_CalfFoot_Calf = parts.p_CalfFoot_Calf
        self.foot_radii = parts.foot_radii

    def set_level_pose(self, joint_positions: np.ndarray) -> None:
        for joint, angle in zip(self.joints, joint_positions):
            joint.set_angle(self.context, float(angle))
        self.plant.SetFreeBodyPose(self.context, self.trunk, RigidTransform())

    def foot_heights(self) -> np.ndarray:
        """m; the lowest point of each foot sphere, leg order."""
        return np.array(
            [
                calf.EvalPoseInWorld(self.context).multiply(p_CalfFoot_Calf)[2] - radius
                for calf, p_CalfFoot_Calf, radius in zip(self.calves, self.p_CalfFoot_Calf, self.foot_radii)
            ]
        )


def standing_trunk_height(
    joint_positions: np.ndarray = constants.DEFAULT_JOINT_ANGLES,
    clearance: float = 0.0,
    model_file: Go1ModelFile | None = None,
) -> float:
    """Trunk height (m) at which the lowest foot sphere touches flat ground, for a level trunk (of the Go1 of
    `model_file`, None: the project's)."""
    go1 = _KinematicGo1(model_file)
    go1.set_level_pose(np.asarray(joint_positions, dtype=float))
    return float(-go1.foot_heights().min() + clearance)


def loaded_standing_pose(
    q_desired: np.ndarray = constants.DEFAULT_JOINT_ANGLES,
    kp: float = constants.KP,
    iterations: int = 8,
    model_file: Go1ModelFile | None = None,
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
    go1 = _KinematicGo1(model_file)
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
                    p_CalfFoot_Calf,
                    plant.world_frame(),
                    plant.world_frame(),
                )
                for calf, p_CalfFoot_Calf in zip(go1.calves, go1.p_CalfFoot_Calf)
            ]
        )
        # Static balance M vdot = tau_act + tau_gravity + J^T F = 0; the base has no actuator.
        J_vertical = J_feet[2::3]
        f_vertical, *_ = np.linalg.lstsq(J_vertical[:, v_base].T, -tau_gravity[v_base], rcond=None)
        tau_act = -(tau_gravity[v_joint] + J_vertical[:, v_joint].T @ f_vertical)
        q = q_desired - np.where(sagittal, tau_act / kp, 0.0)
    return q
