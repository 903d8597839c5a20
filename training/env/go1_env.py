"""The batched MuJoCo training env of PA-LOCO: N Go1 worlds behind rsl_rl's VecEnv.

How a step flows (no Python per physics step, no Python loop over worlds):

1. actions (N, 12) -> q* = paloco_drake.action.joint_targets_from_action(a), written into the
   batch's ctrl rows; the perturbation force (world frame, at the trunk COM) into xfrc_applied;
   due kicks set the trunk's angular velocity in qvel (and, if configured, change its horizontal velocity).
2. One ``mujoco.batch.Batch.step(nstep=decimation)`` call steps every world 4 physics steps
   on the batch's thread pool. State (qpos, qvel, ctrl, xfrc_applied, warm start) lives in the
   batch's state rows and is read and written in place as numpy views.
3. Observations, rewards, terminations and resets are numpy over (N, ...) arrays: o_t via
   paloco_drake.observation, F_t / T_t / S_t via paloco_drake.privileged, rewards via
   training.env.rewards; float32 torch tensors are made once at the end, in a TensorDict.

Memory per world: one state row (170 doubles), a sensordata row (61), the model fields it
randomizes, expanded per world (whole fields: trunk mass, COM and the ground's friction, plus
what set_const derives from them; about 1 kB) and the env's buffers, dominated by the history
ring (4 x 50 x 45 float32, 36 kB). The model, its height field (the whole terrain map, shared)
and one MjData per thread are stored once; 4096 worlds ran in a 0.6 GB process. (``mujoco.rollout``
instead takes one MjModel per world, each with its own copy of the height field, and copies
every state in and out of each call; on this machine the
batch is also faster, see training/bench_env.py.)
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import mujoco
import mujoco.batch
import numpy as np
import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from paloco_drake import privileged
from paloco_drake.action import joint_targets_from_action
from paloco_drake.go1_state import Go1State, mujoco_qpos_qvel
from paloco_drake.models.go1 import constants
from paloco_drake.observation import (
    HISTORY_LENGTH,
    OBSERVATION_SIZE,
    OBSERVATION_SLICES,
    add_observation_noise,
    proprioceptive_observation,
)
from paloco_drake.rotations import rotation_matrix_from_quaternion
from training.env import perturbation
from training.env.config import EnvConfig
from training.env.model import TrainingModel, build_training_model
from training.env.randomization import NominalParameters, WorldParameters, randomize, replace_rows
from training.env.rewards import RewardInputs, RewardParameters, check_reward_weights, compute_rewards
from training.env.terrain import TerrainMap, generate_terrain, sample_heights, update_terrain_levels

OBSERVATION_GROUPS = ("policy", "history", "force", "terrain", "state", "critic")
CRITIC_OBSERVATION_SIZE = (
    OBSERVATION_SIZE
    + privileged.FORCE_OBSERVATION_SIZE
    + privileged.STATE_OBSERVATION_SIZE
    + privileged.TERRAIN_OBSERVATION_SIZE
)
HISTORY_BUFFER_FACTOR = 4
"""The history buffer holds this many histories' worth of slots, so that a returned H_t stays intact for
(factor - 3) * 50 further steps (rsl_rl copies observations one step later, after env.step)."""
FOOT_DUTY_AVERAGE_AT_RESET = 0.5
"""A trot's duty factor: a world starts with no penalty history for either extreme."""
TIMING_SECTIONS = ("actions", "physics", "state", "rewards", "resets", "observations")


@dataclass
class RobotQuantities:
    """What one step reads from the batch, as (N, ...) arrays (copies, safe across steps)."""

    p_WB: np.ndarray
    quaternion_WB: np.ndarray
    R_WB: np.ndarray
    v_WB_B: np.ndarray
    w_WB_B: np.ndarray
    joint_positions: np.ndarray
    joint_velocities: np.ndarray
    foot_force_W: np.ndarray
    """(N, 4, 3) N; contact force on each foot."""
    p_WF: np.ndarray
    """(N, 4, 3) m; foot sphere centres."""
    v_WF: np.ndarray
    """(N, 4, 3) m/s; foot sphere centre velocities."""
    w_WF: np.ndarray
    """(N, 4, 3) rad/s; foot (calf body) angular velocities."""
    thigh_contact: np.ndarray
    calf_contact: np.ndarray
    trunk_contact: np.ndarray
    joint_torques: np.ndarray


