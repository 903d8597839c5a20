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

import time
from dataclasses import dataclass

import numpy as np
import torch
from pydrake.geometry import Meshcat, MeshcatVisualizer
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, VectorLogSink

from paloco_drake.go1_state import Go1State
from paloco_drake.models.go1 import constants
from paloco_drake.rotations import express_in_body, rotation_matrix_from_quaternion
from paloco_drake.scenarios import Scenario
from paloco_drake.scene import (
    Go1Scene,
    PlantConfig,
    add_go1_scene,
    encode_state,
    loaded_standing_pose,
    standing_trunk_height,
)
from paloco_drake.systems import (
    FootContactSensor,
    ForceDisturbance,
    ObservationHistory,
    PdController,
    ProprioceptiveObservation,
    TorchPolicy,
    VelocityCommandSource,
)


@dataclass
class EvaluationDiagram:
    diagram: Diagram
    scene: Go1Scene
    pd_controller: PdController
    command_source: VelocityCommandSource
    disturbance: ForceDisturbance
    observation: ProprioceptiveObservation
    history: ObservationHistory
    policy: TorchPolicy
    foot_contacts: FootContactSensor
    loggers: dict[str, VectorLogSink]


def policy_event_offset(plant_time_step: float, policy_period: float = constants.POLICY_TIME_STEP) -> float:
    """Offset of the 50 Hz events: half a plant step before each policy instant (module docstring)."""
    return policy_period - 0.5 * plant_time_step


def build_evaluation_diagram(
    scenario: Scenario,
    policy_module: torch.nn.Module,
    plant_config: PlantConfig | None = None,
    meshcat: Meshcat | None = None,
    log_period: float | None = None,
    policy_offset: float | None = None,
) -> EvaluationDiagram:
    """Wires the Go1 scene and the evaluation systems for `scenario`, with loggers on the signals of interest.

    `policy_offset` (s) overrides the offset of the 50 Hz events (default: policy_event_offset),
    e.g. 0.0 to study the one-plant-step latency that training does not have.
    """
    plant_config = plant_config if plant_config is not None else PlantConfig()
    builder = DiagramBuilder()
    scene = add_go1_scene(builder, plant_config, scenario.terrain)
    plant = scene.plant
    offset = policy_offset if policy_offset is not None else policy_event_offset(plant_config.time_step)

    pd = builder.AddSystem(PdController(scene.indexing))
    command = builder.AddSystem(VelocityCommandSource(scenario.command_schedule))
    disturbance = builder.AddSystem(
        ForceDisturbance(
            scene.trunk.index(),
            scene.p_BoBcm_B,
            scene.indexing,
            windows=scenario.force_windows,
            random_pushes=scenario.random_pushes,
        )
    )
    observation = builder.AddSystem(ProprioceptiveObservation(scene.indexing))
    history = builder.AddSystem(ObservationHistory(offset=offset))
    policy = builder.AddSystem(TorchPolicy(policy_module, offset=offset))
    foot_contacts = builder.AddSystem(FootContactSensor(scene.foot_geometry_ids))

    state_port = plant.get_state_output_port(scene.model_instance)
    builder.Connect(state_port, pd.get_plant_state_input_port())
    builder.Connect(policy.get_joint_target_output_port(), pd.get_q_desired_input_port())
    builder.Connect(pd.get_joint_torque_output_port(), plant.get_actuation_input_port(scene.model_instance))
    builder.Connect(state_port, disturbance.get_plant_state_input_port())
    builder.Connect(disturbance.get_spatial_forces_output_port(), plant.get_applied_spatial_force_input_port())
    builder.Connect(state_port, observation.get_plant_state_input_port())
    builder.Connect(command.get_command_output_port(), observation.get_command_input_port())
    builder.Connect(policy.get_action_output_port(), observation.get_last_action_input_port())
    builder.Connect(observation.get_observation_output_port(), history.get_observation_input_port())
    builder.Connect(history.get_history_output_port(), policy.get_observation_history_input_port())
    builder.Connect(plant.get_contact_results_output_port(), foot_contacts.get_contact_results_input_port())

    period = log_period if log_period is not None else plant_config.time_step
    loggers = {
        "state": LogVectorOutput(state_port, builder, period),
        "joint_torque": LogVectorOutput(pd.get_joint_torque_output_port(), builder, period),
        "force_W": LogVectorOutput(disturbance.get_force_W_output_port(), builder, period),
        "command": LogVectorOutput(command.get_command_output_port(), builder, period),
        "foot_contact": LogVectorOutput(foot_contacts.get_foot_contact_output_port(), builder, period),
        "joint_target": LogVectorOutput(policy.get_joint_target_output_port(), builder, period),
    }
    for name, logger in loggers.items():
        logger.set_name(f"log_{name}")
    if meshcat is not None:
        MeshcatVisualizer.AddToBuilder(builder, scene.scene_graph, meshcat)

    diagram = builder.Build()
    diagram.set_name("go1_evaluation")
    return EvaluationDiagram(
        diagram, scene, pd, command, disturbance, observation, history, policy, foot_contacts, loggers
    )


