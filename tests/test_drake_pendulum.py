"""The physical pendulum: a free swing against the physics, and a strike on the walking Go1."""

import numpy as np
import pytest
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from paloco_drake.evaluation import build_evaluation_diagram, run_scenario
from paloco_drake.pendulum import GRAVITY, PENDULUM_MASSES, BodyMotion, PendulumConfig, add_pendulum, bob_energy
from paloco_drake.rotations import rotation_matrix_from_quaternion, yaw_from_quaternion
from paloco_drake.scenarios import PendulumStrike, make_scenario
from paloco_drake.scene import PlantConfig, add_plant, add_terrain

GO1_MASS = 12.74
"""kg; the Go1's total mass (free-body bounds on the impulse)."""


def pendulum_alone(config: PendulumConfig, with_terrain: bool):
    """A plant with the pendulum alone (and the flat ground, with_terrain), the bob's motion logged at every step:
    (plant, pendulum, diagram, context, plant_context, logger)."""
    builder = DiagramBuilder()
    plant, scene_graph = add_plant(builder, PlantConfig())
    terrain = add_terrain(plant) if with_terrain else None
    pendulum = add_pendulum(plant, scene_graph, config, None, terrain)
    plant.Finalize()
    motion = builder.AddSystem(BodyMotion(pendulum.bob))
    builder.Connect(plant.get_body_poses_output_port(), motion.get_body_poses_input_port())
    builder.Connect(plant.get_body_spatial_velocities_output_port(), motion.get_body_spatial_velocities_input_port())
    logger = LogVectorOutput(motion.get_motion_output_port(), builder, plant.time_step())
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    return plant, pendulum, diagram, context, plant.GetMyMutableContextFromRoot(context), logger


def free_swing(config: PendulumConfig, duration: float):
    plant, pendulum, diagram, context, plant_context, logger = pendulum_alone(config, with_terrain=True)
    pivot_W = np.array([0.0, 0.0, 3.0])
    pendulum.hold(plant, plant_context, pivot_W)
    simulator = Simulator(diagram, context)
    simulator.AdvanceTo(0.2)
    held = logger.FindLog(context).data().T.copy()
    pendulum.release(plant_context)
    simulator.AdvanceTo(0.2 + duration)
    log = logger.FindLog(context)
    released = log.sample_times() >= 0.2
    return held, log.sample_times()[released] - 0.2, log.data().T[released], pivot_W


@pytest.mark.parametrize("mass", PENDULUM_MASSES)
def test_a_free_swing_reaches_the_bottom_at_the_speed_and_time_of_the_physics(mass):
    config = PendulumConfig(bob_mass=mass)
    assert config.bottom_speed == pytest.approx(3.60, abs=0.005)  # sqrt(2 g (L - sqrt(L^2 - 1.75^2)))
    held, time, motion, pivot_W = free_swing(config, duration=config.quarter_period + 0.1)
    # Held: at rest, 1.75 m to the -y side of the pivot, the rod taut.
    np.testing.assert_allclose(
        held[:, :3], [[0.0, -1.75, 3.0 - config.rod_length + config.drop_height]] * len(held), atol=1e-9
    )
    np.testing.assert_allclose(held[:, 3:], 0.0, atol=1e-12)
    speed = np.linalg.norm(motion[:, 3:6], axis=1)
    bottom = int(np.argmax(speed))
    assert speed[bottom] == pytest.approx(config.bottom_speed, rel=0.005)
    assert time[bottom] == pytest.approx(config.quarter_period, abs=0.01)  # the exact large-amplitude period
    # Within one plant step of travel (3.6 m/s x 5 ms) of the lowest point.
    np.testing.assert_allclose(motion[bottom, :3], [0.0, 0.0, 3.0 - config.rod_length], atol=0.02)
    energy = bob_energy(config, motion[: bottom + 1], pivot_W[2])
    assert energy[0] == pytest.approx(mass * GRAVITY * config.drop_height, rel=1e-6)
    assert np.abs(energy / energy[0] - 1.0).max() < 0.01  # energy up to the bottom within 1 %


