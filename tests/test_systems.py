"""Each LeafSystem alone, through a context with fixed inputs."""

import numpy as np
import pytest
import torch
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from paloco_drake.action import pd_torque
from paloco_drake.go1_state import Go1State
from paloco_drake.models.go1 import constants
from paloco_drake.observation import (
    GRAVITY_DIRECTION_W,
    HISTORY_LENGTH,
    OBSERVATION_SIZE,
    proprioceptive_observation,
)
from paloco_drake.rotations import express_in_body, express_in_world
from paloco_drake.scenarios import ForceWindow, RandomPushes
from paloco_drake.scene import add_go1_scene, encode_state
from paloco_drake.systems import (
    FootContactSensor,
    ForceDisturbance,
    HeadingHold,
    ObservationHistory,
    PdController,
    PrimitivePdController,
    ProprioceptiveObservation,
    TorchPolicy,
    VelocityCommandSource,
)


@pytest.fixture(scope="module")
def scene():
    return add_go1_scene(DiagramBuilder())


def make_state(scene, quaternion=(1.0, 0.0, 0.0, 0.0), joint_positions=None, joint_velocities=None, w_WB_W=None):
    state = Go1State(
        quaternion_WB=np.asarray(quaternion, dtype=float),
        p_WB=np.array([0.1, -0.2, 0.3]),
        w_WB_W=np.zeros(3) if w_WB_W is None else np.asarray(w_WB_W, dtype=float),
        v_WB_W=np.array([0.5, 0.0, 0.0]),
        joint_positions=constants.DEFAULT_JOINT_ANGLES.copy() if joint_positions is None else joint_positions,
        joint_velocities=np.zeros(12) if joint_velocities is None else joint_velocities,
    )
    return encode_state(state, scene.indexing)


def test_pd_controller_torque_by_hand_and_clamping(scene):
    pd = PdController(scene.indexing)
    context = pd.CreateDefaultContext()
    q = constants.DEFAULT_JOINT_ANGLES + 0.05
    v = np.linspace(-2.0, 2.0, 12)
    q_desired = constants.DEFAULT_JOINT_ANGLES.copy()
    q_desired[0] += 5.0  # far enough to saturate the FR hip
    q_desired[2] -= 5.0  # and the FR calf, the other way
    pd.get_plant_state_input_port().FixValue(context, make_state(scene, joint_positions=q, joint_velocities=v))
    pd.get_q_desired_input_port().FixValue(context, q_desired)
    torque = pd.get_joint_torque_output_port().Eval(context)
    expected = 20.0 * (q_desired - q) - 0.5 * v
    np.testing.assert_allclose(torque[3:], expected[3:])
    assert torque[0] == pytest.approx(23.7)
    assert torque[2] == pytest.approx(-35.55)
    assert torque[1] == pytest.approx(expected[1])


def test_the_primitive_pd_controller_is_the_pd_law(scene):
    pd = PrimitivePdController(scene.indexing)
    context = pd.CreateDefaultContext()
    rng = np.random.default_rng(4)
    for _ in range(5):
        q, v = constants.DEFAULT_JOINT_ANGLES + rng.normal(0.0, 0.5, 12), rng.normal(0.0, 5.0, 12)
        q_desired = constants.DEFAULT_JOINT_ANGLES + rng.normal(0.0, 1.0, 12)  # far enough to saturate some
        pd.get_plant_state_input_port().FixValue(context, make_state(scene, joint_positions=q, joint_velocities=v))
        pd.get_q_desired_input_port().FixValue(context, q_desired)
        expected = pd_torque(q_desired, q, v)
        np.testing.assert_allclose(pd.get_joint_torque_output_port().Eval(context), expected, rtol=0, atol=1e-12)
    assert np.any(np.abs(expected) == constants.TORQUE_LIMITS)


