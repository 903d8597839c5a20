"""The closed-loop evaluation Diagram: Go1 plant, PD, disturbances, observation, history and policy.

Timing. Physics and PD run at 200 Hz (the discrete plant's step h = 5 ms); the policy and
the observation history at 50 Hz. All discrete updates that fire at one instant read the
same pre-update context, so a policy event at t = k * 20 ms would only reach the plant one
plant step later, at t + h. Training (MuJoCo) applies a_k from the first physics step after
observing the state. To match it, the policy and history events fire at t = k * 20 ms - h/2:
the plant state is held over (t - h, t], so they see the same state as at t, and the plant
step at t already uses a_k. The first action is computed at initialization.
"""

from __future__ import annotations

import time as time_module
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import torch
from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams
from pydrake.math import RigidTransform
from pydrake.systems.analysis import InitializeParams, Simulator
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import LogVectorOutput, VectorLogSink

from paloco_drake import privileged
from paloco_drake.controller import PolicyController, add_policy_controller, add_teacher_controller
from paloco_drake.go1_state import Go1State
from paloco_drake.models.go1 import constants
from paloco_drake.pendulum import (
    PARKED_PIVOT_W,
    BodyMotion,
    ContactForceMeter,
    PendulumConfig,
    PendulumModel,
    add_pendulum,
    bob_energy,
)
from paloco_drake.policies import load_policy
from paloco_drake.policy.teacher import TeacherPolicy
from paloco_drake.rotations import express_in_body, rotation_matrix_from_quaternion
from paloco_drake.scenarios import Scenario
from paloco_drake.scene import (
    Go1ModelFile,
    Go1Scene,
    PlantConfig,
    add_go1,
    add_go1_scene,
    add_plant,
    add_terrain,
    encode_state,
    loaded_standing_pose,
    make_go1_scene,
    set_joint_damping,
    standing_trunk_height,
    terrain_height_and_normal,
)
from paloco_drake.systems import (
    FootContactSensor,
    ForceDisturbance,
    ObservationHistory,
    PlantPdTarget,
    PrimitivePdController,
    ProprioceptiveObservation,
    TorchPolicy,
    VelocityCommandSource,
)
from paloco_drake.systems.heading_hold import HeadingHold
from paloco_drake.systems.privileged_observation import ForceHistory, PrivilegedState, TerrainScan
from paloco_drake.systems.student_controller import ActionMixer


@dataclass
class EvaluationSystems:
    """The evaluation systems that add_evaluation_systems wired into a builder (not built yet)."""

    scene: Go1Scene
    pd_controller: PlantPdTarget | PrimitivePdController
    """Between q* and the plant: the plant PD's desired state (joint_pd "plant") or the PD system ("system")."""
    command_source: VelocityCommandSource
    disturbance: ForceDisturbance
    observation: ProprioceptiveObservation
    controller: PolicyController
    foot_contacts: FootContactSensor
    loggers: dict[str, VectorLogSink]
    pendulum: PendulumModel | None = None
    """The scenario's pendulum (its bob's contact force on the robot and motion are logged at the plant step)."""
    privileged: dict | None = None
    """A teacher's F_t, T_t, S_t systems (keys force, terrain, state); None for a student."""
    heading_hold: HeadingHold | None = None
    """Between the command source and the observation when the scenario holds the heading (heading_hold_gain)."""

    @property
    def history(self) -> ObservationHistory:
        return self.controller.history

    @property
    def policy(self) -> ActionMixer | TorchPolicy:
        """The system that holds q* and the action (the controller's zero-order hold)."""
        return self.controller.mixer


@dataclass
class EvaluationDiagram(EvaluationSystems):
    """The built Diagram and the handles of its systems."""

    diagram: Diagram = None  # type: ignore[assignment]


def policy_event_offset(plant_time_step: float, policy_period: float = constants.POLICY_TIME_STEP) -> float:
    """Offset of the 50 Hz events: half a plant step before each policy instant (module docstring)."""
    return policy_period - 0.5 * plant_time_step


def scenario_actuator_observation(scenario: Scenario) -> np.ndarray:
    """A_t of a scenario's joints and motors: its joint damping on every leg, the model's PD gains and torque
    limits, no action delay (the policy's targets reach the PD at once), and no dry joint friction, which Drake's
    joints do not have (a scenario cannot set it, so A_t says 0 N m, as the joints are)."""
    legs = constants.NUM_LEGS
    return privileged.actuator_observation(
        leg_joint_damping=np.full(legs, scenario.joint_damping),
        leg_joint_friction=np.zeros(legs),
        kp_ratio=1.0,
        kd_ratio=1.0,
        motor_strength=1.0,
        delay_steps=0,
    )