def swing_from_motion(v_WBcm: np.ndarray, w_WB: np.ndarray, duration: float):
    """The bob set going at the bottom of its swing at v_WBcm (m/s, world) and the angular velocity nearest w_WB
    (rad/s, world) that its pivot allows, then left to swing freely: (motion samples, pivot_W)."""
    plant, pendulum, diagram, context, plant_context, logger = pendulum_alone(PendulumConfig(), with_terrain=False)
    pivot_W = np.array([0.0, 0.0, 3.0])
    pendulum.hold(plant, plant_context, pivot_W)
    pendulum.release(plant_context)
    plant.SetPositions(plant_context, np.zeros(plant.num_positions()))  # the rod hangs straight down
    jacobian = plant.CalcJacobianSpatialVelocity(
        plant_context,
        JacobianWrtVariable.kV,
        pendulum.bob.body_frame(),
        np.zeros(3),
        plant.world_frame(),
        plant.world_frame(),
    )
    # The bob's translational velocity exactly (the rows weighted up), the spin as near as the joint allows.
    weights = np.array([1.0, 1.0, 1.0, 1e3, 1e3, 1e3])[:, None]
    velocities, *_ = np.linalg.lstsq(weights * jacobian, weights[:, 0] * np.concatenate([w_WB, v_WBcm]), rcond=None)
    plant.SetVelocities(plant_context, velocities)
    Simulator(diagram, context).AdvanceTo(duration)
    return logger.FindLog(context).data().T, pivot_W


def test_a_bob_struck_into_a_spin_keeps_its_swing_energy():
    """What a frictional strike leaves: the bob at the bottom, swinging along and across the walk, spun at
    30 rad/s about its rod. A pivot that lets it spin (a ball joint) fed that spin into the swing under Drake's
    discrete step until the rod looped over the pivot; the pendulum's pivot must not."""
    config = PendulumConfig()
    motion, pivot_W = swing_from_motion(np.array([0.4, 1.0, 0.0]), np.array([0.0, 0.0, 30.0]), duration=3.0)
    assert np.all(np.isfinite(motion))
    energy = bob_energy(config, motion, pivot_W[2])
    assert energy[0] > 0.5 * config.bob_mass * 1.0**2  # it swings
    # No contact, no energy in: the discrete step may lose some (SAP is dissipative), never gain.
    assert energy.max() < 1.01 * energy[0]
    rod_W = motion[:, :3] - pivot_W
    rod_W /= np.linalg.norm(rod_W, axis=1, keepdims=True)
    spin = np.sum(motion[:, 6:9] * rod_W, axis=1)
    assert np.abs(spin).max() < 1.0  # rad/s; only what the two swings imply, not the strike's 30


def test_the_release_must_leave_time_to_aim():
    with pytest.raises(ValueError, match="hit_time must be after"):
        PendulumStrike(hit_time=1.5)
    with pytest.raises(ValueError, match="shorter than the rod"):
        PendulumConfig(release_offset=3.0)


@pytest.fixture(scope="module", params=PENDULUM_MASSES)
def strike(request):
    scenario = make_scenario("pendulum", duration=5.0, bob_mass=request.param)
    evaluation = build_evaluation_diagram(scenario, "paloco")
    return request.param, scenario, evaluation, run_scenario(evaluation, scenario)


def test_the_bob_collides_with_the_robot_only(strike):
    _, _, evaluation, _ = strike
    inspector = evaluation.scene.scene_graph.model_inspector()
    bob = evaluation.pendulum.bob_geometry_id
    partners = {b if a == bob else a for a, b in inspector.GetCollisionCandidates() if bob in (a, b)}
    assert partners == set(evaluation.scene.robot_geometry_ids)


def test_the_bob_strikes_the_walking_robots_right_side_near_the_bottom(strike):
    mass, scenario, _, log = strike
    pendulum = log.pendulum
    hit_time = scenario.pendulum.hit_time
    assert hit_time - 0.05 < pendulum.contact_start_time < hit_time + 0.01
    first = int(np.argmax(pendulum.in_contact))
    assert pendulum.bob_speed[first - 1] == pytest.approx(pendulum.config.bottom_speed, rel=0.01)
    released = pendulum.time >= pendulum.release_time
    energy = pendulum.bob_energy[released & (pendulum.time < pendulum.contact_start_time)]
    assert np.abs(energy / energy[0] - 1.0).max() < 0.01
    # The bob hits from the robot's right (world -y, the robot faces +x): it pushes the trunk towards +y. The
    # first strike lies between perfectly inelastic on a free Go1 and perfectly elastic on an immovable wall.
    strike_impulse = pendulum.first_strike_impulse_W
    speed = pendulum.config.bottom_speed
    inelastic_free_body = mass * GO1_MASS / (mass + GO1_MASS) * speed
    elastic_wall = 2.0 * mass * speed
    assert inelastic_free_body * 0.95 < strike_impulse[1] < elastic_wall
    assert pendulum.first_strike.stop - pendulum.first_strike.start < 10  # a strike of a few plant steps
    # What the robot received, the bob lost: its momentum change across the strike (gravity acts along z, the rod
    # is within 1 degree of the vertical, so neither carries a noticeable y force in those few milliseconds).
    v_before = pendulum.bob_motion[pendulum.first_strike.start - 1, 4]
    v_after = pendulum.bob_motion[pendulum.first_strike.stop, 4]
    assert mass * (v_before - v_after) == pytest.approx(strike_impulse[1], rel=0.02)
    # Aimed at the trunk of a robot that stands high, it strikes the trunk alone.
    np.testing.assert_allclose(pendulum.first_strike_trunk_impulse_W, strike_impulse, atol=1e-9)
    # Later touches (the slowed bob following the robot) add to the total, in the same direction.
    assert pendulum.delivered_impulse_W[1] >= strike_impulse[1] - 0.5
    assert not log.fell


