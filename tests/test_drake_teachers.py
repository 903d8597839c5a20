"""Teachers in Drake: F_t, T_t, S_t from the plant match the MuJoCo env's; the teacher chain equals the torch module.

Tolerances: F_t to float32 round-off (the env hands it out as float32); T_t to 1e-6 m where the terrain is
linear between height-map samples (a slope), within one step height for the samples within one map cell
(0.1 m) of a stair edge, which the env's bilinear height map smears; S_t's contact forces, which two contact
models compute for one standing robot, within the bounds measured when they were set.
"""

import dataclasses

import numpy as np
import pytest
import torch
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, PassThrough

from paloco_drake import privileged
from paloco_drake.action import joint_targets_from_action
from paloco_drake.controller import add_teacher_controller, privileged_sizes
from paloco_drake.evaluation import build_evaluation_diagram, initial_go1_state
from paloco_drake.go1_state import Go1State
from paloco_drake.models.go1 import constants
from paloco_drake.observation import OBSERVATION_SIZE
from paloco_drake.policies import load_policy, read_policy_payload
from paloco_drake.policy.teacher import TeacherPolicy
from paloco_drake.scenarios import make_scenario
from paloco_drake.scene import (
    PlantConfig,
    SceneTerrain,
    add_go1_scene,
    encode_state,
    stairs,
    terrain_height_and_normal,
)
from paloco_drake.systems import PdController
from paloco_drake.systems.privileged_observation import ForceHistory, PrivilegedState, TerrainScan
from training.env.config import load_env_config
from training.env.go1_env import Go1MujocoEnv
from training.env.terrain import TerrainMap, sample_heights
from training.evaluation.protocols import evaluation_env_config

TEACHERS = ("paloco_teacher", "sefa_teacher", "robust_teacher")
RNG = np.random.default_rng(21)


def drake_state(quantities, world: int = 0) -> Go1State:
    R_WB = quantities.R_WB[world]
    return Go1State(
        quaternion_WB=quantities.quaternion_WB[world],
        p_WB=quantities.p_WB[world],
        w_WB_W=R_WB @ quantities.w_WB_B[world],
        v_WB_W=R_WB @ quantities.v_WB_B[world],
        joint_positions=quantities.joint_positions[world],
        joint_velocities=quantities.joint_velocities[world],
    )


@pytest.fixture()
def mujoco_env():
    base = load_env_config("smoke", {"num_envs": 1, "noise": {"noise_level": 0.0}})
    config = evaluation_env_config(base, 1, 5.0, (0.0, 0.0, 0.0), seed=3, force_window=(0.0, 5.0))
    env = Go1MujocoEnv(config, observation_groups=("policy", "force", "terrain", "state"))
    yield env
    env.close()


def test_the_force_history_is_the_mujoco_envs(mujoco_env):
    env = mujoco_env
    scene = add_go1_scene(DiagramBuilder())
    system = ForceHistory(scene.indexing, offset=0.01)
    context = system.CreateDefaultContext()
    simulator = Simulator(system, context)
    # Turned by 1.2 rad about z, so that the trunk frame is far from the world frame (a frame mix-up shows).
    start = drake_state(env.robot_quantities())
    yaw = 1.2
    env.set_world_state(
        0,
        Go1State(
            np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]),
            start.p_WB,
            np.zeros(3),
            np.zeros(3),
            start.joint_positions,
            np.zeros(12),
        ),
    )
    force_W = np.array([30.0, -45.0, 8.0])
    env.episode_forces_W[0] = force_W
    for step in range(14):
        observations, _, dones, _ = env.step(torch.zeros(1, 12))
        assert not dones[0]
        mujoco_F = observations["force"][0].numpy()
        state = drake_state(env.robot_quantities())
        system.get_force_W_input_port().FixValue(context, env.applied_force_W[0])
        system.get_plant_state_input_port().FixValue(context, encode_state(state, scene.indexing))
        drake_F = system.get_force_observation_output_port().Eval(context)
        np.testing.assert_allclose(drake_F, mujoco_F, rtol=0, atol=1e-5, err_msg=f"step {step}")
        simulator.AdvanceTo(0.02 * (step + 1))  # the periodic event stores this step's entry
    assert np.abs(mujoco_F).max() > 1.0  # the force really is in the history


def height_map(terrain: SceneTerrain, size: float = 12.0, resolution: float = 0.1) -> TerrainMap:
    """The training env's height-map form of a Drake terrain: its heights sampled on the env's grid."""
    n = int(round(size / resolution)) + 1
    x, y = np.meshgrid(np.arange(n) * resolution, np.arange(n) * resolution, indexing="xy")
    heights = terrain_height_and_normal(terrain, np.stack([x, y], axis=-1))[0]
    return TerrainMap(heights=heights, resolution=resolution, tile_centers_W=np.zeros((1, 1, 2)), column_types=())