def needs_sampled_output_ports(policy_module: torch.nn.Module | str) -> bool:
    """Whether `policy_module`'s evaluation systems read the contact forces of the last plant step, so that its
    plant must be built with PlantConfig(sampled_output_ports=True): a teacher's S_t (PrivilegedState) does;
    a student, PA-LOCO or baseline policy reads none and runs faster on the default live ports."""
    module = load_policy(policy_module) if isinstance(policy_module, str) else policy_module
    return isinstance(module, TeacherPolicy)


def add_evaluation_systems(
    builder: DiagramBuilder,
    scene: Go1Scene,
    scenario: Scenario,
    policy_module: torch.nn.Module | str,
    log_period: float | None = None,
    policy_offset: float | None = None,
    name_prefix: str = "",
) -> EvaluationSystems:
    """Adds the PD, command, disturbance, observation, history, policy and loggers for the Go1 of `scene`.

    `scene` is a finalized plant already in `builder` (make_go1_scene or add_go1_scene); the systems
    read the Go1 through its own model instance's state port, so the plant may hold other models.
    `name_prefix` keeps the system names distinct when two robots share one Diagram.
    The disturbance's spatial forces go to the plant's one applied-force input: a caller that
    has forces of its own combines them (e.g. with a concatenating system) before that port.
    """
    plant = scene.plant
    time_step = plant.time_step()
    offset = policy_offset if policy_offset is not None else policy_event_offset(time_step)

    def add(name: str, system):
        return builder.AddNamedSystem(f"{name_prefix}{name}", system)

    if scene.joint_pd == "plant":
        # The 200 Hz PD runs inside the plant's step (scene module docstring); it reads [q*, 0].
        pd = add("pd_target", PlantPdTarget())
    else:
        # The 200 Hz PD from C++ primitives (the law of paloco_drake.action.pd_torque, as PdController).
        pd = add("pd_controller", PrimitivePdController(scene.indexing))
    command = add("velocity_command", VelocityCommandSource(scenario.command_schedule))
    command_port = command.get_command_output_port()
    heading_hold = None
    if scenario.heading_hold_gain is not None:
        heading_hold = add("heading_hold", HeadingHold(scene.indexing, gain=scenario.heading_hold_gain))
        builder.Connect(command_port, heading_hold.get_command_input_port())
        builder.Connect(scene.get_go1_state_output_port(), heading_hold.get_plant_state_input_port())
        command_port = heading_hold.get_command_output_port()
    disturbance = add(
        "force_disturbance",
        ForceDisturbance(scene.trunk.index(), scene.p_BoBcm_B, scene.indexing, windows=scenario.all_force_windows),
    )
    observation = add("proprioceptive_observation", ProprioceptiveObservation(scene.indexing))
    module = load_policy(policy_module) if isinstance(policy_module, str) else policy_module
    privileged_systems: dict[str, LeafSystem] = {}
    if isinstance(module, TeacherPolicy):
        if not plant.has_sampled_output_ports():
            raise ValueError(
                "a teacher's S_t reads the contact forces of the last plant step: build its plant with "
                "PlantConfig(sampled_output_ports=True) (the default, False, gives live output ports)"
            )
        # The teacher reads F_t, T_t and S_t, made from the plant by the privileged-observation systems.
        force_history = add("force_history", ForceHistory(scene.indexing, offset=offset))
        terrain_scan = add("terrain_scan", TerrainScan(scene.indexing, scene.terrain))
        privileged_state = add(
            "privileged_state",
            PrivilegedState(
                scene.indexing,
                scene.go1.foot_geometry_ids,
                scene.go1.thigh_geometry_ids,
                scene.go1.calf_geometry_ids,
                friction=scene.terrain.ground_friction,
                actuator_observation=(
                    scenario_actuator_observation(scenario)
                    if module.state_size == privileged.STATE_WITH_ACTUATORS_SIZE
                    else None
                ),
            ),
        )
        state_port = scene.get_go1_state_output_port()
        builder.Connect(disturbance.get_force_W_output_port(), force_history.get_force_W_input_port())
        builder.Connect(state_port, force_history.get_plant_state_input_port())
        builder.Connect(state_port, terrain_scan.get_plant_state_input_port())
        builder.Connect(state_port, privileged_state.get_plant_state_input_port())
        builder.Connect(plant.get_contact_results_output_port(), privileged_state.get_contact_results_input_port())
        privileged_systems = {"force": force_history, "terrain": terrain_scan, "state": privileged_state}
        controller = add_teacher_controller(
            builder,
            module,
            observation.get_observation_output_port(),
            {
                "force": force_history.get_force_observation_output_port(),
                "terrain": terrain_scan.get_terrain_observation_output_port(),
                "state": privileged_state.get_state_observation_output_port(),
            },
            offset,
            name_prefix=name_prefix,
        )
    else:
        controller = add_policy_controller(
            builder, module, observation.get_observation_output_port(), offset, name_prefix=name_prefix
        )
    policy = controller.mixer
    foot_contacts = add("foot_contact_sensor", FootContactSensor(scene.foot_geometry_ids))

    state_port = scene.get_go1_state_output_port()
    builder.Connect(policy.get_joint_target_output_port(), pd.get_q_desired_input_port())
    if isinstance(pd, PlantPdTarget):
        # The actuation input stays unconnected (zero feed-forward torque); the log reads what the plant applied.
        builder.Connect(pd.get_desired_state_output_port(), scene.get_desired_state_input_port())
        joint_torque_port = scene.get_net_actuation_output_port()
    else:
        builder.Connect(state_port, pd.get_plant_state_input_port())
        builder.Connect(pd.get_joint_torque_output_port(), scene.get_actuation_input_port())
        joint_torque_port = pd.get_joint_torque_output_port()
    builder.Connect(state_port, disturbance.get_plant_state_input_port())
    if scenario.all_force_windows:
        # Without windows the disturbance is only read by loggers (and a teacher's F_t), not at every plant step.
        builder.Connect(disturbance.get_spatial_forces_output_port(), plant.get_applied_spatial_force_input_port())
    builder.Connect(state_port, observation.get_plant_state_input_port())
    builder.Connect(command_port, observation.get_command_input_port())
    builder.Connect(policy.get_action_output_port(), observation.get_last_action_input_port())
    builder.Connect(plant.get_contact_results_output_port(), foot_contacts.get_contact_results_input_port())

    period = log_period if log_period is not None else time_step
    sources = {
        "state": state_port,
        "joint_torque": joint_torque_port,
        "force_W": disturbance.get_force_W_output_port(),
        "command": command_port,
        "foot_contact": foot_contacts.get_foot_contact_output_port(),
        "joint_target": policy.get_joint_target_output_port(),
    }
    loggers = {}
    for name, port in sources.items():
        loggers[name] = LogVectorOutput(port, builder, period)
        loggers[name].set_name(f"{name_prefix}log_{name}")
    systems = EvaluationSystems(scene, pd, command, disturbance, observation, controller, foot_contacts, loggers)
    systems.privileged = privileged_systems
    systems.heading_hold = heading_hold
    return systems


