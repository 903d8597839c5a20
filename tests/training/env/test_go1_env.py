"""The MuJoCo training env: determinism, randomization, perturbations, terrain, resets and contact realism."""

import mujoco
import numpy as np
import pytest
import torch

from paloco_drake.models.go1 import constants
from paloco_drake.observation import OBSERVATION_SLICES
from paloco_drake.typed_yaml import ConfigError
from training.env import perturbation
from training.env.config import PerturbationConfig, PhysicsConfig, TerrainCurriculumConfig, load_env_config
from training.env.go1_env import Go1MujocoEnv
from training.env.model import build_training_model
from training.env.terrain import TerrainMap, generate_terrain, sample_heights, update_terrain_levels


def _smoke(**overrides) -> Go1MujocoEnv:
    return Go1MujocoEnv(load_env_config("smoke", overrides))


def _rollout(env: Go1MujocoEnv, num_steps: int, seed: int = 3) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    records = []
    for _ in range(num_steps):
        actions = torch.from_numpy(rng.normal(0.0, 0.5, size=(env.num_envs, 12)).astype(np.float32))
        observations, rewards, dones, _ = env.step(actions)
        records.append(np.concatenate([observations["critic"].numpy().ravel(), rewards.numpy(), dones.numpy()]))
    return records


def test_same_seed_same_trajectories():
    first = _rollout(_smoke(num_envs=6), 120)
    second = _rollout(_smoke(num_envs=6), 120)
    for a, b in zip(first, second):
        np.testing.assert_array_equal(a, b)
    other = _rollout(_smoke(num_envs=6, seed=1), 5)
    assert not np.array_equal(other[-1], first[4])


def test_randomization_within_ranges_and_in_the_model():
    env = _smoke(num_envs=64)
    config = env.cfg.domain_randomization
    parameters = env.world_parameters
    assert np.all((parameters.added_mass >= config.added_mass[0]) & (parameters.added_mass <= config.added_mass[1]))
    assert np.all(np.abs(parameters.com_displacement_B) <= config.com_displacement[1])
    assert np.all((parameters.friction >= config.friction[0]) & (parameters.friction <= config.friction[1]))
    assert parameters.added_mass.std() > 0.3  # drawn, not constant
    trunk = env.training_model.trunk_body
    values = env.world_model_values()
    np.testing.assert_allclose(values["trunk_mass"], env.nominal.trunk_mass + parameters.added_mass)
    np.testing.assert_allclose(values["trunk_com_B"], env.nominal.trunk_com_B + parameters.com_displacement_B)
    np.testing.assert_allclose(values["ground_friction"], parameters.friction)
    np.testing.assert_allclose(env.batch.get_model(5).body_mass[trunk], parameters.trunk_mass[5])


def test_perturbation_window_and_force_in_body_frame():
    env = _smoke(num_envs=4, spawn_random_yaw=True)
    steps = env.max_episode_length  # 100 steps of 0.02 s
    window = env.cfg.perturbation.window
    active = perturbation.force_window_active(np.arange(steps), steps, window)
    np.testing.assert_array_equal(np.flatnonzero(active), np.arange(60, 95))
    env.episode_length_buf[:] = 59
    env.episode_forces_W[:] = [[10.0, -5.0, 2.0]] * 4
    env.step(torch.zeros(4, 12))
    np.testing.assert_allclose(env.force_history_B[:, -1], 0.0)
    env.step(torch.zeros(4, 12))  # the step that starts at episode step 60 has the force
    np.testing.assert_allclose(env.world_model_values()["trunk_external_force_W"], [[10.0, -5.0, 2.0]] * 4)
    R_WB = env.robot_quantities().R_WB
    np.testing.assert_allclose(np.einsum("nij,nj->ni", R_WB, env.force_history_B[:, -1]), [[10.0, -5.0, 2.0]] * 4)


def test_episode_forces_within_the_current_max():
    rng = np.random.default_rng(0)
    forces = perturbation.sample_episode_forces(rng, 2000, 17.0, 10.0)
    assert np.all(np.abs(forces[:, :2]) <= 17.0) and np.abs(forces[:, :2]).max() > 16.0
    assert np.all(np.abs(forces[:, 2]) <= 10.0)


def test_force_curriculum_steps_and_caps():
    config = PerturbationConfig()
    assert perturbation.next_max_force(5.0, 0.90, config) == 8.0
    assert perturbation.next_max_force(5.0, 0.80, config) == 5.0
    assert perturbation.next_max_force(59.0, 0.99, config) == 60.0
    force = config.max_force_xy_start
    for _ in range(30):
        force = perturbation.next_max_force(force, 0.9, config)
    assert force == config.max_force_xy_limit


EVERY_STEP = {"curriculum_interval": 0.02}
"""A curriculum check at every policy step (the smoke preset's is every second)."""


def test_force_curriculum_in_the_env_after_good_tracking():
    env = _smoke(num_envs=4, perturbation=EVERY_STEP)
    env.episode_length_buf[:] = env.max_episode_length - 1
    env.episode_step_count[:] = env.max_episode_length - 1
    env.episode_tracking_sum[:] = 0.95 * env.max_episode_length  # as if tracked well all episode
    _, _, dones, extras = env.step(torch.zeros(4, 12))
    assert dones.all() and extras["time_outs"].all()
    assert env.max_force_xy == pytest.approx(5.0 + 3.0)
    assert extras["log"]["curriculum/max_force_xy"] == pytest.approx(8.0)


