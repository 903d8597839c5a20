"""Terrain for training: a grid of square tiles at rising difficulty, as one height map.

Tiles are laid out as in legged_gym: difficulty levels along world x (level l covers
x in [border + l * tile, border + (l + 1) * tile]), one terrain type per column along y.
Each tile has a flat platform in its centre where worlds spawn; tile edges are at height 0
so that neighbouring tiles meet without walls (stairs and slopes go up or down towards the
centre). The map is one MuJoCo height field shared by every world: the worlds are separate
simulations, so any number of them can stand on one tile, and a world that walks off its
tile walks onto the next one.

Heights are ``heights[iy, ix]`` at world point (ix * resolution, iy * resolution): rows along
y and columns along x, as MuJoCo's height-field data.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from paloco_drake.arrays import as_float, namespace
from training.env.config import TerrainCurriculumConfig

TERRAIN_TYPES: tuple[str, ...] = (
    "rough_flat",
    "smooth_slope",
    "rough_slope",
    "stairs_up",
    "stairs_down",
    "discrete_obstacles",
)


@dataclass(frozen=True)
class TerrainMap:
    heights: np.ndarray
    """m; (ny, nx) heights, row iy along y, column ix along x."""
    resolution: float
    """m; spacing of the height samples."""
    tile_centers_W: np.ndarray
    """m; (num_levels, num_columns, 2) world xy of each tile's centre."""
    column_types: tuple[str, ...]
    """Terrain type of each column."""

    @property
    def size_W(self) -> tuple[float, float]:
        """m; extent of the map along x and y (it starts at the world origin)."""
        ny, nx = self.heights.shape
        return (nx - 1) * self.resolution, (ny - 1) * self.resolution

    @property
    def num_levels(self) -> int:
        return self.tile_centers_W.shape[0]


def _level_value(bounds: tuple[float, float], difficulty: float) -> float:
    return bounds[0] + difficulty * (bounds[1] - bounds[0])


def _tile_coordinates(points_per_tile: int, resolution: float) -> tuple[np.ndarray, np.ndarray]:
    """Local (u, v) of a tile's samples, (n, n) each, indexed [iv, iu], tile centre at 0."""
    local = (np.arange(points_per_tile) - points_per_tile / 2.0) * resolution
    u, v = np.meshgrid(local, local, indexing="xy")
    return u, v


def _distance_outside_platform(u: np.ndarray, v: np.ndarray, platform_size: float) -> np.ndarray:
    return np.maximum(np.maximum(np.abs(u), np.abs(v)) - platform_size / 2.0, 0.0)


def rough_flat_tile(u, v, difficulty, config: TerrainCurriculumConfig, rng: np.random.Generator) -> np.ndarray:
    roughness = _level_value(config.roughness, difficulty)
    if config.roughness_resolution is None:
        return rng.uniform(-roughness, roughness, size=u.shape)
    # Random heights on a coarser grid over the tile, bilinear between them at the map's samples.
    spacing = config.roughness_resolution
    half = config.tile_size / 2.0
    count = int(np.ceil(config.tile_size / spacing)) + 1
    coarse = rng.uniform(-roughness, roughness, size=(count, count))  # [iv, iu]
    fu = np.clip((u + half) / spacing, 0.0, count - 1.000001)
    fv = np.clip((v + half) / spacing, 0.0, count - 1.000001)
    iu, iv = fu.astype(np.intp), fv.astype(np.intp)
    tu, tv = fu - iu, fv - iv
    return (coarse[iv, iu] * (1.0 - tu) + coarse[iv, iu + 1] * tu) * (1.0 - tv) + (
        coarse[iv + 1, iu] * (1.0 - tu) + coarse[iv + 1, iu + 1] * tu
    ) * tv