def add_pendulum_loggers(
    builder: DiagramBuilder, scene: Go1Scene, pendulum: PendulumModel, loggers: dict[str, VectorLogSink]
) -> None:
    """Logs, at every plant step, the bob's contact force on the robot, the part of it on the trunk (the rest is on
    the legs) and the bob's motion."""
    plant = scene.plant
    meter = builder.AddNamedSystem(
        "pendulum_contact_force", ContactForceMeter((pendulum.bob_geometry_id,), scene.robot_geometry_ids)
    )
    builder.Connect(plant.get_contact_results_output_port(), meter.get_contact_results_input_port())
    trunk_meter = builder.AddNamedSystem(
        "pendulum_trunk_contact_force", ContactForceMeter((pendulum.bob_geometry_id,), scene.trunk_geometry_ids)
    )
    builder.Connect(plant.get_contact_results_output_port(), trunk_meter.get_contact_results_input_port())
    motion = builder.AddNamedSystem("bob_motion", BodyMotion(pendulum.bob))
    builder.Connect(plant.get_body_poses_output_port(), motion.get_body_poses_input_port())
    builder.Connect(plant.get_body_spatial_velocities_output_port(), motion.get_body_spatial_velocities_input_port())
    for name, port in (
        ("pendulum_force", meter.get_force_on_B_W_output_port()),
        ("pendulum_trunk_force", trunk_meter.get_force_on_B_W_output_port()),
        ("bob_motion", motion.get_motion_output_port()),
    ):
        loggers[name] = LogVectorOutput(port, builder, plant.time_step())
        loggers[name].set_name(f"log_{name}")