def initial_go1_state(scenario: Scenario) -> Go1State:
    """The Go1 at rest with a level trunk, standing on the ground unless the scenario says otherwise."""
    if scenario.initial_joint_positions is None:
        joint_positions = loaded_standing_pose()
    else:
        joint_positions = np.asarray(scenario.initial_joint_positions, dtype=float)
    height = scenario.initial_trunk_height
    if height is None:
        height = standing_trunk_height(joint_positions, clearance=0.001)
    return Go1State(
        quaternion_WB=np.array([1.0, 0.0, 0.0, 0.0]),
        p_WB=np.array([0.0, 0.0, height]),
        w_WB_W=np.zeros(3),
        v_WB_W=np.zeros(3),
        joint_positions=joint_positions,
        joint_velocities=np.zeros(constants.NUM_JOINTS),
    )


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
    joint_targets: np.ndarray
    force_W: np.ndarray
    command: np.ndarray
    foot_contact: np.ndarray
    wall_time: float
    """s of wall clock spent in the simulator."""

    @property
    def real_time_factor(self) -> float:
        return float(self.time[-1] - self.time[0]) / self.wall_time if self.wall_time > 0 else float("inf")

    @property
    def trunk_height(self) -> np.ndarray:
        return self.p_WB[:, 2]

    @property
    def fell(self) -> bool:
        """True if the trunk ever tilted past 60 degrees or dropped below 0.12 m."""
        R = rotation_matrix_from_quaternion(self.quaternion_WB)
        return bool(np.any(R[:, 2, 2] < 0.5) or np.any(self.p_WB[:, 2] < 0.12))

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


def run_scenario(
    evaluation: EvaluationDiagram,
    scenario: Scenario,
    realtime_rate: float = 0.0,
    meshcat: Meshcat | None = None,
) -> SimulationLog:
    """Simulates `scenario` from its initial state and returns the log."""
    diagram, scene = evaluation.diagram, evaluation.scene
    context = diagram.CreateDefaultContext()
    plant_context = scene.plant.GetMyMutableContextFromRoot(context)
    x0 = encode_state(initial_go1_state(scenario), scene.indexing)
    scene.plant.SetPositionsAndVelocities(plant_context, scene.model_instance, x0)

    simulator = Simulator(diagram, context)
    simulator.set_target_realtime_rate(realtime_rate)
    if meshcat is not None:
        meshcat.StartRecording()
    wall_start = time.perf_counter()
    simulator.Initialize()
    simulator.AdvanceTo(scenario.duration)
    wall_time = time.perf_counter() - wall_start
    if meshcat is not None:
        meshcat.StopRecording()
        meshcat.PublishRecording()

    def logged(name: str) -> tuple[np.ndarray, np.ndarray]:
        log = evaluation.loggers[name].FindLog(context)
        return log.sample_times(), log.data().T

    times, states = logged("state")
    indexing = scene.indexing
    quaternion = states[:, indexing.quaternion]
    v_WB_W = states[:, indexing.linear_velocity]
    return SimulationLog(
        time=times,
        p_WB=states[:, indexing.position],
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
        wall_time=wall_time,
    )