def test_velocity_command_schedule():
    source = VelocityCommandSource([(0.0, 0.0, 0.0, 0.0), (1.0, 1.0, 0.0, 0.5), (3.0, -0.5, 0.2, 0.0)])
    context = source.CreateDefaultContext()
    for time, expected in ((0.5, [0, 0, 0]), (1.0, [1.0, 0, 0.5]), (2.9, [1.0, 0, 0.5]), (10.0, [-0.5, 0.2, 0])):
        context.SetTime(time)
        np.testing.assert_allclose(source.get_command_output_port().Eval(context), expected)
    with pytest.raises(ValueError, match="non-decreasing"):
        VelocityCommandSource([(1.0, 0, 0, 0), (0.5, 0, 0, 0)])


@pytest.mark.parametrize(
    "yaw, expected_wz",
    [
        (0.0, 0.0),
        (0.4, -0.2),  # turned left: steer right at the gain, 0.5 (0 - 0.4)
        (-0.3, 0.15),
        (3.0, -1.0),  # 3 rad off: clipped to the command range
        (np.pi - 0.1, -1.0),
        (-np.pi + 0.1, 1.0),
    ],
)
def test_heading_hold_steers_the_yaw_rate_back_to_the_start_heading(scene, yaw, expected_wz):
    hold = HeadingHold(scene.indexing, gain=0.5, max_yaw_rate=1.0)
    context = hold.CreateDefaultContext()
    hold.get_command_input_port().FixValue(context, [0.8, -0.1, 0.7])  # its wz is replaced
    quaternion = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
    hold.get_plant_state_input_port().FixValue(context, make_state(scene, quaternion=quaternion))
    np.testing.assert_allclose(hold.get_command_output_port().Eval(context), [0.8, -0.1, expected_wz], atol=1e-12)


def test_heading_hold_wraps_the_error_the_short_way_round(scene):
    # Target 3.0 rad, yaw -3.0 rad: 0.28 rad apart across +-pi (turning right, through -pi), not 6 rad to the left
    # (which would clip to +1).
    hold = HeadingHold(scene.indexing, target_heading=3.0, gain=0.5)
    context = hold.CreateDefaultContext()
    hold.get_command_input_port().FixValue(context, [1.0, 0.0, 0.0])
    quaternion = [np.cos(-1.5), 0.0, 0.0, np.sin(-1.5)]
    hold.get_plant_state_input_port().FixValue(context, make_state(scene, quaternion=quaternion))
    wz = hold.get_command_output_port().Eval(context)[2]
    assert wz == pytest.approx(0.5 * (6.0 - 2.0 * np.pi), abs=1e-9)
    assert wz < 0.0


@pytest.mark.parametrize("keyword, value", [("gain", 0.0), ("gain", np.nan), ("max_yaw_rate", -1.0)])
def test_heading_hold_refuses_a_bad_gain_or_bound(scene, keyword, value):
    with pytest.raises(ValueError, match=keyword):
        HeadingHold(scene.indexing, **{keyword: value})