def smooth_slope_tile(u, v, difficulty, config: TerrainCurriculumConfig, rng: np.random.Generator) -> np.ndarray:
    """A pyramid, up or down towards the platform at random, rising slope m per m from the tile edge."""
    slope = _level_value(config.slope, difficulty)
    half = config.tile_size / 2.0
    distance_from_edge = np.minimum(half - np.maximum(np.abs(u), np.abs(v)), half - config.platform_size / 2.0)
    sign = 1.0 if rng.uniform() < 0.5 else -1.0
    return sign * slope * np.maximum(distance_from_edge, 0.0)


def rough_slope_tile(u, v, difficulty, config: TerrainCurriculumConfig, rng: np.random.Generator) -> np.ndarray:
    return smooth_slope_tile(u, v, difficulty, config, rng) + rough_flat_tile(u, v, difficulty, config, rng)


def _stairs(u, v, difficulty, config: TerrainCurriculumConfig) -> np.ndarray:
    """Steps of step_height every step_width from the tile edge in, up to the platform (edges at 0)."""
    step_height = _level_value(config.step_height, difficulty)
    half = config.tile_size / 2.0
    distance_from_edge = half - np.maximum(np.abs(u), np.abs(v))
    num_steps_to_platform = np.floor((half - config.platform_size / 2.0) / config.step_width)
    steps = np.minimum(np.floor(np.maximum(distance_from_edge, 0.0) / config.step_width), num_steps_to_platform)
    return step_height * steps


def stairs_up_tile(u, v, difficulty, config: TerrainCurriculumConfig, rng: np.random.Generator) -> np.ndarray:
    """The platform at the bottom of a pit: walking away from the spawn climbs the stairs."""
    return -_stairs(u, v, difficulty, config)


def stairs_down_tile(u, v, difficulty, config: TerrainCurriculumConfig, rng: np.random.Generator) -> np.ndarray:
    """The platform on top: walking away from the spawn descends the stairs."""
    return _stairs(u, v, difficulty, config)


def discrete_obstacles_tile(u, v, difficulty, config: TerrainCurriculumConfig, rng: np.random.Generator) -> np.ndarray:
    """Random rectangular blocks, raised or sunk, outside the platform (legged_gym's discrete obstacles)."""
    height = _level_value(config.obstacle_height, difficulty)
    heights = np.zeros(u.shape)
    half = config.tile_size / 2.0
    for _ in range(20):
        width_x, width_y = rng.uniform(0.5, 2.0, size=2)
        center_x, center_y = rng.uniform(-half, half, size=2)
        block = (np.abs(u - center_x) <= width_x / 2.0) & (np.abs(v - center_y) <= width_y / 2.0)
        heights[block] = rng.choice([-height, -height / 2.0, height / 2.0, height])
    heights[_distance_outside_platform(u, v, config.platform_size) <= 0.0] = 0.0
    return heights


TILE_GENERATORS: dict[str, Callable[..., np.ndarray]] = {
    "rough_flat": rough_flat_tile,
    "smooth_slope": smooth_slope_tile,
    "rough_slope": rough_slope_tile,
    "stairs_up": stairs_up_tile,
    "stairs_down": stairs_down_tile,
    "discrete_obstacles": discrete_obstacles_tile,
}


def column_types(config: TerrainCurriculumConfig) -> tuple[str, ...]:
    """Terrain type of each column: cumulative proportions over the columns, in TERRAIN_TYPES order."""
    unknown = sorted(set(config.proportions) - set(TERRAIN_TYPES))
    if unknown:
        raise ValueError(f"unknown terrain type {unknown[0]!r} in terrain.proportions; known: {TERRAIN_TYPES}")
    shares = np.array([max(config.proportions.get(kind, 0.0), 0.0) for kind in TERRAIN_TYPES])
    if shares.sum() <= 0.0:
        raise ValueError("terrain.proportions must give at least one type a positive share")
    cumulative = np.cumsum(shares / shares.sum())
    types = []
    for column in range(config.num_columns):
        position = (column + 0.5) / config.num_columns
        types.append(TERRAIN_TYPES[int(np.searchsorted(cumulative, position, side="right"))])
    return tuple(types)