def test_the_bob_arrives_at_the_walking_trunks_centre_of_mass_along_its_y_at_the_hit_time(strike):
    # Where the impulse protocol pushes (the trunk's centre of mass, along its horizontal +y): a bob a few cm
    # behind it yaws the walking robot, which LO then measures as walking off the line (paloco_drake.pendulum).
    _, scenario, evaluation, log = strike
    pendulum, hit_time = log.pendulum, scenario.pendulum.hit_time
    walking = (log.time >= hit_time - 1.0) & (log.time < hit_time)
    assert 0.9 < log.v_WB_B[walking, 0].mean() < 1.2  # the robot walks at about 1 m/s into the swing
    before_contact = pendulum.first_strike.start - 1
    # When: the bob's centre touches the face reach_before_bottom before the bottom, reached at the hit time.
    config = pendulum.config
    expected_contact = hit_time - config.reach_before_bottom / config.bottom_speed
    assert abs(pendulum.contact_start_time - expected_contact) <= 1.5 * pendulum.time_step
    # Where: the bob's centre just before contact (its along-walk place and height are those of the bottom of the
    # swing) against the trunk's centre of mass at the hit time, in the trunk's heading frame.
    p_WB_hit = np.array([np.interp(hit_time, log.time, log.p_WB[:, k]) for k in range(3)])
    quaternion_WB_hit = log.quaternion_WB[int(np.argmin(np.abs(log.time - hit_time)))]
    R_WB_hit = rotation_matrix_from_quaternion(quaternion_WB_hit)
    p_WBcm_hit = p_WB_hit + R_WB_hit @ evaluation.scene.p_BoBcm_B
    yaw = float(yaw_from_quaternion(quaternion_WB_hit))
    forward_W, lateral_W = np.array([np.cos(yaw), np.sin(yaw), 0.0]), np.array([-np.sin(yaw), np.cos(yaw), 0.0])
    p_bob_from_cm = pendulum.bob_motion[before_contact, :3] - p_WBcm_hit
    assert abs(p_bob_from_cm @ forward_W) < 0.005
    assert abs(p_bob_from_cm[2]) < 0.005
    assert -0.16 < p_bob_from_cm @ lateral_W < -0.09  # on the right, a bob radius and a bit outside the face
    # Along what: the bob's velocity before contact is the trunk's horizontal +y at the hit.
    v_bob_W = pendulum.bob_motion[before_contact, 3:6]
    assert abs(v_bob_W @ forward_W) < 0.01 * np.linalg.norm(v_bob_W)
    assert v_bob_W @ lateral_W > 0.99 * np.linalg.norm(v_bob_W)


def test_a_bob_swung_into_a_leg_is_told_from_one_that_strikes_the_trunk():
    """The first strike's part on the trunk: none when the bob meets the standing robot's front-right leg below
    the trunk (aimed at its calf, 6 cm above the foot)."""
    scenario = make_scenario("pendulum", duration=4.5, command=(0.0, 0.0, 0.0))

    def aim_at_the_front_right_leg(run) -> None:
        scene, pendulum = run.evaluation.scene, run.evaluation.pendulum
        # Just above the foot sphere (at the calf's end), its leading surface 2 cm into the leg at the bottom.
        X_W_calf = scene.plant.EvalBodyPoseInWorld(run.plant_context, scene.plant.GetBodyByName("FR_calf"))
        p_W_bottom = X_W_calf.multiply(np.array([0.0, 0.0, -0.15])) + [0.0, -pendulum.config.bob_radius, 0.0]
        pendulum.hold(scene.plant, run.plant_context, p_W_bottom + [0.0, 0.0, pendulum.config.rod_length])
        pendulum.release(run.plant_context)

    evaluation = build_evaluation_diagram(scenario, "paloco")
    release = scenario.pendulum.release_time + 0.01  # after the scenario's own aim at the trunk
    log = run_scenario(evaluation, scenario, events=[(release, aim_at_the_front_right_leg)]).pendulum
    strike_impulse = log.first_strike_impulse_W
    assert strike_impulse[1] > 2.0  # N s; it struck the robot towards +y
    assert abs(log.first_strike_trunk_impulse_W[1]) < 1e-9
