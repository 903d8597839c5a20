"""The terrain of a Drake scene as data: boxes, an inclined ground, stairs, and the surface height below a point.

Below both the systems (``systems/privileged_observation.py`` reads the terrain's height and normal) and the
modules that compose a scene (``scene.py`` adds this terrain to a plant; ``scenarios.py`` names it), so that a
LeafSystem depends on nothing that composes it. ``paloco_drake.scene`` re-exports these names.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.math import RollPitchYaw

__all__ = ["SceneTerrain", "TerrainBox", "stairs", "terrain_height_and_normal"]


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
class SceneTerrain:
    """The terrain of a Drake scene: the ground (possibly inclined) and boxes on it.

    (The MuJoCo training env has its own, different ``TerrainConfig`` of generated tiles.)
    """

    ground_friction: float = 1.0
    """Effective robot-ground friction coefficient."""
    ground_pitch: float = 0.0
    """rad; inclination of the ground about the world y axis (positive: uphill towards +x)."""
    boxes: tuple[TerrainBox, ...] = ()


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


def terrain_height_and_normal(terrain: SceneTerrain, p_W_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The terrain's surface height (m) and upward unit normal (world frame) below world points (..., 2).

    The highest surface a vertical ray meets: the (possibly inclined) ground, or the top of a
    box. Boxes may be oriented in any way (a ray-box slab test in each box's frame).
    """
    p_W_xy = np.asarray(p_W_xy, dtype=float)
    leading = p_W_xy.shape[:-1]
    points = p_W_xy.reshape(-1, 2)
    pitch = terrain.ground_pitch
    height = points[:, 0] * np.tan(pitch)
    normal = np.tile([-np.sin(pitch), 0.0, np.cos(pitch)], (points.shape[0], 1))
    ray_top = 1.0e3  # m; the rays start far above any terrain
    for box in terrain.boxes:
        R_WX = RollPitchYaw(*box.rpy).ToRotationMatrix().matrix()
        half = 0.5 * np.asarray(box.size, dtype=float)
        origin_X = (np.column_stack([points, np.full(points.shape[0], ray_top)]) - np.asarray(box.position)) @ R_WX
        direction_X = R_WX.T @ np.array([0.0, 0.0, -1.0])
        with np.errstate(divide="ignore", invalid="ignore"):
            t_low = (-half - origin_X) / direction_X
            t_high = (half - origin_X) / direction_X
        t_near = np.where(
            direction_X == 0.0, np.where(np.abs(origin_X) <= half, -np.inf, np.inf), np.minimum(t_low, t_high)
        )
        t_far = np.where(
            direction_X == 0.0, np.where(np.abs(origin_X) <= half, np.inf, -np.inf), np.maximum(t_low, t_high)
        )
        entry = np.max(t_near, axis=1)
        hit = (entry <= np.min(t_far, axis=1)) & np.isfinite(entry)
        box_height = ray_top - entry
        higher = hit & (box_height > height)
        if np.any(higher):
            axis = np.argmax(t_near[higher], axis=1)
            sign = -np.sign(direction_X[axis])  # the entry face faces against the ray
            face_normal_X = np.zeros((axis.size, 3))
            face_normal_X[np.arange(axis.size), axis] = sign
            height[higher] = box_height[higher]
            normal[higher] = face_normal_X @ R_WX.T
    return height.reshape(leading), normal.reshape(leading + (3,))