@pytest.mark.parametrize("kind", ["slope", "stairs"])
def test_the_terrain_scan_is_the_training_height_map_sampling(kind):
    if kind == "slope":
        terrain = SceneTerrain(ground_pitch=0.2)
    else:
        terrain = SceneTerrain(boxes=stairs(0.07, 0.31, 8, start_x=4.0, width=6.0))
    scene = add_go1_scene(DiagramBuilder(), terrain=terrain)
    system = TerrainScan(scene.indexing, terrain)
    context = system.CreateDefaultContext()
    terrain_map = height_map(terrain)
    # On the stairs the scans (0.94 m around the trunk) stay within the flight of steps, clear of its ends.
    for p_xy, yaw in (((5.2, 1.5), 0.0), ((5.3, 1.2), 0.4), ((5.25, 1.8), -2.0)):
        yaw_quaternion = np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
        state = Go1State(
            yaw_quaternion,
            np.array([*p_xy, 0.9]),
            np.zeros(3),
            np.zeros(3),
            constants.DEFAULT_JOINT_ANGLES,
            np.zeros(12),
        )
        system.get_plant_state_input_port().FixValue(context, encode_state(state, scene.indexing))
        drake_T = system.get_terrain_observation_output_port().Eval(context)
        points = privileged.terrain_sample_points_W(np.array(p_xy), yaw)
        training_T = privileged.terrain_observation(0.9, sample_heights(terrain_map, points))
        if kind == "slope":
            np.testing.assert_allclose(drake_T, training_T, rtol=0, atol=1e-6 * privileged.TERRAIN_SCALE)
        else:
            # Away from the edges the two agree exactly; a sample within one map cell of an edge is smeared.
            distance_to_edge = np.abs(((points[:, 0] - 4.0) / 0.31) - np.round((points[:, 0] - 4.0) / 0.31)) * 0.31
            away = distance_to_edge > 0.1 + 1e-9
            np.testing.assert_allclose(drake_T[away], training_T[away], rtol=0, atol=1e-9)
            assert np.abs(drake_T - training_T).max() <= 0.07 * privileged.TERRAIN_SCALE + 1e-9
            assert away.sum() > 40 and np.ptp(drake_T) > 1.0  # the scan really crosses steps


def standing_drake_state_observation(duration: float) -> tuple[np.ndarray, Go1State]:
    builder = DiagramBuilder()
    # S_t's foot forces are the last step's, as the env's sensors: sampled contact results.
    scene = add_go1_scene(builder, PlantConfig(sampled_output_ports=True))
    plant = scene.plant
    pd = builder.AddNamedSystem("pd", PdController(scene.indexing))
    target = builder.AddNamedSystem("target", ConstantVectorSource(constants.DEFAULT_JOINT_ANGLES))
    sensor = builder.AddNamedSystem(
        "privileged_state",
        PrivilegedState(
            scene.indexing, scene.go1.foot_geometry_ids, scene.go1.thigh_geometry_ids, scene.go1.calf_geometry_ids, 1.0
        ),
    )
    state_port = scene.get_go1_state_output_port()
    builder.Connect(target.get_output_port(), pd.get_q_desired_input_port())
    builder.Connect(state_port, pd.get_plant_state_input_port())
    builder.Connect(pd.get_joint_torque_output_port(), plant.get_actuation_input_port(scene.model_instance))
    builder.Connect(state_port, sensor.get_plant_state_input_port())
    builder.Connect(plant.get_contact_results_output_port(), sensor.get_contact_results_input_port())
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    initial = encode_state(initial_go1_state(make_scenario("stand")), scene.indexing)
    plant.SetPositionsAndVelocities(plant_context, scene.model_instance, initial)
    Simulator(diagram, context).AdvanceTo(duration)
    S = sensor.get_state_observation_output_port().Eval(sensor.GetMyContextFromRoot(context))
    return S, initial