def build_evaluation_diagram(
    scenario: Scenario,
    policy_module: torch.nn.Module | str,
    plant_config: PlantConfig | None = None,
    meshcat: Meshcat | None = None,
    log_period: float | None = None,
    policy_offset: float | None = None,
    builder: DiagramBuilder | None = None,
    scene: Go1Scene | None = None,
) -> EvaluationDiagram:
    """Wires the Go1 scene and the evaluation systems for `scenario`, with loggers on the signals of interest.

    With `builder` and `scene` given (a finalized plant the caller composed, e.g. with an extra body),
    the systems are added to that builder; otherwise a new builder gets add_go1_scene(scenario.terrain), with
    `plant_config` as given, or without one PlantConfig() with sampled output ports where the policy needs them
    (needs_sampled_output_ports: a teacher). `policy_offset` (s) overrides the offset of the 50 Hz events
    (default: policy_event_offset), e.g. 0.0 to study the one-plant-step latency that training does not have.
    """
    if (builder is None) != (scene is None):
        raise ValueError("give both builder and scene (a prebuilt scene in that builder), or neither")
    policy_module = load_policy(policy_module) if isinstance(policy_module, str) else policy_module
    pendulum = None
    if builder is None:
        builder = DiagramBuilder()
        if plant_config is None:
            # Live ports for a student (the foot-contact log's contact results are computed only when logged, and
            # the plant step reuses them); a teacher's S_t reads the last step's contact forces, held by sampled ones.
            plant_config = PlantConfig(sampled_output_ports=needs_sampled_output_ports(policy_module))
        if scenario.pendulum is None:
            scene = add_go1_scene(builder, plant_config, scenario.terrain)
        else:
            # The composition of the README: the Go1, the terrain and the pendulum in one plant.
            plant, scene_graph = add_plant(builder, plant_config)
            go1 = add_go1(
                plant,
                scene_graph,
                plant_config.contact,
                joint_pd=plant_config.joint_pd,
                model_file=plant_config.go1_model,
            )
            terrain = add_terrain(plant, scenario.terrain, plant_config.contact)
            pendulum = add_pendulum(plant, scene_graph, scenario.pendulum.pendulum, go1, terrain, plant_config.contact)
            plant.Finalize()
            scene = make_go1_scene(plant, scene_graph, go1, terrain)
    elif plant_config is not None:
        raise ValueError("plant_config has no effect on a prebuilt scene")
    elif scenario.pendulum is not None:
        raise ValueError("a prebuilt scene brings its own bodies: add the pendulum with paloco_drake.pendulum yourself")
    systems = add_evaluation_systems(builder, scene, scenario, policy_module, log_period, policy_offset)
    if pendulum is not None:
        add_pendulum_loggers(builder, scene, pendulum, systems.loggers)
        systems.pendulum = pendulum
    if meshcat is not None:
        MeshcatVisualizer.AddToBuilder(
            builder, scene.scene_graph, meshcat, MeshcatVisualizerParams(publish_period=1.0 / REPLAY_FRAMES_PER_SECOND)
        )
    diagram = builder.Build()
    diagram.set_name("go1_evaluation")
    return EvaluationDiagram(**vars(systems), diagram=diagram)


FOOTPRINT_HALF_LENGTH = 0.25
"""m; half the length of the box around the standing Go1's feet (they sit at about x = +-0.19 m, y = +-0.13 m)."""


def initial_go1_state(scenario: Scenario, model_file: Go1ModelFile | None = None) -> Go1State:
    """The Go1 (of `model_file`; None: the project's) at rest with a level trunk, standing on the ground unless
    the scenario says otherwise."""
    if scenario.initial_joint_positions is None:
        joint_positions = loaded_standing_pose(model_file=model_file)
    else:
        joint_positions = np.asarray(scenario.initial_joint_positions, dtype=float)
    height = scenario.initial_trunk_height
    if height is None:
        # On sloped or stepped terrain, the trunk starts high enough for the highest point under its feet.
        footprint = np.array([[x, y] for x in (-FOOTPRINT_HALF_LENGTH, FOOTPRINT_HALF_LENGTH) for y in (-0.15, 0.15)])
        terrain_top = max(0.0, float(terrain_height_and_normal(scenario.terrain, footprint)[0].max()))
        height = terrain_top + standing_trunk_height(joint_positions, clearance=0.001, model_file=model_file)
    return Go1State(
        quaternion_WB=np.array([1.0, 0.0, 0.0, 0.0]),
        p_WB=np.array([0.0, 0.0, height]),
        w_WB_W=np.zeros(3),
        v_WB_W=np.zeros(3),
        joint_positions=joint_positions,
        joint_velocities=np.zeros(constants.NUM_JOINTS),
    )


