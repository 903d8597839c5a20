"""The Go1's state as named quantities, and conversion from and to MuJoCo's qpos / qvel.

Conventions differ between the two simulators, which is why this is one place:
- MuJoCo (free joint): qpos = [p_WB (3), q_WB (w x y z), joints], qvel = [v_WB_W (3), w_WB_B (3), joint rates];
- Drake (quaternion floating joint): q = [q_WB (w x y z), p_WB (3), joints], v = [w_WB_W, v_WB_W, joint rates]
  (see paloco_drake.scene for the Drake side).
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