def test_kicks_every_interval():
    due = perturbation.kick_due(np.arange(2000), 750)
    np.testing.assert_array_equal(np.flatnonzero(due), [750, 1500])
    kicks = perturbation.sample_kicks(np.random.default_rng(0), 1000, (2.5, 2.5, 2.5))
    assert np.all(np.abs(kicks) <= 2.5) and np.abs(kicks).max() > 2.4


def _known_terrain(kind: str, **overrides) -> TerrainMap:
    config = TerrainCurriculumConfig(
        **{
            "num_levels": 2,
            "max_initial_level": 1,
            "num_columns": 1,
            "tile_size": 4.0,
            "border": 1.0,
            "platform_size": 1.0,
            "proportions": {kind: 1.0},
            "slope": (0.2, 0.2),
            "step_height": (0.1, 0.1),
            "step_width": 0.5,
            **overrides,
        }
    )
    return generate_terrain(config, np.random.default_rng(0))


def test_terrain_heights_on_a_known_slope_and_stairs():
    slope = _known_terrain("smooth_slope")
    center = slope.tile_centers_W[0, 0]
    sign = np.sign(sample_heights(slope, center))
    # 1.25 m from the centre along x is 0.75 m in from the tile edge: 0.2 * 0.75 m.
    np.testing.assert_allclose(sample_heights(slope, center + [1.25, 0.0]), sign * 0.15, atol=1e-9)
    np.testing.assert_allclose(sample_heights(slope, center + [1.25, 0.3]), sign * 0.15, atol=1e-9)
    np.testing.assert_allclose(sample_heights(slope, center + [0.0, 0.0]), sign * 0.2 * 1.5, atol=1e-9)

    stairs = _known_terrain("stairs_down")
    center = stairs.tile_centers_W[0, 0]
    # Treads of 0.5 m from the edge (2 m out): 0..0.5 m in -> 0, 0.5..1 -> 0.1, 1..1.5 -> 0.2, then the platform.
    for distance_in, height in ((0.25, 0.0), (0.75, 0.1), (1.2, 0.2), (1.9, 0.3)):
        np.testing.assert_allclose(sample_heights(stairs, center + [2.0 - distance_in, 0.0]), height, atol=1e-9)
    stairs_up = _known_terrain("stairs_up")
    np.testing.assert_allclose(sample_heights(stairs_up, stairs_up.tile_centers_W[0, 0]), -0.3, atol=1e-9)


def _rough_tile(**config) -> np.ndarray:
    terrain = generate_terrain(
        TerrainCurriculumConfig(
            num_levels=1,
            max_initial_level=0,
            num_columns=1,
            tile_size=2.0,
            border=0.0,
            platform_size=1.0,
            proportions={"rough_flat": 1.0},
            roughness=(0.05, 0.05),
            **config,
        ),
        np.random.default_rng(0),
    )
    return terrain.heights[:-1, :-1]  # the tile's samples (the map's last row and column are the border's)


def _bilinear_between_nodes(heights: np.ndarray, factor: int) -> np.ndarray:
    """heights[::factor, ::factor] interpolated bilinearly back onto the samples between them."""
    nodes = heights[::factor, ::factor]
    t = np.arange(factor) / factor
    rows = nodes[:, :-1, None] * (1 - t) + nodes[:, 1:, None] * t  # (nv, nu - 1, factor)
    rows = np.concatenate([rows.reshape(nodes.shape[0], -1), nodes[:, -1:]], axis=1)
    columns = rows[:-1, None, :] * (1 - t[:, None]) + rows[1:, None, :] * t[:, None]
    return np.concatenate([columns.reshape(-1, rows.shape[1]), rows[-1:]], axis=0)


def test_rough_noise_at_its_own_resolution_is_bilinear_between_its_nodes():
    fine = _rough_tile(horizontal_resolution=0.025, roughness_resolution=0.1)
    interpolated = _bilinear_between_nodes(fine, 4)
    assert np.abs(fine).max() <= 0.05 and fine.std() > 0.01
    np.testing.assert_allclose(fine[: interpolated.shape[0], : interpolated.shape[1]], interpolated, atol=1e-12)
    spiky = _rough_tile(horizontal_resolution=0.025)  # one random height per sample, the default
    assert (
        np.abs(spiky[: interpolated.shape[0], : interpolated.shape[1]] - _bilinear_between_nodes(spiky, 4)).max() > 0.02
    )


def test_the_roughness_resolution_is_checked():
    with pytest.raises(ConfigError, match="roughness_resolution"):
        TerrainCurriculumConfig(horizontal_resolution=0.1, roughness_resolution=0.05)


@pytest.mark.parametrize("resolution", [0.1, 0.025])
def test_a_stair_riser_in_mujoco_is_a_ramp_one_sample_wide(resolution):
    """At 0.1 m a 5 cm riser is a 27 degree ramp that a foot slides up (policies trained on it stubbed their toes on
    Drake's vertical risers); at 0.025 m it is 63 degrees."""
    terrain = _known_terrain("stairs_down", step_height=(0.05, 0.05), horizontal_resolution=resolution)
    model = build_training_model(PhysicsConfig(), terrain).model
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    center = terrain.tile_centers_W[0, 0]
    geom = np.zeros(1, dtype=np.int32)
    down = np.array([0.0, 0.0, -1.0])
    # The first riser is 0.5 m in from the tile's +x edge: 0.05 m up going in, towards the platform.
    xs = center[0] + 1.5 + np.arange(-0.05, 0.15, 0.001)
    heights = np.array(
        [5.0 - mujoco.mj_ray(model, data, np.array([x, center[1], 5.0]), down, None, 1, -1, geom) for x in xs]
    )
    assert heights[0] == pytest.approx(0.05, abs=1e-6) and heights[-1] == pytest.approx(0.0, abs=1e-6)
    ramp_width = 0.001 * np.count_nonzero((heights > 0.0025) & (heights < 0.0475))  # 5..95 % of the rise
    assert ramp_width == pytest.approx(0.9 * resolution, abs=0.003)