def generate_terrain(config: TerrainCurriculumConfig, rng: np.random.Generator) -> TerrainMap:
    """The tile grid of a terrain config, with its random features drawn from rng."""
    resolution = config.horizontal_resolution
    points_per_tile = int(round(config.tile_size / resolution))
    border_points = int(round(config.border / resolution))
    nx = 2 * border_points + config.num_levels * points_per_tile + 1
    ny = 2 * border_points + config.num_columns * points_per_tile + 1
    heights = np.zeros((ny, nx))
    u, v = _tile_coordinates(points_per_tile, resolution)
    types = column_types(config)
    centers = np.zeros((config.num_levels, config.num_columns, 2))
    for level in range(config.num_levels):
        difficulty = level / max(config.num_levels - 1, 1)
        for column, kind in enumerate(types):
            x_start = border_points + level * points_per_tile
            y_start = border_points + column * points_per_tile
            heights[y_start : y_start + points_per_tile, x_start : x_start + points_per_tile] = TILE_GENERATORS[kind](
                u, v, difficulty, config, rng
            )
            centers[level, column] = (
                (x_start + points_per_tile / 2.0) * resolution,
                (y_start + points_per_tile / 2.0) * resolution,
            )
    return TerrainMap(heights=heights, resolution=resolution, tile_centers_W=centers, column_types=types)


@dataclass(frozen=True)
class TerrainBox:
    """A box geom standing on the map (TerrainCurriculumConfig.stair_risers 'box')."""

    center_W: tuple[float, float, float]
    """m; world position of the box's centre."""
    half_size: tuple[float, float, float]
    """m; half extents along world x, y, z."""


def stair_boxes(terrain: TerrainMap, config: TerrainCurriculumConfig) -> list[TerrainBox]:
    """Boxes that give every stairs tile of the map vertical risers: one square ring of four boxes per step (one
    square for a stairs_down tile's platform), its top at the step's height.

    The height field's riser is a ramp between the last sample of one step and the first of the next. The box of
    the higher step reaches one sample past its own edge, over that ramp, so its face stands where the ramp
    starts: up to one sample in front of the height field's riser. Each box reaches down to below the tile's
    lowest point, so no gap opens under a face. Heights are read from the map (sample_heights at each step's
    middle), so the boxes are the map's steps whatever the tile's level."""
    if "stairs_up" not in terrain.column_types and "stairs_down" not in terrain.column_types:
        return []
    half = config.tile_size / 2.0
    width, resolution = config.step_width, terrain.resolution
    num_steps = int(np.floor((half - config.platform_size / 2.0) / width))
    boxes: list[TerrainBox] = []
    for level in range(terrain.num_levels):
        for column, kind in enumerate(terrain.column_types):
            if kind not in ("stairs_up", "stairs_down"):
                continue
            center = terrain.tile_centers_W[level, column]
            # Step k spans distances [k w, (k + 1) w) from the tile's edge (the platform, k = num_steps, the rest).
            middles = np.array([half - (k + 0.5) * width for k in range(num_steps)] + [0.0])
            step_heights = sample_heights(terrain, center + np.stack([np.zeros_like(middles), -middles], axis=-1))
            bottom = float(step_heights.min()) - 0.05
            for k in range(num_steps + 1):
                inner, outer = (k + 1) * width, k * width  # distances from the edge
                if kind == "stairs_up":  # step k is above step k + 1: it reaches over the ramp inwards
                    if k == num_steps:
                        continue  # the pit's floor is the height field's
                    inner += resolution
                else:  # step k is above step k - 1: it reaches over the ramp outwards
                    if k == 0:
                        continue  # the tile's edge, level with the border
                    outer -= resolution
                a_out, a_in = half - outer, max(half - inner, 0.0) if k < num_steps else 0.0
                top = float(step_heights[k])
                z_center, z_half = 0.5 * (top + bottom), 0.5 * (top - bottom)
                if a_in == 0.0:
                    boxes.append(TerrainBox((center[0], center[1], z_center), (a_out, a_out, z_half)))
                    continue
                strip = 0.5 * (a_out - a_in)
                for sign in (-1.0, 1.0):  # the strips along x (at +-y), then those along y (at +-x)
                    y = center[1] + sign * 0.5 * (a_out + a_in)
                    boxes.append(TerrainBox((center[0], y, z_center), (a_out, strip, z_half)))
                    x = center[0] + sign * 0.5 * (a_out + a_in)
                    boxes.append(TerrainBox((x, center[1], z_center), (strip, a_in, z_half)))
    return boxes