@dataclass
class PendulumLog:
    """The pendulum's side of a run, sampled at every plant step."""

    config: PendulumConfig
    time: np.ndarray
    force_on_robot_W: np.ndarray
    """N; the bob's contact force on the robot, world frame (T, 3)."""
    bob_motion: np.ndarray
    """[p_WBcm, v_WBcm_W, w_WB_W] of the bob (T, 9)."""
    pivot_W: np.ndarray
    """m; where the pivot was placed at release."""
    release_time: float
    time_step: float
    """s; the plant step over which each logged contact force acts."""
    swing_yaw: float = 0.0
    """rad; the heading of the swing plane: the bob swings along (-sin, cos, 0) of it, world frame."""
    force_on_trunk_W: np.ndarray | None = None
    """N; the part of force_on_robot_W on the trunk's geometry (T, 3); the rest is on the legs."""

    @property
    def delivered_impulse_W(self) -> np.ndarray:
        """N s; the impulse the bob delivered to the robot: the sum over plant steps of force times step."""
        return self.force_on_robot_W.sum(axis=0) * self.time_step

    @property
    def in_contact(self) -> np.ndarray:
        return np.linalg.norm(self.force_on_robot_W, axis=1) > 0.0

    @property
    def first_strike(self) -> slice:
        """Samples of the first contact episode: from the first contact to the first plant step without one.

        After it the bob, slowed but still swinging towards the robot, may touch it again (legs walking into it,
        the bob following the trunk); delivered_impulse_W counts those contacts too.
        """
        if not self.in_contact.any():
            return slice(0, 0)
        start = int(np.argmax(self.in_contact))
        length = (
            int(np.argmin(self.in_contact[start:])) if not self.in_contact[start:].all() else len(self.time) - start
        )
        return slice(start, start + length)

    @property
    def first_strike_impulse_W(self) -> np.ndarray:
        """N s; the impulse of the first contact episode alone."""
        return self.force_on_robot_W[self.first_strike].sum(axis=0) * self.time_step

    @property
    def first_strike_trunk_impulse_W(self) -> np.ndarray:
        """N s; the part of the first contact episode's impulse on the trunk (the rest went into the legs)."""
        if self.force_on_trunk_W is None:
            raise ValueError("this log has no trunk contact force (a PendulumLog made without it)")
        return self.force_on_trunk_W[self.first_strike].sum(axis=0) * self.time_step

    @property
    def contact_start_time(self) -> float:
        """s; the first plant step with bob-robot contact (NaN if it never touched)."""
        return float(self.time[np.argmax(self.in_contact)]) if self.in_contact.any() else float("nan")

    @property
    def bob_energy(self) -> np.ndarray:
        """J; the bob's kinetic plus potential energy (zero at the bottom of the swing)."""
        return bob_energy(self.config, self.bob_motion, self.pivot_W[2])

    @property
    def bob_speed(self) -> np.ndarray:
        return np.linalg.norm(self.bob_motion[:, 3:6], axis=1)


FALL_TILT_COSINE = 0.5
"""cos(60 deg): a trunk whose z axis is further than this from the local ground's normal has fallen."""
FALL_HEIGHT = 0.12
"""m; a trunk origin this close above the terrain under it has fallen."""


def has_fallen(quaternion_WB: np.ndarray, height_above_ground: np.ndarray, ground_normal_W: np.ndarray) -> np.ndarray:
    """Per sample, whether the trunk is tilted past 60 deg from the local ground normal or within 0.12 m of it."""
    z_B_W = rotation_matrix_from_quaternion(quaternion_WB)[..., :, 2]
    tilt_cosine = np.sum(z_B_W * ground_normal_W, axis=-1)
    return (tilt_cosine < FALL_TILT_COSINE) | (np.asarray(height_above_ground) < FALL_HEIGHT)