@pytest.mark.parametrize("kind", ["smooth_slope", "stairs_down", "rough_slope"])
def test_height_field_in_mujoco_matches_the_sampled_heights(kind):
    terrain = _known_terrain(kind)
    training_model = build_training_model(PhysicsConfig(), terrain)
    model = training_model.model
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    rng = np.random.default_rng(1)
    center = terrain.tile_centers_W[0, 0]
    # Samples at grid nodes (where MuJoCo's triangles and the bilinear map agree exactly) and in between.
    nodes = np.round((center + rng.uniform(-1.8, 1.8, size=(20, 2))) / terrain.resolution) * terrain.resolution
    geom_id = np.zeros(1, dtype=np.int32)
    for point, exact in [(p, True) for p in nodes] + [(p, False) for p in center + rng.uniform(-1.8, 1.8, (20, 2))]:
        distance = mujoco.mj_ray(
            model, data, np.array([point[0], point[1], 5.0]), np.array([0.0, 0.0, -1.0]), None, 1, -1, geom_id
        )
        assert geom_id[0] == training_model.ground_geom
        if exact or kind == "smooth_slope":
            np.testing.assert_allclose(5.0 - distance, sample_heights(terrain, point), atol=1e-5)


def test_standing_feet_have_no_clearance_and_a_lifted_foot_its_height_above_the_terrain():
    env = _smoke(num_envs=4, terrain={"mode": "flat"})
    zero = torch.zeros(env.num_envs, env.num_actions)
    for _ in range(50):  # 1 s standing at the default pose
        env.step(zero)
    quantities = env.robot_quantities()
    np.testing.assert_allclose(env.foot_clearance_above_ground(quantities), 0.0, atol=0.003)
    quantities.p_WF[:, 0, 2] += 0.04
    np.testing.assert_allclose(env.foot_clearance_above_ground(quantities)[:, 0], 0.04, atol=0.003)
    # On the tiles it is measured from the terrain under the foot, not from z = 0.
    tiles = _smoke(num_envs=4)
    quantities = tiles.robot_quantities()
    ground = sample_heights(tiles.terrain_map, quantities.p_WF[..., :2])
    assert np.abs(ground).max() > 0.01
    np.testing.assert_allclose(
        tiles.foot_clearance_above_ground(quantities), quantities.p_WF[..., 2] - constants.FOOT_RADIUS - ground
    )


def test_env_terrain_sampler_equals_the_reference_sampler():
    env = _smoke(num_envs=8)
    assert env.terrain_map is not None
    from paloco_drake import privileged

    quantities = env.robot_quantities()
    yaw = np.arctan2(quantities.R_WB[:, 1, 0], quantities.R_WB[:, 0, 0])
    reference = sample_heights(env.terrain_map, privileged.terrain_sample_points_W(quantities.p_WB[:, :2], yaw))
    np.testing.assert_allclose(env.terrain_heights(quantities.p_WB, quantities.R_WB), reference, atol=1e-5)


def test_terrain_levels_promote_and_demote():
    config = TerrainCurriculumConfig(num_levels=5)
    levels = np.array([0, 2, 2, 2, 4, 0])
    timed_out = np.array([True, True, False, True, True, False])
    terminated = ~timed_out
    tracking = np.array([0.9, 0.9, 0.9, 0.6, 0.95, 0.1])
    new = update_terrain_levels(levels, timed_out, terminated, tracking, config, np.random.default_rng(0))
    np.testing.assert_array_equal(new[[0, 1, 2, 3, 5]], [1, 3, 1, 2, 0])
    assert 0 <= new[4] < 5  # promoted past the hardest level: a random level


def test_spawn_in_the_air_at_the_default_pose_on_its_tile():
    env = _smoke(num_envs=6)
    quantities = env.robot_quantities()
    np.testing.assert_allclose(quantities.joint_positions, np.tile(constants.DEFAULT_JOINT_ANGLES, (6, 1)))
    ground = sample_heights(env.terrain_map, quantities.p_WB[:, :2])
    np.testing.assert_allclose(quantities.p_WB[:, 2] - ground, constants.INITIAL_TRUNK_HEIGHT, atol=1e-9)
    centers = env.terrain_map.tile_centers_W[env.terrain_levels, env.curricula.terrain_columns]
    assert np.all(np.abs(quantities.p_WB[:, :2] - centers) <= env.cfg.terrain.spawn_jitter + 1e-9)


def test_reset_when_the_trunk_touches_the_ground():
    env = _smoke(num_envs=3, terrain={"mode": "flat"})
    # Upside down on the ground: the trunk box touches it.
    env.qpos[1, 2] = 0.05
    env.qpos[1, 3:7] = [0.0, 1.0, 0.0, 0.0]
    env.episode_length_buf[1] = 40
    _, _, dones, extras = env.step(torch.zeros(3, 12))
    np.testing.assert_array_equal(dones.numpy(), [False, True, False])
    assert not extras["time_outs"][1]
    assert env.episode_length_buf[1] == 0
    np.testing.assert_allclose(env.qpos[1, 2], constants.INITIAL_TRUNK_HEIGHT)