class Go1MujocoEnv(VecEnv):
    """rsl_rl VecEnv over config.num_envs Go1 worlds in MuJoCo; observation groups as OBSERVATION_GROUPS.

    Groups: ``policy`` o_t (45, with noise), ``history`` H_t (50 x 45, noisy o_t, oldest first),
    ``force`` F_t (30, with its +-2 N noise), ``terrain`` T_t (187, with height noise), ``state`` S_t (28)
    and ``critic`` (o_t, F_t, S_t, T_t) without noise (290). ``extras["time_outs"]`` marks worlds reset by
    the time limit (or by a curriculum stage change), ``extras["log"]`` holds ``reward/<name>`` (the mean
    weighted term of the step) and curriculum figures.
    """

    def __init__(
        self,
        config: EnvConfig,
        device: str | torch.device = "cpu",
        observation_groups: tuple[str, ...] = OBSERVATION_GROUPS,
    ):
        """observation_groups: the groups returned (rsl_rl's storage copies every returned group at every
        step, so a stage that does not read H_t should leave out ``history``, 9 kB per world and step)."""
        check_reward_weights(config.rewards.weights)
        unknown_groups = sorted(set(observation_groups) - set(OBSERVATION_GROUPS))
        if unknown_groups:
            raise ValueError(f"unknown observation groups {unknown_groups}; known: {OBSERVATION_GROUPS}")
        self.observation_groups = tuple(observation_groups)
        if config.terrain.mode not in ("flat", "curriculum", "flat_then_curriculum"):
            raise ValueError(
                f"terrain.mode must be 'flat', 'curriculum' or 'flat_then_curriculum', got {config.terrain.mode!r}"
            )
        self.cfg = config
        self.num_envs = config.num_envs
        self.num_actions = constants.NUM_JOINTS
        self.max_episode_length = config.max_episode_steps
        self.device = torch.device(device)
        self.episode_length_buf = torch.zeros(self.num_envs, dtype=torch.long)
        self.dt = config.policy_time_step
        self.timing = dict.fromkeys(TIMING_SECTIONS, 0.0)
        """s spent per section of step() since construction (or the last reset_timing())."""
        self.timing_steps = 0

        self._rng = np.random.default_rng(config.seed)
        self._reward_parameters = RewardParameters(
            policy_time_step=self.dt,
            tracking_sigma=config.rewards.tracking_sigma,
            base_height_target=config.rewards.base_height_target,
            feet_air_time_target=config.rewards.feet_air_time_target,
            foot_end_sigma=config.rewards.foot_end_sigma,
            soft_dof_pos_limit=config.rewards.soft_dof_pos_limit,
            duty_factor_floor=config.rewards.duty_factor_floor,
        )
        self._terrain_map: TerrainMap | None = None
        if config.terrain.mode != "flat":
            self._terrain_map = generate_terrain(config.terrain, self._rng)
        self.terrain_active = config.terrain.mode == "curriculum"

        N = self.num_envs
        self.terrain_levels = self._rng.integers(0, config.terrain.max_initial_level + 1, size=N)
        self.terrain_columns = np.arange(N) % config.terrain.num_columns
        self.max_force_xy = config.perturbation.max_force_xy_start
        self._build_batch()
        self.nominal = NominalParameters.from_model(self.training_model.model, self.training_model.trunk_body)
        self.world_parameters = randomize(self.nominal, self._rng, config.domain_randomization, N)
        self._apply_world_parameters(np.arange(N))

        self.commands = np.zeros((N, 3))
        self.actions = np.zeros((N, constants.NUM_JOINTS))
        self.last_joint_velocities = np.zeros((N, constants.NUM_JOINTS))
        self.episode_forces_W = np.zeros((N, 3))
        self.applied_force_W = np.zeros((N, 3))
        self.force_history_B = np.zeros((N, privileged.FORCE_HISTORY_LENGTH, 3))
        self.feet_air_time = np.zeros((N, constants.NUM_LEGS))
        self.foot_duty_average = np.full((N, constants.NUM_LEGS), FOOT_DUTY_AVERAGE_AT_RESET)
        self.last_foot_contact = np.zeros((N, constants.NUM_LEGS), dtype=bool)
        self.origins_W = np.zeros((N, 3))
        self.episode_tracking_sum = np.zeros(N)
        self.episode_step_count = np.zeros(N, dtype=np.int64)
        """Policy steps since each world's reset (episode_length_buf may start at a random phase)."""
        self._steps_since_curriculum_check = 0
        # Curricula decide on every episode that ended since their last check, not on one step's few.
        self._interval_tracking_sum = 0.0
        self._interval_episodes = 0
        self._global_step = 0
        # H_t lives in a longer buffer and is returned as a window view of it (see _push_history).
        self._history_buffer = torch.zeros((N, HISTORY_BUFFER_FACTOR * HISTORY_LENGTH, OBSERVATION_SIZE))
        self._history_end = HISTORY_LENGTH
        self._kick_interval_steps = int(round(config.perturbation.kick_interval / self.dt))
        # Kicks run on a clock of their own with a random phase per world, so that they neither line up
        # across worlds nor fall at the same point of every episode (e.g. always inside the force window).
        self._kick_phase = self._rng.integers(0, max(self._kick_interval_steps, 1), size=N)
        self._command_resampling_steps = max(int(round(config.commands.resampling_time / self.dt)), 1)
        self._curriculum_interval_steps = max(int(round(config.perturbation.curriculum_interval / self.dt)), 1)

        self._reset_worlds(np.arange(N))
        self._observations = self._compute_observations(np.arange(N))

    # ----------------------------------------------------------------------------------------------
    # The batch

    def _build_batch(self) -> None:
        terrain = self._terrain_map if self.terrain_active else None
        self.training_model: TrainingModel = build_training_model(self.cfg.physics, terrain)
        self._kinematics_data: mujoco.MjData | None = None
        model = self.training_model.model
        self.batch = mujoco.batch.Batch(model, self.num_envs, nthread=self.cfg.physics.num_threads)
        # Views into the batch's state rows (writes are the next step's state) and its outputs.
        self._qpos = self.batch.bind("qpos")
        self._qvel = self.batch.bind("qvel")
        self._ctrl = self.batch.bind("ctrl")
        self._xfrc_applied = self.batch.bind("xfrc_applied")
        self._sensordata = self.batch.bind("sensordata")
        self._warnings_seen = np.array(self.batch.warning[:, :, 1])
        self._body_mass = self.batch.expand("body_mass")
        self._body_ipos = self.batch.expand("body_ipos")
        self._geom_friction = self.batch.expand("geom_friction")
        data = mujoco.MjData(model)
        data.ctrl[self.training_model.actuators] = constants.DEFAULT_JOINT_ANGLES
        integration = mujoco.mjtState.mjSTATE_INTEGRATION
        self._initial_state = np.empty(mujoco.mj_stateSize(model, integration))
        mujoco.mj_getState(model, data, self._initial_state, integration)
        self._sensor_columns = self.training_model.sensors
        self._prepare_terrain_sampling()

    def _apply_world_parameters(self, ids: np.ndarray) -> None:
        trunk, ground = self.training_model.trunk_body, self.training_model.ground_geom
        self._body_mass[ids, trunk] = self.world_parameters.trunk_mass[ids]
        self._body_ipos[ids, trunk] = self.world_parameters.trunk_com_B[ids]
        self._geom_friction[ids, ground, 0] = self.world_parameters.friction[ids]
        # Mass and COM feed constants MuJoCo derives once (inverse weights that scale constraint softness).
        self.batch.set_const(ids)

    def enable_terrain(self) -> None:
        """Ends flat pre-training: every world moves onto the terrain tiles (all are reset)."""
        if self._terrain_map is None:
            self._terrain_map = generate_terrain(self.cfg.terrain, self._rng)
        self.terrain_active = True
        self._build_batch()
        self._apply_world_parameters(np.arange(self.num_envs))
        all_worlds = np.arange(self.num_envs)
        self._reset_worlds(all_worlds)
        self._randomize_episode_phase()
        self._observations = self._compute_observations(all_worlds)

    def _randomize_episode_phase(self) -> None:
        """Spreads the worlds' episode clocks (time limit, force window) after a reset of every world."""
        self.episode_length_buf[:] = torch.from_numpy(self._rng.integers(0, self.max_episode_length, self.num_envs))

    def _prepare_terrain_sampling(self) -> None:
        self._terrain_points_H = torch.from_numpy(privileged.terrain_sample_points_H().astype(np.float32))
        terrain = self.terrain_map
        if terrain is not None:
            self._terrain_heights_tensor = torch.from_numpy(terrain.heights.astype(np.float32))[None, None]

    @property
    def terrain_map(self) -> TerrainMap | None:
        return self._terrain_map if self.terrain_active else None

    # ----------------------------------------------------------------------------------------------
    # Reading the batch

    @staticmethod
    def _splice_quantities(quantities: RobotQuantities, ids: np.ndarray, rows: RobotQuantities) -> RobotQuantities:
        """quantities with the rows ids replaced by rows (read for those worlds only)."""
        fields = {}
        for name in RobotQuantities.__dataclass_fields__:
            values = np.array(getattr(quantities, name))
            values[ids] = getattr(rows, name)
            fields[name] = values
        return RobotQuantities(**fields)

    def _read_quantities(self, ids: np.ndarray | None = None) -> RobotQuantities:
        """The robot quantities of all worlds, or of the worlds ids."""
        if ids is None:
            qpos, qvel, sensordata = self._qpos, self._qvel, self._sensordata
        else:
            qpos, qvel, sensordata = self._qpos[ids], self._qvel[ids], self._sensordata[ids]
        columns = self._sensor_columns
        quaternion = qpos[:, 3:7].copy()
        R_WB = rotation_matrix_from_quaternion(quaternion)
        v_WB_W = qvel[:, 0:3]
        foot_contact = sensordata[:, columns.foot_contact]
        return RobotQuantities(
            p_WB=qpos[:, 0:3].copy(),
            quaternion_WB=quaternion,
            R_WB=R_WB,
            v_WB_B=np.einsum("nji,nj->ni", R_WB, v_WB_W),
            w_WB_B=qvel[:, 3:6].copy(),
            joint_positions=qpos[:, self.training_model.joint_qpos],
            joint_velocities=qvel[:, self.training_model.joint_dof],
            # The sensor gives the foot's force on the terrain; the force on the foot is its opposite.
            foot_force_W=-foot_contact[:, :, 1:4],
            p_WF=sensordata[:, columns.foot_position],
            v_WF=sensordata[:, columns.foot_velocity],
            w_WF=sensordata[:, columns.foot_angular_velocity],
            thigh_contact=sensordata[:, columns.thigh_contact],
            calf_contact=sensordata[:, columns.calf_contact],
            trunk_contact=sensordata[:, columns.trunk_contact].copy(),
            joint_torques=sensordata[:, columns.actuator_force],
        )

    def robot_quantities(self) -> RobotQuantities:
        """The robot quantities of every world now (copies), e.g. for evaluation metrics."""
        return self._read_quantities()

    def current_foot_velocities(self) -> tuple[np.ndarray, np.ndarray]:
        """(v_WF, w_WF), each (N, 4, 3): foot sphere centre velocities and foot angular velocities, world frame,
        of the state now, computed by forward kinematics world by world (slow: for evaluation only).

        The sensors' foot velocities (RobotQuantities.v_WF) are those of the start of the last physics
        substep, before that substep's contact forces acted: the first sample of a touch-down holds the
        foot's approach velocity, not its slip. The foot kinematics do not depend on the randomized masses,
        so one MjData of the shared model serves every world.
        """
        model = self.training_model.model
        if self._kinematics_data is None:
            self._kinematics_data = mujoco.MjData(model)
            self._foot_geoms = [model.geom(name).id for name in constants.FOOT_GEOM_NAMES]
        data = self._kinematics_data
        velocity = np.zeros(6)
        v_WF = np.zeros((self.num_envs, len(self._foot_geoms), 3))
        w_WF = np.zeros_like(v_WF)
        for world in range(self.num_envs):
            data.qpos[:] = self._qpos[world]
            data.qvel[:] = self._qvel[world]
            mujoco.mj_kinematics(model, data)
            mujoco.mj_comPos(model, data)
            mujoco.mj_comVel(model, data)
            for foot, geom in enumerate(self._foot_geoms):
                mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_GEOM, geom, velocity, 0)
                w_WF[world, foot], v_WF[world, foot] = velocity[:3], velocity[3:]
        return v_WF, w_WF

    def _terrain_heights(self, p_WB: np.ndarray, R_WB: np.ndarray) -> np.ndarray:
        """m; (n, 187) terrain heights at the T_t samples of n worlds.

        The same points as paloco_drake.privileged.terrain_sample_points_W and the same bilinear
        interpolation as training.env.terrain.sample_heights (a test holds them equal), in float32 torch:
        ``grid_sample`` is 5x faster here than numpy's gathers from the large map.
        """
        terrain = self.terrain_map
        if terrain is None:
            return np.zeros((p_WB.shape[0], privileged.TERRAIN_OBSERVATION_SIZE), dtype=np.float32)
        yaw = torch.from_numpy(np.arctan2(R_WB[:, 1, 0], R_WB[:, 0, 0]).astype(np.float32))[:, None]
        p_xy = torch.from_numpy(p_WB[:, :2].astype(np.float32))
        cos_yaw, sin_yaw = torch.cos(yaw), torch.sin(yaw)
        x_H, y_H = self._terrain_points_H[:, 0], self._terrain_points_H[:, 1]
        x_W = p_xy[:, 0:1] + cos_yaw * x_H - sin_yaw * y_H
        y_W = p_xy[:, 1:2] + sin_yaw * x_H + cos_yaw * y_H
        size_x, size_y = terrain.size_W
        # align_corners: -1 and +1 are the centres of the first and last samples; border: clamp outside.
        grid = torch.stack([x_W * (2.0 / size_x) - 1.0, y_W * (2.0 / size_y) - 1.0], dim=-1)[None]
        heights = torch.nn.functional.grid_sample(
            self._terrain_heights_tensor, grid, mode="bilinear", padding_mode="border", align_corners=True
        )
        return heights[0, 0].numpy()

    def _off_the_map(self, p_WB: np.ndarray) -> np.ndarray:
        """Whether each trunk has left the terrain map (there is no ground beyond it to end a fall)."""
        terrain = self.terrain_map
        if terrain is None:
            return np.zeros(p_WB.shape[0], dtype=bool)
        size_x, size_y = terrain.size_W
        x, y = p_WB[:, 0], p_WB[:, 1]
        return (x < 0.0) | (x > size_x) | (y < 0.0) | (y > size_y)

    def _ground_height(self, points_W: np.ndarray) -> np.ndarray:
        terrain = self.terrain_map
        if terrain is None:
            return np.zeros(points_W.shape[:-1])
        return sample_heights(terrain, points_W)

    # ----------------------------------------------------------------------------------------------
    # Resets

    def _sample_commands(self, ids: np.ndarray) -> None:
        commands = self.cfg.commands
        self.commands[ids, 0] = self._rng.uniform(*commands.lin_vel_x, size=ids.size)
        self.commands[ids, 1] = self._rng.uniform(*commands.lin_vel_y, size=ids.size)
        self.commands[ids, 2] = self._rng.uniform(*commands.ang_vel_z, size=ids.size)

    def _reset_worlds(self, ids: np.ndarray) -> None:
        """Spawns worlds ids in the air at the default pose, on their terrain tile, with fresh episode draws."""
        if ids.size == 0:
            return
        config = self.cfg
        if config.domain_randomization.resample_on_reset:
            new = randomize(self.nominal, self._rng, config.domain_randomization, ids.size)
            self.world_parameters = replace_rows(self.world_parameters, ids, new)
            self._apply_world_parameters(ids)
        terrain = self.terrain_map
        if terrain is None:
            origins = np.zeros((ids.size, 2))
        else:
            origins = terrain.tile_centers_W[self.terrain_levels[ids], self.terrain_columns[ids]]
        jitter = config.terrain.spawn_jitter if terrain is not None else 0.0
        spawn_xy = origins + self._rng.uniform(-jitter, jitter, size=(ids.size, 2))
        yaw = self._rng.uniform(-np.pi, np.pi, size=ids.size) if config.spawn_random_yaw else np.zeros(ids.size)
        self.batch.state[ids] = self._initial_state
        self._qpos[ids, 0:2] = spawn_xy
        ground = self._ground_height(spawn_xy)
        self._qpos[ids, 2] = ground + config.spawn_height
        self._qpos[ids, 3:7] = np.stack([np.cos(yaw / 2), np.zeros_like(yaw), np.zeros_like(yaw), np.sin(yaw / 2)], -1)
        self._qpos[ids[:, None], self.training_model.joint_qpos] = constants.DEFAULT_JOINT_ANGLES
        self.origins_W[ids, :2] = spawn_xy
        self.origins_W[ids, 2] = ground
        # Sensors (contacts, foot positions) of the new state, so that the first observation is of it.
        self.batch.forward(ids)
        self._warnings_seen[ids] = self.batch.warning[ids, :, 1]

        self.episode_length_buf[torch.from_numpy(ids)] = 0
        self._sample_commands(ids)
        self.actions[ids] = 0.0
        self.last_joint_velocities[ids] = 0.0
        self.episode_forces_W[ids] = perturbation.sample_episode_forces(
            self._rng, ids.size, self.max_force_xy, config.perturbation.force_z
        )
        self.applied_force_W[ids] = 0.0
        self.force_history_B[ids] = 0.0
        self.feet_air_time[ids] = 0.0
        self.foot_duty_average[ids] = FOOT_DUTY_AVERAGE_AT_RESET
        self.last_foot_contact[ids] = False
        self.episode_tracking_sum[ids] = 0.0
        self.episode_step_count[ids] = 0

    def set_world_state(self, world: int, state: Go1State) -> None:
        """Puts world `world` in a given robot state (tests, and evaluation from given states)."""
        qpos, qvel = mujoco_qpos_qvel(
            state,
            self.training_model.model.nq,
            self.training_model.model.nv,
            self.training_model.joint_qpos,
            self.training_model.joint_dof,
        )
        self._qpos[world] = qpos
        self._qvel[world] = qvel

    # ----------------------------------------------------------------------------------------------
    # Observations

    def noise_free_observation(self, ids: np.ndarray | None = None) -> np.ndarray:
        """o_t (n, 45) float64 of the current state, commands and last actions, without noise."""
        ids = np.arange(self.num_envs) if ids is None else ids
        qpos, qvel = self._qpos[ids], self._qvel[ids]
        return proprioceptive_observation(
            w_WB_B=qvel[:, 3:6],
            quaternion_WB_wxyz=qpos[:, 3:7],
            command=self.commands[ids],
            joint_positions=qpos[:, self.training_model.joint_qpos],
            joint_velocities=qvel[:, self.training_model.joint_dof],
            last_action=self.actions[ids],
        )

    def _compute_observations(
        self, reset_ids: np.ndarray, quantities: RobotQuantities | None = None, heights: np.ndarray | None = None
    ) -> TensorDict:
        """The observation groups of the current state; quantities and heights of the step are reused,
        except for the worlds just reset, whose rows are read again."""
        config = self.cfg
        noise_level = config.noise.noise_level
        if quantities is None or heights is None:
            quantities = self._read_quantities()
            heights = self._terrain_heights(quantities.p_WB, quantities.R_WB)
        elif reset_ids.size:
            quantities = self._splice_quantities(quantities, reset_ids, self._read_quantities(reset_ids))
            heights = heights.copy()
            heights[reset_ids] = self._terrain_heights(quantities.p_WB[reset_ids], quantities.R_WB[reset_ids])
        observation = self.noise_free_observation()
        noisy_observation = add_observation_noise(observation, self._rng, noise_level)
        policy = torch.from_numpy(noisy_observation.astype(np.float32))
        history = self._push_history(policy, reset_ids)

        force = privileged.force_observation(self.force_history_B)
        force_noise = noise_level * config.noise.force_noise * privileged.FORCE_SCALE
        noisy_force = force + self._rng.uniform(-force_noise, force_noise, size=force.shape)

        # float32 from here: T_t is the largest group, and its consumers are float32 networks.
        terrain = privileged.terrain_observation(quantities.p_WB[:, 2].astype(np.float32), heights)
        height_noise = noise_level * config.noise.height_noise * privileged.TERRAIN_SCALE
        # float32 draws: T_t's 187 values per world make this the largest noise draw of a step.
        noisy_terrain = terrain + (2.0 * self._rng.random(terrain.shape, dtype=np.float32) - 1.0) * np.float32(
            height_noise
        )

        foot_force_B = np.einsum("nji,nfj->nfi", quantities.R_WB, quantities.foot_force_W)
        state = privileged.state_observation(
            v_WB_B=quantities.v_WB_B,
            added_mass=self.world_parameters.added_mass,
            friction=self.world_parameters.friction,
            com_displacement_B=self.world_parameters.com_displacement_B,
            foot_forces_B=foot_force_B,
            thigh_contact=quantities.thigh_contact > 0,
            calf_contact=quantities.calf_contact > 0,
        )
        critic = np.concatenate(
            [observation.astype(np.float32), force.astype(np.float32), state.astype(np.float32), terrain], axis=-1
        )
        groups = {
            "policy": policy,
            "history": history,
            "force": torch.from_numpy(noisy_force.astype(np.float32)),
            "terrain": torch.from_numpy(noisy_terrain),
            "state": torch.from_numpy(state.astype(np.float32)),
            "critic": torch.from_numpy(critic),
        }
        groups = {name: value for name, value in groups.items() if name in self.observation_groups}
        return TensorDict(groups, batch_size=[self.num_envs], device=self.device)

    def _push_history(self, observation: torch.Tensor, reset_ids: np.ndarray) -> torch.Tensor:
        """H_t as paloco_drake.observation.push_history / initial_history define it, without copying H.

        Slots are written left to right; H_t is the window of the last HISTORY_LENGTH slots. When the
        buffer is full, the last HISTORY_LENGTH - 1 slots move to its front (one bulk copy every
        (factor - 1) * 50 + 1 steps). Windows returned earlier lie in slots that neither the move nor the
        next (factor - 3) * 50 writes touch.
        """
        buffer = self._history_buffer
        if self._history_end == buffer.shape[1]:
            buffer[:, : HISTORY_LENGTH - 1] = buffer[:, -(HISTORY_LENGTH - 1) :].clone()
            self._history_end = HISTORY_LENGTH - 1
        buffer[:, self._history_end] = observation
        self._history_end += 1
        start = self._history_end - HISTORY_LENGTH
        if reset_ids.size:
            # A fresh history holds the episode's first observation in every slot (initial_history).
            rows = torch.from_numpy(reset_ids)
            buffer[rows, start : self._history_end] = observation[rows, None].expand(-1, HISTORY_LENGTH, -1)
        return buffer[:, start : self._history_end]

    def get_observations(self) -> TensorDict:
        return self._observations

    # ----------------------------------------------------------------------------------------------
    # Step

    def step(self, actions: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, dict]:
        config = self.cfg
        clock = time.perf_counter()
        N = self.num_envs
        last_actions = self.actions
        self.actions = np.clip(
            actions.detach().cpu().numpy().astype(np.float64), -config.action_clip, config.action_clip
        )
        self._ctrl[:, self.training_model.actuators] = joint_targets_from_action(self.actions)
        episode_steps = self.episode_length_buf.numpy()

        kicked = np.flatnonzero(perturbation.kick_due(self._global_step + self._kick_phase, self._kick_interval_steps))
        if kicked.size:
            # The kick sets the trunk's angular velocity (trunk frame), as the authors' code does.
            self._qvel[kicked, 3:6] = perturbation.sample_kicks(
                self._rng, kicked.size, config.perturbation.kick_max_angular_velocity
            )
            if config.perturbation.kick_max_linear_velocity_xy > 0.0:
                # An impulse: the horizontal trunk velocity (world frame) changes by a random amount.
                self._qvel[kicked, 0:2] += perturbation.sample_linear_kicks(
                    self._rng, kicked.size, config.perturbation.kick_max_linear_velocity_xy
                )
        self._global_step += 1
        active = perturbation.force_window_active(episode_steps, self.max_episode_length, config.perturbation.window)
        self.applied_force_W = self.episode_forces_W * active[:, None]
        self._xfrc_applied[:, self.training_model.trunk_body, 0:3] = self.applied_force_W
        clock = self._tick("actions", clock)

        failed = np.zeros(N, dtype=bool)
        try:
            self.batch.step(nstep=config.physics.decimation)
        except mujoco.batch.SimulationError as error:
            failed[np.asarray(error.ids)] = True
        clock = self._tick("physics", clock)

        self.episode_length_buf += 1
        self.episode_step_count += 1
        quantities = self._read_quantities()
        # MuJoCo resets a simulation whose state blew up and counts a warning; treat both as a failure.
        warnings = self.batch.warning[:, :, 1]
        failed |= np.any(warnings != self._warnings_seen, axis=1)
        self._warnings_seen = np.array(warnings)
        finite = np.isfinite(self.batch.state).all(axis=1) & np.isfinite(self._sensordata).all(axis=1)
        failed |= ~finite

        R_WB = quantities.R_WB
        self.force_history_B[:, :-1] = self.force_history_B[:, 1:]
        self.force_history_B[:, -1] = np.einsum("nji,nj->ni", R_WB, self.applied_force_W)

        foot_contact = np.linalg.norm(quantities.foot_force_W, axis=-1) > config.rewards.contact_force_threshold
        # A touch-down is judged on this or the last step's contact: a foot can bounce for one step.
        contact_filtered = foot_contact | self.last_foot_contact
        first_contact = (self.feet_air_time > 0.0) & contact_filtered
        self.feet_air_time += self.dt
        air_time_at_touchdown = self.feet_air_time * first_contact
        self.feet_air_time *= ~contact_filtered
        self.last_foot_contact = foot_contact
        duty_rate = min(self.dt / config.rewards.duty_factor_time_constant, 1.0)
        self.foot_duty_average += duty_rate * (foot_contact - self.foot_duty_average)
        clock = self._tick("state", clock)

        yaw = np.arctan2(R_WB[:, 1, 0], R_WB[:, 0, 0])
        cos_yaw, sin_yaw = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
        p_WH = quantities.p_WB[:, None, :] + np.einsum("nij,fj->nfi", R_WB, constants.p_TrunkHip_Trunk)
        p_HipFoot_W = quantities.p_WF - p_WH
        p_HipFoot_H_xy = np.stack(
            [
                cos_yaw * p_HipFoot_W[..., 0] + sin_yaw * p_HipFoot_W[..., 1],
                -sin_yaw * p_HipFoot_W[..., 0] + cos_yaw * p_HipFoot_W[..., 1],
            ],
            axis=-1,
        )
        # legged_gym's trunk height: above the mean terrain height of the T_t samples.
        terrain_heights = self._terrain_heights(quantities.p_WB, R_WB)
        projected_gravity = -R_WB[:, 2, :]
        inputs = RewardInputs(
            command=self.commands,
            v_WB_B=quantities.v_WB_B,
            w_WB_B=quantities.w_WB_B,
            projected_gravity=projected_gravity,
            trunk_height_above_terrain=quantities.p_WB[:, 2] - terrain_heights.mean(axis=1),
            joint_positions=quantities.joint_positions,
            joint_velocities=quantities.joint_velocities,
            last_joint_velocities=self.last_joint_velocities,
            joint_torques=quantities.joint_torques,
            actions=self.actions,
            last_actions=last_actions,
            thigh_contact=quantities.thigh_contact,
            calf_contact=quantities.calf_contact,
            foot_contact=foot_contact.astype(float),
            air_time_at_touchdown=air_time_at_touchdown,
            first_contact=first_contact.astype(float),
            p_HipFoot_H_xy=p_HipFoot_H_xy,
            v_foot_W_xy=quantities.v_WF[..., :2],
            foot_duty_average=self.foot_duty_average,
        )
        rewards, weighted_terms = compute_rewards(
            inputs, self._reward_parameters, config.rewards.weights, config.rewards.only_positive_total
        )
        tracking = np.exp(
            -np.sum((self.commands[:, :2] - quantities.v_WB_B[:, :2]) ** 2, axis=1) / config.rewards.tracking_sigma
        )
        rewards[failed] = 0.0
        tracking[failed] = 0.0
        self.episode_tracking_sum += tracking
        self.last_joint_velocities = quantities.joint_velocities
        clock = self._tick("rewards", clock)

        episode_steps = self.episode_length_buf.numpy()
        terminated = (quantities.trunk_contact > 0) | failed | self._off_the_map(quantities.p_WB)
        timed_out = (episode_steps >= self.max_episode_length) & ~terminated
        done = terminated | timed_out
        reset_ids = np.flatnonzero(done)
        log = {f"reward/{name}": float(np.mean(np.nan_to_num(values))) for name, values in weighted_terms.items()}
        self._steps_since_curriculum_check += 1
        if reset_ids.size:
            # A fall counts against tracking: its episode is scored over the full time limit.
            scored_steps = np.where(timed_out[reset_ids], self.episode_step_count[reset_ids], self.max_episode_length)
            episode_tracking = self.episode_tracking_sum[reset_ids] / np.maximum(scored_steps, 1)
            self._interval_tracking_sum += float(episode_tracking.sum())
            self._interval_episodes += int(reset_ids.size)
            log["episode/tracking_lin_vel"] = float(episode_tracking.mean())
            log["episode/length_s"] = float(episode_steps[reset_ids].mean() * self.dt)
            log["episode/terminated"] = float(terminated[reset_ids].mean())
            if self.terrain_active:
                self.terrain_levels[reset_ids] = update_terrain_levels(
                    self.terrain_levels[reset_ids],
                    timed_out[reset_ids],
                    terminated[reset_ids],
                    episode_tracking,
                    config.terrain,
                    self._rng,
                )
            stage_change = False
            if self._steps_since_curriculum_check >= self._curriculum_interval_steps:
                self._steps_since_curriculum_check = 0
                mean_tracking = self._interval_tracking_sum / self._interval_episodes
                self._interval_tracking_sum, self._interval_episodes = 0.0, 0
                log["curriculum/interval_tracking_lin_vel"] = mean_tracking
                if self._force_curriculum_running():
                    self.max_force_xy = perturbation.next_max_force(
                        self.max_force_xy, mean_tracking, config.perturbation
                    )
                stage_change = (
                    config.terrain.mode == "flat_then_curriculum"
                    and not self.terrain_active
                    and mean_tracking >= config.terrain.flat_tracking_threshold
                )
            if stage_change:
                self.enable_terrain()
                # Every world was moved; those not already ending count as time-outs (no terminal state).
                timed_out = ~terminated
                done = np.ones(N, dtype=bool)
                reset_ids = np.arange(N)
            else:
                self._reset_worlds(reset_ids)
        # Commands are redrawn every resampling period within an episode.
        resample = np.flatnonzero((episode_steps % self._command_resampling_steps == 0) & ~done)
        if resample.size:
            self._sample_commands(resample)
        clock = self._tick("resets", clock)

        self._observations = self._compute_observations(reset_ids, quantities, terrain_heights)
        log["curriculum/max_force_xy"] = self.max_force_xy
        log["curriculum/terrain_level"] = float(self.terrain_levels.mean()) if self.terrain_active else 0.0
        log["curriculum/terrain_active"] = float(self.terrain_active)
        extras = {"time_outs": torch.from_numpy(timed_out), "log": log}
        self._tick("observations", clock)
        self.timing_steps += 1
        return (
            self._observations,
            torch.from_numpy(rewards.astype(np.float32)),
            torch.from_numpy(done),
            extras,
        )

    def _force_curriculum_running(self) -> bool:
        """Whether a curriculum check may raise Fmax (perturbation.hold_until_terrain holds it in flat pre-training)."""
        in_flat_pretraining = self.cfg.terrain.mode == "flat_then_curriculum" and not self.terrain_active
        return not (self.cfg.perturbation.hold_until_terrain and in_flat_pretraining)

    # ----------------------------------------------------------------------------------------------
    # Curricula in checkpoints (training.stages.runner saves and restores them beside the networks)

    def curriculum_state(self) -> dict:
        """The curricula and the env's random generator, as plain values and tensors."""
        return {
            "max_force_xy": float(self.max_force_xy),
            "terrain_active": bool(self.terrain_active),
            "terrain_levels": torch.from_numpy(self.terrain_levels.copy()),
            "steps_since_curriculum_check": int(self._steps_since_curriculum_check),
            "interval_tracking_sum": float(self._interval_tracking_sum),
            "interval_episodes": int(self._interval_episodes),
            "rng_state": self._rng.bit_generator.state,
        }

    def load_curriculum_state(self, state: dict) -> None:
        """Continues from curriculum_state(): force level, terrain stage and levels; the worlds are reset."""
        self.max_force_xy = float(state["max_force_xy"])
        self.terrain_levels = state["terrain_levels"].numpy().astype(self.terrain_levels.dtype).copy()
        self._steps_since_curriculum_check = int(state["steps_since_curriculum_check"])
        self._interval_tracking_sum = float(state["interval_tracking_sum"])
        self._interval_episodes = int(state["interval_episodes"])
        self._rng.bit_generator.state = state["rng_state"]
        all_worlds = np.arange(self.num_envs)
        if state["terrain_active"] and not self.terrain_active:
            self.enable_terrain()
        else:
            self._reset_worlds(all_worlds)
            self._randomize_episode_phase()
            self._observations = self._compute_observations(all_worlds)

    def _tick(self, section: str, since: float) -> float:
        now = time.perf_counter()
        self.timing[section] += now - since
        return now

    def reset_timing(self) -> None:
        self.timing = dict.fromkeys(TIMING_SECTIONS, 0.0)
        self.timing_steps = 0

    def close(self) -> None:
        self.batch = None


__all__ = ["Go1MujocoEnv", "OBSERVATION_GROUPS", "OBSERVATION_SLICES", "WorldParameters"]