@dataclass
class SimulationLog:
    """What a closed-loop run recorded, sampled at the log period."""

    time: np.ndarray
    p_WB: np.ndarray
    quaternion_WB: np.ndarray
    v_WB_W: np.ndarray
    v_WB_B: np.ndarray
    w_WB_B: np.ndarray
    joint_positions: np.ndarray
    joint_velocities: np.ndarray
    joint_torques: np.ndarray
    """N m; the PD's torque for the plant step at each sample (with joint_pd "plant", the plant's net actuation)."""
    joint_targets: np.ndarray
    force_W: np.ndarray
    command: np.ndarray
    foot_contact: np.ndarray
    ground_height: np.ndarray
    """m; the terrain's height under the trunk (at p_WB's x, y)."""
    ground_normal_W: np.ndarray
    """The terrain's upward unit normal under the trunk, world frame."""
    wall_time: float
    """s of wall clock spent in the simulator."""
    pendulum: PendulumLog | None = None

    @property
    def real_time_factor(self) -> float:
        return float(self.time[-1] - self.time[0]) / self.wall_time if self.wall_time > 0 else float("inf")

    @property
    def trunk_height(self) -> np.ndarray:
        return self.p_WB[:, 2]

    @property
    def trunk_height_above_ground(self) -> np.ndarray:
        """m; trunk height above the terrain under it."""
        return self.p_WB[:, 2] - self.ground_height

    @property
    def fallen(self) -> np.ndarray:
        """(T,) True from the first sample at which the robot had fallen (see has_fallen) on."""
        return np.maximum.accumulate(
            has_fallen(self.quaternion_WB, self.trunk_height_above_ground, self.ground_normal_W)
        )

    @property
    def fell(self) -> bool:
        """True if the trunk ever tilted past 60 degrees from the local ground's normal or came within 0.12 m of it."""
        return bool(self.fallen.any())

    def columns(self) -> dict[str, np.ndarray]:
        """Flat, named columns (for CSV)."""
        columns: dict[str, np.ndarray] = {"time": self.time}
        for prefix, array, names in (
            ("p_WB", self.p_WB, "xyz"),
            ("quaternion_WB", self.quaternion_WB, "wxyz"),
            ("v_WB_W", self.v_WB_W, "xyz"),
            ("v_WB_B", self.v_WB_B, "xyz"),
            ("w_WB_B", self.w_WB_B, "xyz"),
            ("force_W", self.force_W, "xyz"),
            ("command", self.command, ("vx", "vy", "wz")),
        ):
            for k, name in enumerate(names):
                columns[f"{prefix}_{name}"] = array[:, k]
        for prefix, array in (
            ("q", self.joint_positions),
            ("v", self.joint_velocities),
            ("tau", self.joint_torques),
            ("q_target", self.joint_targets),
        ):
            for k, joint in enumerate(constants.JOINT_NAMES):
                columns[f"{prefix}_{joint.removesuffix('_joint')}"] = array[:, k]
        for k, leg in enumerate(constants.LEG_NAMES):
            columns[f"contact_{leg}"] = self.foot_contact[:, k]
        return columns


def trunk_half_width(scene: Go1Scene) -> float:
    """m; how far the trunk's collision geometry reaches to its right (-y of the trunk frame): for go1.xml's box,
    half its width."""
    return scene.go1.trunk_half_width


REPLAY_FRAMES_PER_SECOND = 25.0
"""Frames per second of a Meshcat replay (and of its visualizer's publishing)."""
REPLAY_CAMERA_OFFSET = np.array([-1.2, -2.2, 1.0])
"""m; the replay camera relative to the point it follows (behind the robot, to its right, above)."""
REPLAY_CAMERA_TARGET = np.array([0.0, 0.0, 0.3])
"""m; where it looks, relative to the same point (the trunk's height)."""
REPLAY_FOLLOWED_PATHS = ("/drake", "/Grid")
"""The Meshcat paths a replay shifts to keep the trunk over the viewer's origin (ScenarioRun.finish)."""


