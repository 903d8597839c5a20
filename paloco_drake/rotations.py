"""Batched rotation helpers on plain arrays (quaternions are [w, x, y, z], as in MuJoCo and Drake)."""

from __future__ import annotations

import numpy as np


def rotation_matrix_from_quaternion(quaternion_wxyz: np.ndarray) -> np.ndarray:
    """R_WB (..., 3, 3) from a unit quaternion q_WB (..., 4); the quaternion is normalized first."""
    q = np.asarray(quaternion_wxyz, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    R = np.empty(q.shape[:-1] + (3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - w * z)
    R[..., 0, 2] = 2 * (x * z + w * y)
    R[..., 1, 0] = 2 * (x * y + w * z)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - w * x)
    R[..., 2, 0] = 2 * (x * z - w * y)
    R[..., 2, 1] = 2 * (y * z + w * x)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def express_in_body(quaternion_WB_wxyz: np.ndarray, vector_W: np.ndarray) -> np.ndarray:
    """vector_B = R_WB^T vector_W, batched over leading axes."""
    R_WB = rotation_matrix_from_quaternion(quaternion_WB_wxyz)
    return np.einsum("...ji,...j->...i", R_WB, np.asarray(vector_W, dtype=float))


def express_in_world(quaternion_WB_wxyz: np.ndarray, vector_B: np.ndarray) -> np.ndarray:
    """vector_W = R_WB vector_B, batched over leading axes."""
    R_WB = rotation_matrix_from_quaternion(quaternion_WB_wxyz)
    return np.einsum("...ij,...j->...i", R_WB, np.asarray(vector_B, dtype=float))


def yaw_from_quaternion(quaternion_wxyz: np.ndarray) -> np.ndarray:
    """Heading angle (rad) of the body x axis projected on the world xy plane."""
    R = rotation_matrix_from_quaternion(quaternion_wxyz)
    return np.arctan2(R[..., 1, 0], R[..., 0, 0])