def test_the_privileged_state_of_a_standing_robot_is_the_mujoco_envs(mujoco_env):
    env = mujoco_env
    drake_S, _ = standing_drake_state_observation(3.0)
    for _ in range(150):  # 3 s of standing: the env spawns the robot above the ground, it settles
        observations, _, _, _ = env.step(torch.zeros(1, 12))
    mujoco_S = observations["state"][0].numpy().astype(float)
    slices = privileged.STATE_SLICES
    scales = privileged.STATE_SCALES
    # At rest in both.
    np.testing.assert_allclose(drake_S[slices["base_lin_vel"]], 0.0, atol=0.02 * 2.0)
    np.testing.assert_allclose(mujoco_S[slices["base_lin_vel"]], 0.0, atol=0.02 * 2.0)
    # The model's terms: Drake's nominal Go1 on friction 1.0; the env's world has its own draws.
    assert drake_S[slices["added_mass"]][0] == 0.0 and drake_S[slices["friction"]][0] == 1.0
    np.testing.assert_allclose(drake_S[slices["com_displacement"]], 0.0)
    # Foot forces on the feet (trunk frame): both carry the robot's weight, split over the four feet alike.
    drake_feet = (drake_S[slices["foot_contact_forces"]] / scales[slices["foot_contact_forces"]]).reshape(4, 3)
    mujoco_feet = (mujoco_S[slices["foot_contact_forces"]] / scales[slices["foot_contact_forces"]]).reshape(4, 3)
    weight = 12.74 * 9.81
    added_mass = mujoco_S[slices["added_mass"]][0] / scales[slices["added_mass"]][0]
    assert drake_feet[:, 2].sum() == pytest.approx(weight, rel=0.02)
    assert mujoco_feet[:, 2].sum() == pytest.approx(weight + added_mass * 9.81, rel=0.05)
    # Measured on 2026-12-16: per-foot vertical forces within 2.2 N of each other, horizontal within 2.4 N
    # (the env's world has -0.53 kg added and friction 0.79; Drake's is the nominal Go1 on friction 1.0).
    np.testing.assert_allclose(drake_feet[:, 2], mujoco_feet[:, 2], atol=5.0)
    np.testing.assert_allclose(drake_feet[:, :2], mujoco_feet[:, :2], atol=4.0)
    # No thigh or calf touches the ground in either.
    np.testing.assert_array_equal(drake_S[slices["thigh_calf_contacts"]], 0.0)
    np.testing.assert_array_equal(mujoco_S[slices["thigh_calf_contacts"]], 0.0)


@pytest.mark.parametrize("clipped", [False, True], ids=["file_clip", "clip_at_the_median_action"])
@pytest.mark.parametrize("name", TEACHERS)
def test_the_teacher_chain_equals_the_torch_module(name, clipped):
    teacher = load_policy(name)
    PRIVILEGED_SIZES = privileged_sizes(teacher)
    values = {
        group: RNG.normal(size=size) for group, size in {"observation": OBSERVATION_SIZE, **PRIVILEGED_SIZES}.items()
    }
    tensors = {group: torch.as_tensor(value, dtype=torch.float32)[None] for group, value in values.items()}
    if clipped:
        # Half of the actions beyond the clip: the Drake chain must clip them as the module (and the env) does.
        with torch.inference_mode():
            unclipped = teacher(tensors["observation"], tensors["force"], tensors["terrain"], tensors["state"])
        teacher.action_clip = float(unclipped.abs().median())
    builder = DiagramBuilder()
    sources = {}
    for group, size in {"observation": OBSERVATION_SIZE, **PRIVILEGED_SIZES}.items():
        sources[group] = builder.AddNamedSystem(group, PassThrough(size))
        builder.ExportInput(sources[group].get_input_port(), group)
    controller = add_teacher_controller(
        builder,
        teacher,
        sources["observation"].get_output_port(),
        {group: sources[group].get_output_port() for group in PRIVILEGED_SIZES},
        offset=0.015,
    )
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    for k, group in enumerate(("observation", *PRIVILEGED_SIZES)):
        diagram.get_input_port(k).FixValue(context, values[group])
    latent = controller.get_latent_output_port().Eval(controller.latent_mux.GetMyContextFromRoot(context))
    Simulator(diagram, context).Initialize()
    mixer_context = controller.mixer.GetMyContextFromRoot(context)
    action = controller.get_action_output_port().Eval(mixer_context)
    q_target = controller.get_joint_target_output_port().Eval(mixer_context)
    with torch.inference_mode():
        expected_latent = teacher.latent(tensors["force"], tensors["terrain"], tensors["state"])[0].double().numpy()
        expected = teacher(tensors["observation"], tensors["force"], tensors["terrain"], tensors["state"])
    expected = expected[0].double().numpy()
    np.testing.assert_allclose(latent, expected_latent, rtol=0, atol=1e-5)
    np.testing.assert_allclose(action, expected, rtol=0, atol=1e-5)
    np.testing.assert_allclose(q_target, joint_targets_from_action(expected), rtol=0, atol=1e-5)
    assert np.abs(expected).max() > 0.1
    if clipped:
        assert np.sum(np.abs(action) == teacher.action_clip) >= 6
    expected_groups = {"paloco_teacher": 3, "sefa_teacher": 1, "robust_teacher": 2}[name]
    assert len(controller.privileged_encoders) == expected_groups