class ScenarioRun:
    """A Simulator of an evaluation Diagram, started from the scenario's initial Go1 state, advanced in steps.

    ``advance_to(t)`` runs to t; between calls a script may act on ``context`` (release a body,
    change a parameter); ``log()`` gathers what the loggers recorded so far. run_scenario is this
    with a list of timed events.
    """

    def __init__(
        self,
        evaluation: EvaluationDiagram,
        scenario: Scenario,
        realtime_rate: float = 0.0,
        meshcat: Meshcat | None = None,
    ):
        self.evaluation, self.scenario, self.meshcat = evaluation, scenario, meshcat
        scene = evaluation.scene
        self.context = evaluation.diagram.CreateDefaultContext()
        self.plant_context = scene.plant.GetMyMutableContextFromRoot(self.context)
        x0 = encode_state(initial_go1_state(scenario, scene.go1.model_file), scene.indexing)
        scene.plant.SetPositionsAndVelocities(self.plant_context, scene.model_instance, x0)
        if scenario.joint_damping:  # otherwise the model's own (go1.xml: none; a model file's is kept)
            set_joint_damping(
                scene.plant, self.plant_context, scene.model_instance, scenario.joint_damping, scene.go1.joint_names
            )
        self.simulator = Simulator(evaluation.diagram, self.context)
        self.simulator.set_target_realtime_rate(realtime_rate)
        self.wall_time = 0.0
        """s of wall clock spent in the simulator so far."""
        self._initialized = False
        self.pivot_W: np.ndarray | None = None
        self.swing_yaw = 0.0
        """rad; the heading of the pendulum's swing plane (its bob swings along this yaw's horizontal +y)."""
        if evaluation.pendulum is not None:
            # Held out of the way until it is aimed and released (pendulum_events).
            evaluation.pendulum.hold(scene.plant, self.plant_context, PARKED_PIVOT_W)

    def pendulum_events(self) -> list[ScenarioEvent]:
        """The scenario's pendulum release: aim the pivot at where the robot will be, and let go."""
        if self.evaluation.pendulum is None or self.scenario.pendulum is None:
            return []
        return [(self.scenario.pendulum.release_time, ScenarioRun.aim_and_release_pendulum)]

    def aim_and_release_pendulum(self) -> None:
        """Places the pivot so that the bob meets the trunk's centre of mass from its right at the scenario's hit
        time, swinging along the trunk's horizontal +y (PendulumModel.pivot_for_strike), and releases it.

        The trunk's pose at the hit is not predicted but simulated: a clone of this run's context is advanced to
        the hit time with the bob still parked far away, where it touches nothing, so the clone's closed loop is
        this run's until the bob arrives (Drake's simulation is deterministic). A prediction from the last
        second's mean velocity missed by up to 5 cm along the walk, behind the trunk: the robot's speed over the
        0.85 s swing is a few cm/s off its past mean, and the state log lags the release by up to a sample.
        """
        pendulum, scene, strike = self.evaluation.pendulum, self.evaluation.scene, self.scenario.pendulum
        lookahead_context = self.context.Clone()
        lookahead = Simulator(self.evaluation.diagram, lookahead_context)
        # The run is already initialized: its initialization events (the controllers' first updates) must not
        # run again on the clone.
        lookahead.Initialize(InitializeParams(suppress_initialization_events=True))
        lookahead.AdvanceTo(strike.hit_time)
        X_WB_hit = scene.plant.EvalBodyPoseInWorld(scene.plant.GetMyContextFromRoot(lookahead_context), scene.trunk)
        self.pivot_W, self.swing_yaw = pendulum.pivot_for_strike(X_WB_hit, scene.p_BoBcm_B, trunk_half_width(scene))
        pendulum.hold(scene.plant, self.plant_context, self.pivot_W, self.swing_yaw)
        pendulum.release(self.plant_context)

    @property
    def time(self) -> float:
        return self.context.get_time()

    def advance_to(self, time: float) -> None:
        """Simulates up to `time` (s); the first call initializes the Diagram (and starts a Meshcat recording)."""
        wall_start = time_module.perf_counter()
        if not self._initialized:
            if self.meshcat is not None:
                # Live updates only when someone watches at real time; a replay needs the recording alone.
                self.meshcat.StartRecording(
                    frames_per_second=REPLAY_FRAMES_PER_SECOND,
                    set_visualizations_while_recording=self.simulator.get_target_realtime_rate() > 0.0,
                )
            self.simulator.Initialize()
            self._initialized = True
        self.simulator.AdvanceTo(time)
        self.wall_time += time_module.perf_counter() - wall_start

    def finish(self) -> None:
        """Stops a Meshcat recording and publishes it (replay.html is meshcat.StaticHtml() after this).

        The replay's camera follows the robot, position and look-at target: Meshcat's orbit controls aim the
        camera at a target fixed in the viewer's world, and a recording cannot animate that target (animating
        the camera's frame alone moved the camera along the walk while it kept looking at the origin). So the
        recording moves the scene instead: the Drake geometry and the grid are shifted by minus the trunk's
        horizontal position at each frame, which keeps the trunk over the viewer's origin, where the camera
        looks from behind and to the right (REPLAY_CAMERA_OFFSET); the orbit controls keep working around it.
        """
        if self.meshcat is None:
            return
        log = self.log()
        self.meshcat.SetCameraPose(camera_in_world=REPLAY_CAMERA_OFFSET, target_in_world=REPLAY_CAMERA_TARGET)
        frame_times = np.arange(0.0, log.time[-1] + 1e-9, 1.0 / REPLAY_FRAMES_PER_SECOND)
        for frame_time in frame_times:
            k = min(int(np.searchsorted(log.time, frame_time)), len(log.time) - 1)
            p_xy = log.p_WB[k, :2]
            X_ViewerWorld = RigidTransform([-p_xy[0], -p_xy[1], 0.0])
            for path in REPLAY_FOLLOWED_PATHS:
                self.meshcat.SetTransform(path, X_ViewerWorld, time_in_recording=float(frame_time))
        self.meshcat.StopRecording()
        self.meshcat.PublishRecording()

    def log(self) -> SimulationLog:
        log = simulation_log(self.evaluation, self.context, self.wall_time)
        if self.evaluation.pendulum is not None:
            force = self.evaluation.loggers["pendulum_force"].FindLog(self.context)
            trunk_force = self.evaluation.loggers["pendulum_trunk_force"].FindLog(self.context)
            motion = self.evaluation.loggers["bob_motion"].FindLog(self.context)
            strike = self.scenario.pendulum
            log.pendulum = PendulumLog(
                config=self.evaluation.pendulum.config,
                time=force.sample_times(),
                force_on_robot_W=force.data().T,
                bob_motion=motion.data().T,
                pivot_W=self.pivot_W if self.pivot_W is not None else PARKED_PIVOT_W,
                release_time=strike.release_time if strike is not None else float("nan"),
                time_step=self.evaluation.scene.plant.time_step(),
                swing_yaw=self.swing_yaw,
                force_on_trunk_W=trunk_force.data().T,
            )
        return log


