"""The MuJoCo stairs walk: worlds spawn in a stairs pit and count as at the top only past its last riser."""

import numpy as np
import pytest

from paloco_drake.policies import load_policy
from training.env.config import load_env_config
from training.env.terrain import generate_terrain, sample_heights
from training.evaluation.protocols import (
    STAIRS_TOP_MARGIN_M,
    evaluate,
    evaluation_env_config,
    stairs_env_config,
    stairs_top_x,
)


def _stairs_config(step_height: float, num_envs: int = 2, duration: float = 2.0):
    base = evaluation_env_config(load_env_config("smoke"), num_envs, duration, (1.0, 0.0, 0.0), 1)
    return stairs_env_config(base, step_height)


def test_the_top_is_past_the_last_riser_of_a_pit_of_steps():
    config = _stairs_config(0.05)
    terrain = generate_terrain(config.terrain, np.random.default_rng(0))
    top_x = stairs_top_x(config, terrain)
    center = terrain.tile_centers_W[0, 0]
    steps = int((config.terrain.tile_size - config.terrain.platform_size) / 2.0 // config.terrain.step_width)
    assert sample_heights(terrain, center) == pytest.approx(-0.05 * steps)  # the spawn platform, at the pit's bottom
    last_riser_x = top_x - STAIRS_TOP_MARGIN_M
    assert sample_heights(terrain, [last_riser_x - 0.15, center[1]]) == pytest.approx(-0.05)  # the last tread below
    for beyond in (0.15, STAIRS_TOP_MARGIN_M, STAIRS_TOP_MARGIN_M + 1.0):  # the top tread, then the flat border
        assert sample_heights(terrain, [last_riser_x + beyond, center[1]]) == pytest.approx(0.0)


def test_a_robot_that_stands_in_the_pit_does_not_reach_the_top():
    figures = evaluate(load_policy("default_pose"), _stairs_config(0.05), settle=0.5, stairs=True)
    assert figures["survival_rate"] == 1.0 and figures["reached_top_rate"] == 0.0
    assert figures["step_height"] == 0.05


def test_a_world_past_the_last_riser_counts_as_at_the_top(monkeypatch):
    """The rule itself, with the trunk moved beyond the top: a world that is there upright at the end counts."""
    from training.env.go1_env import Go1MujocoEnv

    original = Go1MujocoEnv.robot_quantities

    def beyond_the_top(env):
        quantities = original(env)
        quantities.p_WB[:, 0] = stairs_top_x(env.cfg, env.terrain_map) + 0.01
        return quantities

    monkeypatch.setattr(Go1MujocoEnv, "robot_quantities", beyond_the_top)
    figures = evaluate(load_policy("default_pose"), _stairs_config(0.05), settle=0.5, stairs=True)
    assert figures["reached_top_rate"] == 1.0


def test_an_impossible_step_height_is_refused():
    with pytest.raises(ValueError, match="stairs step height"):
        _stairs_config(0.0)


def _surface_heights(risers: str, points_W: np.ndarray) -> np.ndarray:
    """m; the MuJoCo model's top surface under each xy point (a ray cast down), on a stairs pit of 5 cm steps."""
    import mujoco

    from training.env.model import build_training_model
    from training.env.terrain import stair_boxes

    config = stairs_env_config(
        evaluation_env_config(load_env_config("smoke"), 1, 1.0, (1.0, 0.0, 0.0), 1), 0.05, risers
    )
    terrain = generate_terrain(config.terrain, np.random.default_rng(0))
    boxes = stair_boxes(terrain, config.terrain) if risers == "box" else []
    model = build_training_model(config.physics, terrain, boxes).model
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    geom = np.zeros(1, dtype=np.int32)
    heights = []
    for x, y in points_W:
        # Only the static terrain (body 0's geoms: the height field and the boxes); the robot is excluded.
        distance = mujoco.mj_ray(model, data, np.array([x, y, 2.0]), np.array([0.0, 0.0, -1.0]), None, 1, 1, geom)
        heights.append(2.0 - distance)
    return np.array(heights), terrain, config


@pytest.mark.parametrize("risers", ["ramp", "box"])
def test_box_risers_are_vertical_faces_on_the_maps_steps(risers):
    """Across the pit's last riser (walking out along +x) at 1 mm, from one tread's middle to the next's: the height
    field's riser is a ramp one map sample wide; the boxes' is a face, within one sample in front of it, and the
    treads on either side are the map's."""
    probe, terrain, config = _surface_heights(risers, np.zeros((1, 2)))
    center = terrain.tile_centers_W[0, 0]
    last_riser_x = stairs_top_x(config, terrain) - STAIRS_TOP_MARGIN_M
    half_tread = 0.5 * config.terrain.step_width
    x = np.arange(last_riser_x - half_tread, last_riser_x + half_tread, 0.001)  # tread middle to tread middle
    heights, _, _ = _surface_heights(risers, np.stack([x, np.full_like(x, center[1])], axis=-1))
    assert heights[0] == pytest.approx(-0.05, abs=1e-6) and heights[-1] == pytest.approx(0.0, abs=1e-6)
    between = (heights > -0.05 + 1e-4) & (heights < -1e-4)  # samples on a slope between the two treads
    if risers == "ramp":
        assert between.sum() >= 0.8 * terrain.resolution / 0.001
    else:
        assert not between.any()
        face_x = x[np.argmax(heights > -0.025)]
        ramp_start_x = last_riser_x - terrain.resolution
        assert ramp_start_x - 0.002 <= face_x <= last_riser_x + 0.002


def test_box_risers_of_a_stairs_down_tile_face_outwards_and_cover_its_platform():
    """A stairs_down tile (its platform on top): walking out along +x from the platform steps down. With boxes,
    every step down is a face (the higher step's box reaches one sample over the ramp, outwards), the treads are
    the map's, and the platform is one box at the top step's height."""
    import mujoco

    from training.env.config import PhysicsConfig, TerrainCurriculumConfig
    from training.env.model import build_training_model
    from training.env.terrain import stair_boxes

    config = TerrainCurriculumConfig(
        mode="curriculum",
        num_levels=1,
        num_columns=1,
        max_initial_level=0,
        proportions={"stairs_down": 1.0},
        step_height=(0.05, 0.05),
        horizontal_resolution=0.025,
        stair_risers="box",
    )
    terrain = generate_terrain(config, np.random.default_rng(0))
    boxes = stair_boxes(terrain, config)
    model = build_training_model(PhysicsConfig(), terrain, boxes).model
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    center = terrain.tile_centers_W[0, 0]
    x = np.arange(center[0], center[0] + config.tile_size / 2.0, 0.001)
    geom = np.zeros(1, dtype=np.int32)
    heights = np.array(
        [
            2.0 - mujoco.mj_ray(model, data, np.array([xi, center[1], 2.0]), np.array([0, 0, -1.0]), None, 1, 1, geom)
            for xi in x
        ]
    )
    steps = int((config.tile_size - config.platform_size) / 2.0 // config.step_width)
    assert heights[0] == pytest.approx(0.05 * steps, abs=1e-6)  # the platform, on top
    assert heights[-1] == pytest.approx(0.0, abs=1e-6)  # the tile's edge, level with the border
    levels = np.round(heights / 0.05, 6)
    assert np.all(np.isclose(levels, np.round(levels), atol=1e-6))  # no sample on a slope: every riser is a face
    assert np.all(np.diff(heights) <= 1e-9)  # down, step by step, to the edge
    assert len(np.unique(np.round(levels))) == steps + 1