def sample_heights(terrain: TerrainMap, points_W: np.ndarray, heights: np.ndarray | None = None) -> np.ndarray:
    """m; terrain height at world xy points (..., 2), bilinear between samples; the edge value outside the map.

    Points may be a torch tensor (paloco_drake.arrays); heights: terrain.heights as an array of the points' kind
    and device (the env keeps one), else terrain.heights is converted at each call."""
    xp = namespace(points_W)
    points_W = as_float(points_W, xp)
    if heights is None:
        heights = terrain.heights if xp is np else as_float(terrain.heights, xp, points_W)
    # A world whose simulation blew up has non-finite points: they read the origin's height, not an index from NaN.
    points_W = xp.where(xp.isfinite(points_W), points_W, 0.0)
    ny, nx = terrain.heights.shape
    fx = xp.clip(points_W[..., 0] / terrain.resolution, min=0.0, max=nx - 1.000001)
    fy = xp.clip(points_W[..., 1] / terrain.resolution, min=0.0, max=ny - 1.000001)
    # The cells' indices clipped too: in float32, nx - 1.000001 rounds to nx - 1 on a large map.
    ix = xp.clip(xp.astype(fx, xp.int64), max=nx - 2)
    iy = xp.clip(xp.astype(fy, xp.int64), max=ny - 2)
    tx, ty = fx - ix, fy - iy
    flat = xp.reshape(heights, (-1,))
    index = iy * nx + ix
    h00, h01 = flat[index], flat[index + 1]
    h10, h11 = flat[index + nx], flat[index + nx + 1]
    return (h00 * (1.0 - tx) + h01 * tx) * (1.0 - ty) + (h10 * (1.0 - tx) + h11 * tx) * ty


def update_terrain_levels(
    levels: np.ndarray,
    timed_out: np.ndarray,
    terminated: np.ndarray,
    episode_tracking: np.ndarray,
    config: TerrainCurriculumConfig,
    rng: np.random.Generator,
    pushed: np.ndarray | None = None,
) -> np.ndarray:
    """New levels of worlds that finished an episode (the paper's promote / demote rule).

    A world that lasted to the time limit with mean tracking above promote_tracking moves up; one that
    fell or tracked below demote_tracking moves down (not below 0); others stay. A world promoted past
    the hardest level goes to a random level, so that solved worlds keep covering the map (legged_gym).
    With config.keep_level_after_pushed_falls, a world that fell while pushed (pushed: its episode's constant
    force acted at the fall) stays.
    """
    promote = timed_out & (episode_tracking >= config.promote_tracking)
    demote = ~promote & (terminated | (episode_tracking < config.demote_tracking))
    if config.keep_level_after_pushed_falls and pushed is not None:
        demote &= ~(terminated & pushed)
    xp = namespace(levels)
    new_levels = levels + xp.astype(promote, levels.dtype) - xp.astype(demote, levels.dtype)
    beyond = new_levels >= config.num_levels
    # A draw for every world and a select: counting the worlds beyond first would wait for the device.
    new_levels = xp.where(beyond, rng.integers(0, config.num_levels, size=levels.shape[0]), new_levels)
    return xp.clip(new_levels, min=0)