def test_force_disturbance_timing_and_frames(scene):
    windows = (
        ForceWindow.from_impulse(1.0, 0.1, (0.0, 10.0, 0.0), frame="body"),
        ForceWindow(2.0, 1.0, (5.0, 0.0, -3.0), frame="world"),
    )
    disturbance = ForceDisturbance(scene.trunk.index(), scene.p_BoBcm_B, scene.indexing, windows=windows)
    context = disturbance.CreateDefaultContext()
    yaw = np.pi / 2  # the trunk faces world +y, so its +y (left) is world -x
    quaternion = np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
    disturbance.get_plant_state_input_port().FixValue(context, make_state(scene, quaternion=quaternion))

    def forces_at(time):
        context.SetTime(time)
        return (
            disturbance.get_force_W_output_port().Eval(context),
            disturbance.get_force_B_output_port().Eval(context),
        )

    np.testing.assert_allclose(forces_at(0.99)[0], 0.0)
    force_W, force_B = forces_at(1.05)
    np.testing.assert_allclose(force_B, [0.0, 100.0, 0.0], atol=1e-9)  # 10 N s over 0.1 s
    np.testing.assert_allclose(force_W, [-100.0, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(forces_at(1.1)[0], 0.0, atol=1e-12)  # the window is half-open
    force_W, force_B = forces_at(2.5)
    np.testing.assert_allclose(force_W, [5.0, 0.0, -3.0], atol=1e-12)
    np.testing.assert_allclose(force_B, [0.0, -5.0, -3.0], atol=1e-12)
    np.testing.assert_allclose(forces_at(3.0)[0], 0.0)

    context.SetTime(1.05)
    (applied,) = disturbance.get_spatial_forces_output_port().Eval(context)
    assert applied.body_index == scene.trunk.index()
    np.testing.assert_allclose(applied.p_BoBq_B, scene.p_BoBcm_B)
    np.testing.assert_allclose(applied.F_Bq_W.translational(), [-100.0, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(applied.F_Bq_W.rotational(), 0.0)


def test_a_heading_frame_force_stays_horizontal_on_a_tilted_trunk(scene):
    window = ForceWindow(0.0, 1.0, (0.0, 50.0, 0.0), frame="heading")
    disturbance = ForceDisturbance(scene.trunk.index(), scene.p_BoBcm_B, scene.indexing, windows=(window,))
    context = disturbance.CreateDefaultContext()
    yaw, roll = np.pi / 2, 0.4  # facing world +y and rolled: the trunk's own +y axis points partly up or down
    q_yaw = np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
    q_roll = np.array([np.cos(roll / 2), np.sin(roll / 2), 0.0, 0.0])
    w1, v1, w2, v2 = q_yaw[0], q_yaw[1:], q_roll[0], q_roll[1:]
    quaternion = np.concatenate([[w1 * w2 - v1 @ v2], w1 * v2 + w2 * v1 + np.cross(v1, v2)])
    disturbance.get_plant_state_input_port().FixValue(context, make_state(scene, quaternion=quaternion))
    context.SetTime(0.5)
    np.testing.assert_allclose(disturbance.get_force_W_output_port().Eval(context), [-50.0, 0.0, 0.0], atol=1e-9)


def test_random_pushes_are_seeded_and_within_ranges():
    def pushes(seed):
        pushes = RandomPushes(seed=seed, interval=(1.0, 2.0), force=(20.0, 40.0), duration=0.2, start=0.5)
        return pushes.windows_until(30.0)

    first, again, other = pushes(3), pushes(3), pushes(4)
    assert first == again
    assert first != other
    assert first[0].start == 0.5
    gaps = np.diff([window.start for window in first]) - 0.2
    assert np.all((gaps >= 1.0) & (gaps <= 2.0))
    magnitudes = [np.linalg.norm(window.force) for window in first]
    assert np.all((np.array(magnitudes) >= 20.0) & (np.array(magnitudes) <= 40.0))
    assert all(window.force[2] == 0.0 for window in first)
    assert first[-1].start < 30.0 and first[-1].start + 0.2 + 2.0 >= 30.0  # drawn up to the end, no further


def test_proprioceptive_observation_system_layout(scene):
    system = ProprioceptiveObservation(scene.indexing)
    context = system.CreateDefaultContext()
    angle = 0.3
    quaternion = np.array([np.cos(angle / 2), np.sin(angle / 2), 0.0, 0.0])  # rolled about x
    w_WB_B = np.array([0.4, -0.8, 1.2])
    joint_positions = constants.DEFAULT_JOINT_ANGLES + np.linspace(-0.1, 0.1, 12)
    joint_velocities = np.linspace(-3.0, 3.0, 12)
    plant_state = make_state(
        scene, quaternion, joint_positions, joint_velocities, w_WB_W=express_in_world(quaternion, w_WB_B)
    )
    system.get_plant_state_input_port().FixValue(context, plant_state)
    system.get_command_input_port().FixValue(context, [0.5, -0.25, 1.0])
    system.get_last_action_input_port().FixValue(context, np.arange(12.0))
    o = system.get_observation_output_port().Eval(context)
    np.testing.assert_allclose(o[0:3], 0.25 * w_WB_B, atol=1e-12)
    np.testing.assert_allclose(o[3:6], [0.0, -np.sin(angle), -np.cos(angle)], atol=1e-12)
    np.testing.assert_allclose(o[6:9], [1.0, -0.5, 0.25])
    np.testing.assert_allclose(o[9:21], np.linspace(-0.1, 0.1, 12), atol=1e-12)
    np.testing.assert_allclose(o[21:33], 0.05 * joint_velocities)
    np.testing.assert_allclose(o[33:45], np.arange(12.0))


def test_the_observation_system_is_the_shared_observation_bit_for_bit(scene):
    """The system gives paloco_drake.observation's o_t exactly, on random states (unnormalized quaternions too)."""
    system = ProprioceptiveObservation(scene.indexing)
    context = system.CreateDefaultContext()
    rng = np.random.default_rng(3)
    for _ in range(200):
        # Unnormalized quaternions too: both normalize first.
        quaternion = rng.normal(size=4) * rng.uniform(0.5, 1.5)
        w_WB_W = rng.normal(size=3) * 3.0
        joint_positions = constants.DEFAULT_JOINT_ANGLES + rng.normal(size=12) * 0.3
        joint_velocities = rng.normal(size=12) * 5.0
        command, last_action = rng.uniform(-1.0, 1.0, size=3), rng.normal(size=12)
        system.get_plant_state_input_port().FixValue(
            context, make_state(scene, quaternion, joint_positions, joint_velocities, w_WB_W=w_WB_W)
        )
        system.get_command_input_port().FixValue(context, command)
        system.get_last_action_input_port().FixValue(context, last_action)
        w_WB_B, gravity_B = express_in_body(quaternion, np.stack([w_WB_W, GRAVITY_DIRECTION_W]))
        expected = proprioceptive_observation(
            w_WB_B=w_WB_B,
            quaternion_WB_wxyz=quaternion,
            projected_gravity_B=gravity_B,
            command=command,
            joint_positions=joint_positions,
            joint_velocities=joint_velocities,
            last_action=last_action,
        )
        np.testing.assert_array_equal(system.get_observation_output_port().Eval(context), expected)


def test_foot_contact_sensor_walks_the_contacts_once_for_both_ports():
    """Pressed into the ground, feet carry force; both ports read one evaluation of the contacts, and a new plant
    state gives a new one."""
    from paloco_drake.evaluation import initial_go1_state
    from paloco_drake.scenarios import make_scenario

    builder = DiagramBuilder()
    scene = add_go1_scene(builder)
    sensor = builder.AddSystem(FootContactSensor(scene.foot_geometry_ids))
    builder.Connect(scene.plant.get_contact_results_output_port(), sensor.get_contact_results_input_port())
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = scene.plant.GetMyMutableContextFromRoot(context)
    sensor_context = sensor.GetMyContextFromRoot(context)
    stand = encode_state(initial_go1_state(make_scenario("stand")), scene.indexing)
    stand[scene.indexing.position[2]] -= 0.005  # 5 mm into the ground: the rear feet push back
    scene.plant.SetPositionsAndVelocities(plant_context, scene.model_instance, stand)
    calls = []
    original = sensor._sum_foot_forces
    sensor._sum_foot_forces = lambda context: calls.append(None) or original(context)
    forces = sensor.get_foot_force_output_port().Eval(sensor_context)
    contact = sensor.get_foot_contact_output_port().Eval(sensor_context)
    assert len(calls) == 1
    assert np.count_nonzero(forces > 1.0) >= 2
    np.testing.assert_array_equal(contact, (forces > 1.0).astype(float))
    np.testing.assert_array_equal(sensor.foot_forces(sensor_context), forces)
    lifted = stand.copy()
    lifted[scene.indexing.position[2]] += 0.5  # in the air
    scene.plant.SetPositionsAndVelocities(plant_context, scene.model_instance, lifted)
    np.testing.assert_array_equal(sensor.get_foot_contact_output_port().Eval(sensor_context), 0.0)
    np.testing.assert_array_equal(sensor.get_foot_force_output_port().Eval(sensor_context), 0.0)
    assert len(calls) == 2


def test_observation_history_shift_and_initial_fill():
    history = ObservationHistory(period=0.02, offset=0.01)
    simulator = Simulator(history)
    context = simulator.get_mutable_context()
    port = history.get_observation_input_port()
    port.FixValue(context, np.full(OBSERVATION_SIZE, 7.0))
    simulator.Initialize()  # the initialization event fills every slot with the first observation
    stored = context.get_discrete_state(0).get_value().reshape(HISTORY_LENGTH, OBSERVATION_SIZE)
    np.testing.assert_array_equal(stored, 7.0)
    for k in range(1, 4):
        port.FixValue(context, np.full(OBSERVATION_SIZE, float(k)))
        simulator.AdvanceTo(0.02 * k)  # past the update at 0.02 k - 0.01
        stored = context.get_discrete_state(0).get_value().reshape(HISTORY_LENGTH, OBSERVATION_SIZE)
        np.testing.assert_array_equal(stored[-1], float(k))
        np.testing.assert_array_equal(stored[-2], float(k - 1) if k > 1 else 7.0)
        np.testing.assert_array_equal(stored[: HISTORY_LENGTH - k], 7.0)
    # The output already ends with the current input, ready for a policy event at the same instant.
    port.FixValue(context, np.full(OBSERVATION_SIZE, 9.0))
    output = history.get_history_output_port().Eval(context).reshape(HISTORY_LENGTH, OBSERVATION_SIZE)
    np.testing.assert_array_equal(output[-1], 9.0)
    np.testing.assert_array_equal(output[:-1], stored[1:])


class _CountingPolicy(torch.nn.Module):
    def __init__(self):
        super().__init__()
        self.calls = 0

    def forward(self, history):
        self.calls += 1
        assert history.shape == (1, HISTORY_LENGTH, OBSERVATION_SIZE)
        return torch.full((1, 12), float(self.calls))


def test_torch_policy_updates_at_50_hz_and_holds_its_output():
    module = _CountingPolicy()
    policy = TorchPolicy(module, period=0.02, offset=0.0175)
    simulator = Simulator(policy)
    context = simulator.get_mutable_context()
    policy.get_observation_history_input_port().FixValue(context, np.zeros(HISTORY_LENGTH * OBSERVATION_SIZE))
    assert not policy.HasDirectFeedthrough(0, 0)
    np.testing.assert_allclose(policy.get_joint_target_output_port().Eval(context), constants.DEFAULT_JOINT_ANGLES)
    simulator.Initialize()
    assert module.calls == 1
    simulator.AdvanceTo(1.0)
    assert module.calls == 1 + 50  # events at 0.0175, 0.0375, ..., 0.9975
    # Between events the outputs hold the last action and its joint targets.
    action = policy.get_action_output_port().Eval(context)
    np.testing.assert_array_equal(action, float(module.calls))
    expected_targets = constants.DEFAULT_JOINT_ANGLES + np.tile([0.125, 0.25, 0.25], 4) * module.calls
    np.testing.assert_allclose(policy.get_joint_target_output_port().Eval(context), expected_targets)
    simulator.AdvanceTo(1.017)
    assert module.calls == 51
    simulator.AdvanceTo(1.0176)
    assert module.calls == 52


def test_torch_policy_rejects_a_bad_action():
    class Broken(torch.nn.Module):
        def forward(self, history):
            return torch.full((1, 12), float("nan"))

    policy = TorchPolicy(Broken())
    simulator = Simulator(policy)
    policy.get_observation_history_input_port().FixValue(
        simulator.get_mutable_context(), np.zeros(HISTORY_LENGTH * OBSERVATION_SIZE)
    )
    with pytest.raises(RuntimeError, match="finite"):
        simulator.Initialize()


def test_scene_rejects_unknown_contact_approximation():
    from paloco_drake.scene import PlantConfig

    with pytest.raises(ValueError, match="discrete_contact_approximation"):
        add_go1_scene(DiagramBuilder(), PlantConfig(discrete_contact_approximation="magic"))
    assert isinstance(add_go1_scene(DiagramBuilder()).plant, MultibodyPlant)