def test_the_evaluation_plant_samples_its_output_ports_for_a_teacher_only():
    """Live output ports for a student (faster); a teacher's S_t needs the last step's contact forces (sampled)."""
    scenario = make_scenario("stand", duration=0.1)
    assert not add_go1_scene(DiagramBuilder(), PlantConfig()).plant.has_sampled_output_ports()  # the default: live
    assert not build_evaluation_diagram(scenario, load_policy("paloco")).scene.plant.has_sampled_output_ports()
    assert build_evaluation_diagram(scenario, load_policy("paloco_teacher")).scene.plant.has_sampled_output_ports()
    # A plant config the caller gives is taken as it is: the default's live ports are refused for a teacher, in a
    # message that says what to set, and so is a composed scene (README, "Composing a scene") on them.
    tells_what_to_set = r"build its plant with PlantConfig\(sampled_output_ports=True\)"
    with pytest.raises(ValueError, match=tells_what_to_set):
        build_evaluation_diagram(scenario, load_policy("paloco_teacher"), plant_config=PlantConfig())
    for sampled_output_ports in (False, True):
        builder = DiagramBuilder()
        scene = add_go1_scene(builder, PlantConfig(sampled_output_ports=sampled_output_ports))
        if sampled_output_ports:
            evaluation = build_evaluation_diagram(scenario, load_policy("paloco_teacher"), builder=builder, scene=scene)
            assert set(evaluation.privileged) == {"force", "terrain", "state"}
        else:
            with pytest.raises(ValueError, match=tells_what_to_set):
                build_evaluation_diagram(scenario, load_policy("paloco_teacher"), builder=builder, scene=scene)


def _teacher_of_a_t() -> TeacherPolicy:
    """The shipped PA-LOCO teacher reading S_t with A_t: widened with zero weights on A_t, as a fine-tune starts,
    where it reads S_t alone (generation 1), as it is where it reads A_t already."""
    from training.modules.teacher import with_state_input

    shipped = load_policy("paloco_teacher")
    kwargs = dict(read_policy_payload("paloco_teacher")["kwargs"])
    kwargs["encoder_sizes"] = {**kwargs["encoder_sizes"], "state_input": privileged.STATE_WITH_ACTUATORS_SIZE}
    teacher = TeacherPolicy(**kwargs)
    teacher.encoder.load_state_dict(
        with_state_input(shipped.encoder.state_dict(), "paloco", privileged.STATE_WITH_ACTUATORS_SIZE)
    )
    teacher.actor.load_state_dict(shipped.actor.state_dict())
    return teacher.eval()


def test_a_teacher_of_a_t_reads_the_scenarios_joints_in_drake_as_the_mujoco_env_gives_them():
    from training.evaluation.protocols import with_actuators, with_joint_losses

    teacher = _teacher_of_a_t()
    scenario = dataclasses.replace(make_scenario("stand", duration=0.2), joint_damping=2.0)
    evaluation = build_evaluation_diagram(scenario, teacher)
    state_system = evaluation.privileged["state"]
    port = state_system.get_state_observation_output_port()
    assert port.size() == privileged.STATE_WITH_ACTUATORS_SIZE
    context = evaluation.diagram.CreateDefaultContext()
    drake_a_t = port.Eval(state_system.GetMyContextFromRoot(context))[privileged.STATE_OBSERVATION_SIZE :]
    # The MuJoCo env with the same joints: damping 2 on every thigh and calf, no friction, the model's motors.
    base = load_env_config("smoke", {"num_envs": 1, "domain_randomization": {"actuators": {"observed": True}}})
    config = with_joint_losses(with_actuators(base, "nominal"), 2.0, 0.0)
    env = Go1MujocoEnv(config, observation_groups=("policy", "state"))
    mujoco_a_t = env.get_observations()["state"][0, privileged.STATE_OBSERVATION_SIZE :].double().numpy()
    env.close()
    np.testing.assert_allclose(drake_a_t, mujoco_a_t, rtol=0, atol=1e-7)
    assert drake_a_t[privileged.ACTUATOR_SLICES["joint_damping"]].tolist() == [1.0] * 4  # 2 N m s/rad scaled
    # A teacher of S_t alone gets S_t alone (its weights do not matter here, only its input's size).
    kwargs = dict(read_policy_payload("paloco_teacher")["kwargs"])
    kwargs["encoder_sizes"] = {**kwargs["encoder_sizes"], "state_input": privileged.STATE_OBSERVATION_SIZE}
    plain = build_evaluation_diagram(scenario, TeacherPolicy(**kwargs).eval()).privileged["state"]
    assert plain.get_state_observation_output_port().size() == privileged.STATE_OBSERVATION_SIZE
    with pytest.raises(ValueError, match="must have 12 values"):
        PrivilegedState(evaluation.scene.indexing, (), (), (), friction=1.0, actuator_observation=np.zeros(3))