def test_time_out_is_flagged_for_bootstrapping():
    env = _smoke(num_envs=2, terrain={"mode": "flat"})
    env.episode_length_buf[0] = env.max_episode_length - 1
    _, _, dones, extras = env.step(torch.zeros(2, 12))
    np.testing.assert_array_equal(dones.numpy(), [True, False])
    np.testing.assert_array_equal(extras["time_outs"].numpy(), [True, False])


def test_non_finite_state_resets_the_world_and_never_crashes(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo logs its warning to MUJOCO_LOG.TXT in the working directory
    env = _smoke(num_envs=4, terrain={"mode": "flat"})
    for _ in range(3):
        env.step(torch.zeros(4, 12))
    others = np.array(env.qpos[[0, 1, 3]])
    env.qvel[2, 8] = np.nan
    observations, rewards, dones, extras = env.step(torch.zeros(4, 12))
    np.testing.assert_array_equal(dones.numpy(), [False, False, True, False])
    assert not extras["time_outs"][2]
    for group in observations.keys():
        assert torch.isfinite(observations[group]).all(), group
    assert torch.isfinite(rewards).all()
    assert env.episode_length_buf[2] == 0
    assert np.all(np.isfinite(env.batch.state))
    assert not np.allclose(env.qpos[[0, 1, 3]], others)  # the other worlds kept simulating
    env.step(torch.full((4, 12), float("nan")).nan_to_num(1e3))  # absurd actions are clipped, not fatal


def test_flat_then_curriculum_switches_to_the_tiles():
    env = _smoke(num_envs=4, terrain={"mode": "flat_then_curriculum"}, perturbation=EVERY_STEP)
    assert not env.terrain_active and env.terrain_map is None
    env.episode_length_buf[:] = env.max_episode_length - 1
    env.episode_tracking_sum[:] = 0.9 * env.max_episode_length
    observations, _, dones, extras = env.step(torch.zeros(4, 12))
    assert env.terrain_active and dones.all()
    assert extras["log"]["curriculum/terrain_active"] == 1.0
    assert env.training_model.terrain is not None
    assert torch.isfinite(observations["terrain"]).all()


def _good_curriculum_check(env: Go1MujocoEnv) -> None:
    """One step at which every world times out having tracked well (a check at every step: EVERY_STEP)."""
    env.episode_length_buf[:] = env.max_episode_length - 1
    env.episode_step_count[:] = env.max_episode_length - 1
    env.episode_tracking_sum[:] = 0.95 * env.max_episode_length
    env.step(torch.zeros(env.num_envs, 12))


@pytest.mark.parametrize("hold_until_terrain", [False, True])
def test_hold_until_terrain_orders_the_curricula(hold_until_terrain: bool):
    env = _smoke(
        num_envs=4,
        terrain={"mode": "flat_then_curriculum"},
        perturbation={**EVERY_STEP, "hold_until_terrain": hold_until_terrain},
    )
    _good_curriculum_check(env)  # ends flat pre-training
    assert env.terrain_active
    assert env.max_force_xy == pytest.approx(5.0 if hold_until_terrain else 8.0)
    _good_curriculum_check(env)  # on the tiles the force curriculum runs either way
    assert env.max_force_xy == pytest.approx(8.0 if hold_until_terrain else 11.0)


def test_hold_until_terrain_does_not_hold_without_a_flat_stage():
    env = _smoke(num_envs=4, terrain={"mode": "flat"}, perturbation={**EVERY_STEP, "hold_until_terrain": True})
    _good_curriculum_check(env)
    assert env.max_force_xy == pytest.approx(8.0)


def _standing_robot(impratio: float, settle_s: float = 1.0):
    from paloco_drake.scene import standing_trunk_height

    training_model = build_training_model(PhysicsConfig(impratio=impratio))
    model, data = training_model.model, mujoco.MjData(training_model.model)
    data.qpos[2] = standing_trunk_height()
    data.qpos[training_model.joint_qpos] = constants.DEFAULT_JOINT_ANGLES
    data.ctrl[training_model.actuators] = constants.DEFAULT_JOINT_ANGLES
    for _ in range(int(round(settle_s / model.opt.timestep))):
        mujoco.mj_step(model, data)
    return training_model, data


def _push_and_track_feet(training_model, data, force_W: np.ndarray, duration_s: float, after_s: float) -> np.ndarray:
    model = training_model.model
    columns = training_model.sensors.foot_position
    start = data.sensordata[columns].copy()
    data.xfrc_applied[training_model.trunk_body, :3] = force_W
    worst = np.zeros(4)
    for step in range(int(round((duration_s + after_s) / model.opt.timestep))):
        if step == int(round(duration_s / model.opt.timestep)):
            data.xfrc_applied[training_model.trunk_body] = 0.0
        mujoco.mj_step(model, data)
        worst = np.maximum(worst, np.linalg.norm((data.sensordata[columns] - start)[:, :2], axis=1))
    return worst


@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_feet_stay_put_under_a_sideways_push(direction):
    """20 N sideways for 1 s on a standing Go1 (0.16 of its weight): every foot stays within 1 cm."""
    training_model, data = _standing_robot(PhysicsConfig().impratio)
    height_before = data.qpos[2]
    worst = _push_and_track_feet(training_model, data, np.array([0.0, 20.0 * direction, 0.0]), 1.0, 0.5)
    assert worst.max() < 0.01, worst
    assert height_before > 0.26  # default foot solimp: no sagging stance


def test_feet_creep_little_at_rest_and_less_than_with_mujocos_default_impratio():
    """The contact choice: with impratio 1 a standing Go1's feet creep 13 mm in 1 s and 31 mm under the push."""
    training_model, data = _standing_robot(PhysicsConfig().impratio)
    creep = _push_and_track_feet(training_model, data, np.zeros(3), 1.0, 0.0).max()
    training_model, data = _standing_robot(1.0)
    creep_default_impratio = _push_and_track_feet(training_model, data, np.zeros(3), 1.0, 0.0).max()
    assert creep < 0.005 and creep < 0.5 * creep_default_impratio, (creep, creep_default_impratio)


def test_curriculum_state_round_trip():
    env = _smoke(num_envs=4, terrain={"mode": "flat_then_curriculum"})
    env.curricula.max_force_xy = 23.0
    env.enable_terrain()
    env.terrain_levels[:] = [0, 1, 1, 0]
    state = env.curriculum_state()
    restored = _smoke(num_envs=4, terrain={"mode": "flat_then_curriculum"})
    restored.load_curriculum_state(state)
    assert restored.max_force_xy == 23.0 and restored.terrain_active
    np.testing.assert_array_equal(restored.terrain_levels, [0, 1, 1, 0])
    # The restored worlds start on the tiles of their restored levels.
    centers = restored.terrain_map.tile_centers_W[[0, 1, 1, 0], restored.curricula.terrain_columns]
    assert np.all(np.abs(restored.origins_W[:, :2] - centers) <= restored.cfg.terrain.spawn_jitter + 1e-9)


def test_a_fall_counts_against_tracking_over_the_whole_time_limit():
    env = _smoke(num_envs=2, terrain={"mode": "flat"})
    env.episode_step_count[:] = 50
    env.episode_length_buf[:] = 50
    env.episode_tracking_sum[:] = 50.0  # perfect tracking for 50 steps, then world 0 falls
    env.qpos[0, 2] = 0.05
    env.qpos[0, 3:7] = [0.0, 1.0, 0.0, 0.0]
    _, _, dones, extras = env.step(torch.zeros(2, 12))
    assert dones[0] and not extras["time_outs"][0]
    # (plus the last step's own tracking, at most 1 / max_episode_length)
    assert extras["log"]["episode/tracking_lin_vel"] == pytest.approx(50.0 / env.max_episode_length, abs=0.011)


def test_the_force_curriculum_decides_on_every_episode_of_its_interval():
    env = _smoke(num_envs=2, terrain={"mode": "flat"}, perturbation={"curriculum_interval": 0.04})  # 2 steps
    # A poor episode ends first ...
    env.episode_length_buf[0] = env.max_episode_length - 1
    env.episode_step_count[0] = env.max_episode_length - 1
    env.episode_tracking_sum[0] = 0.5 * env.max_episode_length
    env.step(torch.zeros(2, 12))
    # ... then a perfect one at the check: their mean (0.75) is below 0.85, so Fmax stays.
    env.episode_length_buf[1] = env.max_episode_length - 1
    env.episode_step_count[1] = env.max_episode_length - 1
    env.episode_tracking_sum[1] = 1.0 * env.max_episode_length
    _, _, _, extras = env.step(torch.zeros(2, 12))
    assert extras["log"]["curriculum/interval_tracking_lin_vel"] == pytest.approx(0.75, abs=0.02)
    assert env.max_force_xy == pytest.approx(5.0)


def test_kicks_set_the_angular_velocity_with_a_phase_per_world():
    env = _smoke(num_envs=64, terrain={"mode": "flat"})
    interval = env.kick_clock.interval_steps
    kick_steps = [set() for _ in range(env.num_envs)]
    for step in range(interval):
        due = env.kick_clock.due()
        for world in np.flatnonzero(due):
            kick_steps[world].add(step)
        env.step(torch.zeros(env.num_envs, 12))
    counts = [len(steps) for steps in kick_steps]
    assert max(counts) <= 1 and sum(counts) >= env.num_envs - 2  # phase 0 worlds wait a full interval
    first_steps = {min(steps) for steps in kick_steps if steps}
    assert len(first_steps) > 10  # spread over the interval, not all at once


def test_leaving_the_terrain_map_ends_the_episode():
    env = _smoke(num_envs=2)  # the smoke preset has terrain tiles from the start
    assert env.terrain_active
    env.qpos[1, 0] = -0.5  # beyond the map's edge, where there is no ground
    _, _, dones, extras = env.step(torch.zeros(2, 12))
    assert dones[1] and not extras["time_outs"][1]
    assert not dones[0]


def test_current_foot_velocities_are_those_of_the_state_now():
    env = _smoke()
    _rollout(env, 5)
    v_WF, w_WF = env.current_foot_velocities()
    model = env.training_model.model
    data = mujoco.MjData(model)
    columns = env.training_model.sensors
    for world in range(env.num_envs):
        data.qpos[:] = env.qpos[world]
        data.qvel[:] = env.qvel[world]
        mujoco.mj_forward(model, data)  # the sensors of this state, another path than mj_objectVelocity
        np.testing.assert_allclose(v_WF[world], data.sensordata[columns.foot_velocity], atol=1e-9)
        np.testing.assert_allclose(w_WF[world], data.sensordata[columns.foot_angular_velocity], atol=1e-9)
    # The sensors' reading is a substep older, so it differs from the state now while the robot moves.
    assert np.abs(env.robot_quantities().v_WF - v_WF).max() > 1e-4


def test_running_duty_factor_follows_the_foot_contacts():
    env = _smoke(episode_length=10.0, perturbation={"kick_interval": 0.0})
    assert np.all(env.gait.foot_duty_average == 0.5)
    zero = torch.zeros(env.num_envs, 12)
    for _ in range(int(4.0 / env.dt)):  # standing at the default pose: every foot down after landing
        env.step(zero)
    # 4 s at a 1 s time constant: within 0.5 exp(-4) of all feet down, less what the landing costs.
    assert np.all(env.gait.foot_duty_average > 0.95)
    env.gait.foot_duty_average[:] = 0.5
    env.step(zero)  # one more step with every foot down moves it dt / tau closer
    np.testing.assert_allclose(env.gait.foot_duty_average, 0.5 + 0.5 * env.dt / 1.0, atol=1e-12)


def test_linear_kicks_change_the_horizontal_trunk_velocity():
    samples = perturbation.sample_linear_kicks(np.random.default_rng(0), 10_000, 1.5)
    assert samples.shape == (10_000, 2) and np.abs(samples).max() <= 1.5 and np.abs(samples).max() > 1.45
    overrides = {"num_envs": 32, "terrain": {"mode": "flat"}}
    pushed = _smoke(**overrides, perturbation={"kick_max_linear_velocity_xy": 1.5})
    plain = _smoke(**overrides)
    zero = torch.zeros(32, 12)
    for _ in range(pushed.kick_clock.interval_steps):
        due = pushed.kick_clock.due()
        pushed.step(zero)
        plain.step(zero)
        if due.any():
            break
    assert due.any()
    speed_change = np.linalg.norm(pushed.qvel[due, 0:2] - plain.qvel[due, 0:2], axis=1)
    # One 20 ms step after the kick: the feet have braked some of it, most of it is still there.
    assert np.median(speed_change) > 0.3
    np.testing.assert_allclose(pushed.qvel[~due], plain.qvel[~due], atol=1e-12)


def test_a_share_of_commands_walks_straight_and_none_does_by_default():
    env = _smoke(num_envs=400, commands={"zero_yaw_rate_probability": 0.3})
    straight = env.commands[:, 2] == 0.0
    assert 0.2 < straight.mean() < 0.4
    assert np.count_nonzero(env.commands[straight, 0]) == np.count_nonzero(straight)  # velocities still drawn
    assert np.count_nonzero(_smoke(num_envs=400).commands[:, 2] == 0.0) == 0
    with pytest.raises(ConfigError, match="zero_yaw_rate_probability"):
        _smoke(commands={"zero_yaw_rate_probability": 1.5})


def test_a_share_of_commands_turns_in_place_and_none_does_by_default():
    env = _smoke(num_envs=400, commands={"turn_in_place_probability": 0.3})
    in_place = (env.commands[:, 0] == 0.0) & (env.commands[:, 1] == 0.0)
    assert 0.2 < in_place.mean() < 0.4
    assert np.count_nonzero(env.commands[in_place, 2]) == np.count_nonzero(in_place)  # yaw rates still drawn
    assert np.count_nonzero(_smoke(num_envs=400).commands[:, 0] == 0.0) == 0
    with pytest.raises(ConfigError, match="turn_in_place_probability"):
        _smoke(commands={"turn_in_place_probability": -0.1})


@pytest.mark.parametrize("curriculum_sigma", [None, 0.25])
def test_the_curricula_score_tracking_with_their_own_kernel(curriculum_sigma):
    env = _smoke(
        num_envs=2,
        terrain={"mode": "flat"},
        rewards={"tracking_sigma": 0.1, "curriculum_tracking_sigma": curriculum_sigma},
    )
    env.commands[:] = [0.6, -0.2, 0.0]
    env.episode_tracking_sum[:] = 0.0
    observations, _, dones, _ = env.step(torch.zeros(2, 12))
    assert not dones.any()
    v_WB_B_xy = observations["state"][:, :2].numpy() / 2.0  # S_t's base_lin_vel, scale 2
    error_squared = np.sum((env.commands[:, :2] - v_WB_B_xy) ** 2, axis=1)
    sigma = 0.1 if curriculum_sigma is None else curriculum_sigma
    np.testing.assert_allclose(env.episode_tracking_sum, np.exp(-error_squared / sigma), rtol=1e-5)


def test_curriculum_tracking_sigma_is_validated():
    with pytest.raises(ConfigError, match="curriculum_tracking_sigma: must be positive"):
        _smoke(rewards={"curriculum_tracking_sigma": 0.0})


@pytest.mark.parametrize("keep", [False, True])
def test_a_fall_while_pushed_keeps_its_level_when_configured(keep):
    config = TerrainCurriculumConfig(num_levels=5, keep_level_after_pushed_falls=keep)
    levels = np.array([2, 2, 2, 2])
    timed_out = np.array([False, False, True, True])
    terminated = ~timed_out
    tracking = np.array([0.3, 0.3, 0.3, 0.9])
    pushed = np.array([True, False, True, True])
    new = update_terrain_levels(levels, timed_out, terminated, tracking, config, np.random.default_rng(0), pushed)
    # Only a fall under the force is spared; a poorly tracked time-out is demoted, a good one promoted, as before.
    np.testing.assert_array_equal(new, [2 if keep else 1, 1, 1, 3])


@pytest.mark.parametrize("keep", [False, True])
def test_the_env_spares_the_level_of_a_world_that_falls_inside_its_force_window(keep):
    env = _smoke(num_envs=2, terrain={"keep_level_after_pushed_falls": keep})
    env.curricula.terrain_levels[:] = 1
    window_step = int(np.ceil(env.cfg.perturbation.window[0] * env.max_episode_length)) + 1
    env.episode_length_buf[:] = window_step
    env.episode_step_count[:] = window_step
    env.episode_forces_W[:] = [30.0, 0.0, 0.0]
    for world in range(2):  # both fall in this step: trunk on the ground, upside down
        env.qpos[world, 2] = env.origins_W[world, 2] + 0.05
        env.qpos[world, 3:7] = [0.0, 1.0, 0.0, 0.0]
    env.episode_forces_W[1] = 0.0  # world 1 falls unpushed
    _, _, dones, extras = env.step(torch.zeros(2, 12))
    assert dones.all() and not extras["time_outs"].any()
    np.testing.assert_array_equal(env.curricula.terrain_levels, [1 if keep else 0, 0])


def test_stair_boxes_are_terrain_with_each_worlds_ground_friction():
    env = Go1MujocoEnv(
        load_env_config(
            "smoke",
            {"terrain": {"mode": "curriculum", "proportions": {"stairs_up": 1.0}, "stair_risers": "box"}},
        )
    )
    assert env.terrain_active  # the worlds were reset onto the tiles when the env was made
    boxes, ground = env.training_model.terrain_box_geoms, env.training_model.ground_geom
    assert boxes.size > 0
    model = env.training_model.model
    assert all(model.geom_bodyid[box] == 0 and model.geom_contype[box] == model.geom_contype[ground] for box in boxes)
    friction = np.asarray(env._geom_friction[:, :, 0])
    assert np.ptp(friction[:, ground]) > 0.0  # randomized per world
    np.testing.assert_array_equal(friction[:, boxes], np.repeat(friction[:, ground][:, None], boxes.size, axis=1))


def _yaw(env: Go1MujocoEnv) -> np.ndarray:
    R_WB = np.asarray(env.robot_quantities().R_WB)
    return np.arctan2(R_WB[:, 1, 0], R_WB[:, 0, 0])


def _turn_trunks(env: Go1MujocoEnv, angle: float) -> None:
    """Turns every world's trunk about the vertical by `angle` (rad), in place."""
    half = angle / 2.0
    q_turn = np.array([np.cos(half), 0.0, 0.0, np.sin(half)])
    for world in range(env.num_envs):
        w, x, y, z = env._qpos[world, 3:7]
        a, _, _, d = q_turn  # q_turn * q (a rotation about world z applied first)
        env._qpos[world, 3:7] = [a * w - d * z, a * x - d * y, a * y + d * x, a * z + d * w]


def test_a_held_heading_steers_the_yaw_rate_back_to_the_heading_it_was_drawn_at():
    from paloco_drake.heading import heading_hold_yaw_rate

    env = _smoke(num_envs=8, spawn_random_yaw=True, commands={"heading_hold_probability": 1.0})
    spawn_yaw = _yaw(env)
    assert np.ptp(spawn_yaw) > 0.5  # random headings: a rule that steers to 0 would not pass below
    np.testing.assert_array_equal(env.commands[:, 2], 0.0)  # a held heading starts where the world faces
    _turn_trunks(env, 0.4)
    observations, _, dones, _ = env.step(torch.zeros(8, 12))
    assert not dones.any()
    expected = heading_hold_yaw_rate(spawn_yaw, _yaw(env))
    np.testing.assert_allclose(env.commands[:, 2], expected, atol=1e-12)
    np.testing.assert_allclose(env.commands[:, 2], -0.2, atol=0.03)  # turned 0.4 rad off: steered back at 0.5 / s
    # The policy sees it in o_t (scale 0.25, no noise on the command), and the next reward tracks the same command.
    wz_seen = observations["policy"][:, OBSERVATION_SLICES["command"]][:, 2].numpy() / 0.25
    np.testing.assert_allclose(wz_seen, expected, atol=1e-6)
    env_without = _smoke(num_envs=8, spawn_random_yaw=True)
    assert np.count_nonzero(env_without.commands[:, 2]) == 8  # by default none is held: every yaw rate is drawn


def test_a_redrawn_command_holds_the_heading_the_world_has_then():
    env = _smoke(num_envs=6, spawn_random_yaw=True, commands={"heading_hold_probability": 1.0, "resampling_time": 0.04})
    steps = env._command_resampling_steps
    _turn_trunks(env, 0.6)
    for _ in range(steps - 1):
        env.step(torch.zeros(6, 12))
    assert np.all(np.abs(env.commands[:, 2]) > 0.2)  # steering back to the spawn heading
    _, _, dones, _ = env.step(torch.zeros(6, 12))  # the resampling step
    assert not dones.any()
    np.testing.assert_allclose(env._target_heading, _yaw(env), atol=1e-12)
    np.testing.assert_allclose(env.commands[:, 2], 0.0, atol=1e-12)


def test_a_share_of_the_commands_holds_a_heading_and_the_probability_is_validated():
    env = _smoke(num_envs=400, commands={"heading_hold_probability": 0.3})
    assert 0.2 < env._holds_heading.mean() < 0.4
    np.testing.assert_array_equal(env.commands[env._holds_heading, 2], 0.0)
    assert np.count_nonzero(env.commands[~env._holds_heading, 2]) == np.count_nonzero(~env._holds_heading)
    with pytest.raises(ConfigError, match="heading_hold_probability"):
        _smoke(commands={"heading_hold_probability": 1.5})
    # A held heading starts at wz = 0, so the yaw-rate range must hold it.
    with pytest.raises(ConfigError, match="ang_vel_z.*must include 0"):
        _smoke(commands={"heading_hold_probability": 0.5, "ang_vel_z": [0.2, 1.0]})


def test_a_world_whose_episode_ends_holds_its_new_spawn_heading():
    env = _smoke(num_envs=6, spawn_random_yaw=True, commands={"heading_hold_probability": 1.0})
    _turn_trunks(env, 0.6)
    env.step(torch.zeros(6, 12))
    assert np.all(np.abs(env.commands[:, 2]) > 0.2)  # steering back
    ending = np.array([True, False, True, False, False, True])
    steps = env.episode_length_buf.numpy().copy()
    steps[ending] = env.max_episode_length - 1
    env.episode_length_buf = torch.from_numpy(steps)
    _, _, dones, extras = env.step(torch.zeros(6, 12))
    np.testing.assert_array_equal(dones.numpy(), ending)
    assert extras["time_outs"].numpy()[ending].all()
    np.testing.assert_allclose(env._target_heading[ending], _yaw(env)[ending], atol=1e-12)  # the new spawn's heading
    np.testing.assert_array_equal(env.commands[ending, 2], 0.0)
    assert np.all(np.abs(env.commands[~ending, 2]) > 0.2)  # the others still steer back to their old heading


def test_a_drawn_heading_target_asks_for_a_turn_toward_it_and_its_range_is_validated():
    from paloco_drake.heading import heading_hold_yaw_rate, wrap_angle

    commands = {"heading_hold_probability": 1.0, "heading_target_range": np.pi, "resampling_time": 0.04}
    env = _smoke(num_envs=300, spawn_random_yaw=True, commands=commands)
    spawn_yaw = _yaw(env)
    offsets = env._target_heading - spawn_yaw
    assert np.all(np.abs(offsets) <= np.pi)
    assert 1.6 < offsets.std() < 2.0  # uniform in +-pi: pi / sqrt(3) = 1.81; a target at the spawn heading gives 0
    np.testing.assert_allclose(env.commands[:, 2], heading_hold_yaw_rate(env._target_heading, spawn_yaw), atol=1e-12)
    assert 0.25 < np.mean(np.abs(env.commands[:, 2]) == 1.0) < 0.47  # offsets past 2 rad ask for the clip: 36 %
    for _ in range(env._command_resampling_steps):
        _, _, dones, _ = env.step(torch.zeros(300, 12))
    survivors = ~dones.numpy().astype(bool)
    assert survivors.mean() > 0.9
    redrawn = wrap_angle(env._target_heading - _yaw(env))[survivors]
    assert 1.6 < redrawn.std() < 2.0  # a redraw draws a target around the heading the world has then
    for bad in (-0.1, 3.2):
        with pytest.raises(ConfigError, match=r"heading_target_range.*\[0, pi\]"):
            _smoke(commands={"heading_hold_probability": 0.5, "heading_target_range": bad})


def _with_hit_heading(weight: float, **overrides) -> Go1MujocoEnv:
    weights = dict(load_env_config("smoke").rewards.weights) | {"hit_heading": weight}
    rewards = {"weights": weights, **overrides.pop("rewards", {})}
    return _smoke(rewards=rewards, **overrides)


def test_the_heading_a_kick_leaves_is_measured_against_the_commanded_turn_for_its_window_only():
    from paloco_drake.heading import wrap_angle

    # Kicks that only set a yaw rate, every 0.5 s; the term's window is 0.2 s (10 steps); a held 0.3 rad/s command.
    perturbation = {"kick_interval": 0.5, "kick_max_angular_velocity": (0.0, 0.0, 2.0)}
    env = _with_hit_heading(
        -1.0, num_envs=16, terrain={"mode": "flat"}, episode_length=5.0, perturbation=perturbation,
        rewards={"hit_heading_window": 0.2},
    )  # fmt: skip
    wz = 0.3
    env.hold_commands(np.tile([0.5, 0.0, wz], (16, 1)))
    window, dt = env._hit_heading_steps, env.dt
    assert window == 10
    reference, steps_left = np.zeros(16), np.zeros(16, dtype=int)
    ended = np.zeros(16, dtype=bool)
    largest_error = 0.0
    for _ in range(60):
        due = np.asarray(env.kick_clock.due())
        yaw_before = _yaw(env)
        reference, steps_left = np.where(due, yaw_before, reference), np.where(due, window, steps_left)
        _, _, dones, extras = env.step(torch.zeros(16, 12))
        reference = wrap_angle(reference + wz * dt)
        expected = np.where(steps_left > 0, wrap_angle(_yaw(env) - reference), 0.0)
        steps_left = np.maximum(steps_left - 1, 0)
        ended |= dones.numpy().astype(bool)
        kept = ~ended
        np.testing.assert_allclose(env.heading_error_since_hit[kept], expected[kept], atol=1e-9)
        np.testing.assert_allclose(
            extras["log"]["reward/hit_heading"], -1.0 * dt * np.mean(env.heading_error_since_hit**2), rtol=1e-9
        )
        largest_error = max(largest_error, float(np.max(np.abs(expected[kept]))))
        steps_left[dones.numpy().astype(bool)] = 0
    assert kept.mean() > 0.8
    assert largest_error > 0.05  # the kicks turned the trunks: the comparison above is not of zeros
    # Without a weight nothing is tracked or logged.
    env = _smoke(num_envs=4, terrain={"mode": "flat"}, perturbation=perturbation)
    for _ in range(30):
        _, _, _, extras = env.step(torch.zeros(4, 12))
        np.testing.assert_array_equal(env.heading_error_since_hit, 0.0)
    assert "reward/hit_heading" not in extras["log"]


def test_the_hit_heading_term_needs_kicks_and_a_positive_window():
    with pytest.raises(ConfigError, match=r"rewards.weights.hit_heading: needs kicks"):
        _with_hit_heading(-1.0, perturbation={"kick_interval": 0.0})
    with pytest.raises(ConfigError, match=r"hit_heading_window: must be positive"):
        _with_hit_heading(-1.0, rewards={"hit_heading_window": 0.0})
