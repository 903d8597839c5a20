"""Batched rotation helpers on plain arrays (quaternions are [w, x, y, z], as in MuJoCo and Drake).

numpy arrays or torch tensors (paloco_drake.arrays): a result is of its inputs' kind, device and float precision.
"""

from __future__ import annotations

import numpy as np

from paloco_drake.arrays import as_float, device, namespace


def rotation_matrix_from_quaternion(quaternion_wxyz: np.ndarray) -> np.ndarray:
    """R_WB (..., 3, 3) from a unit quaternion q_WB (..., 4); the quaternion is normalized first."""
    xp = namespace(quaternion_wxyz)
    q = as_float(quaternion_wxyz, xp)
    q = q / xp.linalg.vector_norm(q, axis=-1, keepdims=True)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    R = xp.empty((*q.shape[:-1], 3, 3), dtype=q.dtype, device=device(q))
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


def rotate_transposed(R: np.ndarray, vector: np.ndarray) -> np.ndarray:
    """R^T v, batched over leading axes: R (..., 3, 3), v (..., 3) (a world vector into the body frame)."""
    xp = namespace(R, vector)
    # v^T R as a row: a batched matrix product (numpy's is faster here than einsum or a sum of products).
    return (as_float(vector, xp, R)[..., None, :] @ R)[..., 0, :]


def rotate(R: np.ndarray, vector: np.ndarray) -> np.ndarray:
    """R v, batched over leading axes: R (..., 3, 3), v (..., 3) (a body vector into the world frame)."""
    xp = namespace(R, vector)
    return (R @ as_float(vector, xp, R)[..., :, None])[..., 0]


def express_in_body(quaternion_WB_wxyz: np.ndarray, vector_W: np.ndarray) -> np.ndarray:
    """vector_B = R_WB^T vector_W, batched over leading axes."""
    return rotate_transposed(rotation_matrix_from_quaternion(quaternion_WB_wxyz), vector_W)


def express_in_world(quaternion_WB_wxyz: np.ndarray, vector_B: np.ndarray) -> np.ndarray:
    """vector_W = R_WB vector_B, batched over leading axes."""
    return rotate(rotation_matrix_from_quaternion(quaternion_WB_wxyz), vector_B)


def yaw_from_rotation_matrix(R: np.ndarray) -> np.ndarray:
    """Heading angle (rad) of the body x axis projected on the world xy plane, from R_WB (..., 3, 3)."""
    xp = namespace(R)
    return xp.atan2(R[..., 1, 0], R[..., 0, 0])


def yaw_from_quaternion(quaternion_wxyz: np.ndarray) -> np.ndarray:
    """Heading angle (rad) of the body x axis projected on the world xy plane."""
    return yaw_from_rotation_matrix(rotation_matrix_from_quaternion(quaternion_wxyz))
