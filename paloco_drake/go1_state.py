"""The Go1's state as named quantities, and conversion from and to MuJoCo's qpos / qvel.

Conventions differ between the two simulators, which is why this is one place:
- MuJoCo (free joint): qpos = [p_WB (3), q_WB (w x y z), joints], qvel = [v_WB_W (3), w_WB_B (3), joint rates];
- Drake (quaternion floating joint): q = [q_WB (w x y z), p_WB (3), joints], v = [w_WB_W, v_WB_W, joint rates]
  the Drake indices are found by joint name (``Go1StateIndexing``, made by ``paloco_drake.scene``), never assumed.

Both conventions live here and nowhere else (numpy only: the MuJoCo env imports this without pydrake).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from paloco_drake.rotations import express_in_body, express_in_world


@dataclass(frozen=True)
class Go1State:
    """Floating base and joint state of one Go1 (joint order of the constants)."""

    quaternion_WB: np.ndarray
    """Trunk orientation, w x y z."""
    p_WB: np.ndarray
    """m; trunk frame origin in the world."""
    w_WB_W: np.ndarray
    """rad/s; trunk angular velocity, world frame."""
    v_WB_W: np.ndarray
    """m/s; velocity of the trunk frame origin, world frame."""
    joint_positions: np.ndarray
    """rad."""
    joint_velocities: np.ndarray
    """rad/s."""


def go1_state_from_mujoco(
    qpos: np.ndarray, qvel: np.ndarray, joint_qpos_indices: np.ndarray, joint_dof_indices: np.ndarray
) -> Go1State:
    """A Go1State from MuJoCo's qpos and qvel (the free joint first)."""
    quaternion = np.array(qpos[3:7], dtype=float)
    return Go1State(
        quaternion_WB=quaternion,
        p_WB=np.array(qpos[0:3], dtype=float),
        w_WB_W=express_in_world(quaternion, qvel[3:6]),
        v_WB_W=np.array(qvel[0:3], dtype=float),
        joint_positions=np.asarray(qpos[joint_qpos_indices], dtype=float),
        joint_velocities=np.asarray(qvel[joint_dof_indices], dtype=float),
    )


def mujoco_qpos_qvel(
    state: Go1State, nq: int, nv: int, joint_qpos_indices: np.ndarray, joint_dof_indices: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """MuJoCo's (qpos, qvel) for a Go1State."""
    qpos, qvel = np.zeros(nq), np.zeros(nv)
    qpos[0:3] = state.p_WB
    qpos[3:7] = state.quaternion_WB
    qpos[joint_qpos_indices] = state.joint_positions
    qvel[0:3] = state.v_WB_W
    qvel[3:6] = express_in_body(state.quaternion_WB, state.w_WB_W)
    qvel[joint_dof_indices] = state.joint_velocities
    return qpos, qvel


@dataclass(frozen=True)
class Go1StateIndexing:
    """Where the Go1's quantities sit in a Drake state vector x = [q, v] (found by name, see paloco_drake.scene).

    The vector is the Go1 model instance's own state (``plant.get_state_output_port(go1_instance)``,
    37 entries), so other models in the same plant never shift these indices.
    """

    num_positions: int
    num_velocities: int
    quaternion: np.ndarray
    """Indices of q_WB (w x y z) in x."""
    position: np.ndarray
    """Indices of p_WB in x."""
    angular_velocity: np.ndarray
    """Indices of w_WB_W in x."""
    linear_velocity: np.ndarray
    """Indices of v_WB_W in x."""
    joint_positions: np.ndarray
    """Indices of the 12 joint angles in x, joint order."""
    joint_velocities: np.ndarray
    """Indices of the 12 joint rates in x, joint order."""

    @property
    def state_size(self) -> int:
        return self.num_positions + self.num_velocities


def decode_state(x: np.ndarray, indexing: Go1StateIndexing) -> Go1State:
    """Split a Drake state vector of the Go1 into its named quantities."""
    x = np.asarray(x)
    return Go1State(
        quaternion_WB=x[indexing.quaternion],
        p_WB=x[indexing.position],
        w_WB_W=x[indexing.angular_velocity],
        v_WB_W=x[indexing.linear_velocity],
        joint_positions=x[indexing.joint_positions],
        joint_velocities=x[indexing.joint_velocities],
    )


def encode_state(state: Go1State, indexing: Go1StateIndexing) -> np.ndarray:
    """The Drake state vector of a Go1State (inverse of decode_state)."""
    x = np.zeros(indexing.state_size)
    x[indexing.quaternion] = state.quaternion_WB
    x[indexing.position] = state.p_WB
    x[indexing.angular_velocity] = state.w_WB_W
    x[indexing.linear_velocity] = state.v_WB_W
    x[indexing.joint_positions] = state.joint_positions
    x[indexing.joint_velocities] = state.joint_velocities
    return x