def simulation_log(evaluation: EvaluationSystems, context, wall_time: float) -> SimulationLog:
    """The SimulationLog of what `evaluation`'s loggers hold in the root `context`."""
    scene = evaluation.scene

    def logged(name: str) -> tuple[np.ndarray, np.ndarray]:
        log = evaluation.loggers[name].FindLog(context)
        return log.sample_times(), log.data().T

    times, states = logged("state")
    indexing = scene.indexing
    quaternion = states[:, indexing.quaternion]
    p_WB = states[:, indexing.position]
    v_WB_W = states[:, indexing.linear_velocity]
    ground_height, ground_normal_W = terrain_height_and_normal(scene.terrain, p_WB[:, :2])
    return SimulationLog(
        time=times,
        p_WB=p_WB,
        quaternion_WB=quaternion,
        v_WB_W=v_WB_W,
        v_WB_B=express_in_body(quaternion, v_WB_W),
        w_WB_B=express_in_body(quaternion, states[:, indexing.angular_velocity]),
        joint_positions=states[:, indexing.joint_positions],
        joint_velocities=states[:, indexing.joint_velocities],
        joint_torques=logged("joint_torque")[1],
        joint_targets=logged("joint_target")[1],
        force_W=logged("force_W")[1],
        command=logged("command")[1],
        foot_contact=logged("foot_contact")[1],
        ground_height=ground_height,
        ground_normal_W=ground_normal_W,
        wall_time=wall_time,
    )


ScenarioEvent = tuple[float, Callable[[ScenarioRun], None]]
"""(t s, action): the run advances to t, then calls action(run)."""


def run_scenario(
    evaluation: EvaluationDiagram,
    scenario: Scenario,
    realtime_rate: float = 0.0,
    meshcat: Meshcat | None = None,
    events: Sequence[ScenarioEvent] = (),
) -> SimulationLog:
    """Simulates `scenario` from its initial state, calling each event at its time, and returns the log."""
    run = ScenarioRun(evaluation, scenario, realtime_rate, meshcat)
    run.advance_to(0.0)
    for event_time, action in sorted([*events, *run.pendulum_events()], key=lambda event: event[0]):
        if event_time > scenario.duration:
            break
        run.advance_to(event_time)
        action(run)
    run.advance_to(scenario.duration)
    run.finish()
    return run.log()
