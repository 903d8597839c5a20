"""The batched MuJoCo training env of PA-LOCO: N Go1 worlds behind rsl_rl's VecEnv.

How a step flows (no Python per physics step, no Python loop over worlds):

1. actions (N, 12) -> q* = paloco_drake.action.joint_targets_from_action(a), written into the
   batch's ctrl rows; the perturbation force (world frame, at the trunk COM) into xfrc_applied;
   due kicks set the trunk's angular velocity in qvel (and, if configured, change its horizontal velocity).
2. One ``step(nstep=decimation)`` call of the physics backend (training.env.backends) steps every world 4
   physics steps: ``mujoco.batch.Batch`` on its thread pool (``physics.backend: mujoco``, the default), or
   MuJoCo Warp (``warp``). State (qpos, qvel, ctrl, xfrc_applied, warm start) lives in the backend's
   arrays and is read and written in place as views.
3. Observations, rewards, terminations and resets are array arithmetic over (N, ...) arrays: o_t via
   paloco_drake.observation, F_t / T_t / S_t via paloco_drake.privileged, rewards via
   training.env.rewards; float32 torch tensors are made once at the end, in a TensorDict.

One code path over two array kinds (``physics.arrays``, paloco_drake.arrays): numpy views of the backend's arrays
on the host (the CPU path), or torch tensors over the simulator's own arrays on its device (MuJoCo Warp on a GPU:
the step loop copies nothing between host and device; its random draws come from a torch Generator there). A step
waits for the device once, to learn which worlds ended an episode (they are reset by index, as in legged_gym), and
a curriculum check reads its interval's tracking; everything else is selected by masks (kicks, command
resampling, the action delay, terrain levels past the top: a draw for every world and a ``where``).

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

import dataclasses
import time
from dataclasses import dataclass

import mujoco
import numpy as np
import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from paloco_drake import privileged
from paloco_drake.action import clip_action, joint_targets_from_action
from paloco_drake.arrays import (
    TorchRandom,
    constant,
    copy,
    flatnonzero,
    host_array,
    namespace,
    to_float32_tensor,
)
from paloco_drake.go1_state import Go1State, mujoco_qpos_qvel
from paloco_drake.heading import HEADING_HOLD_GAIN, heading_hold_yaw_rate, wrap_angle
from paloco_drake.models.go1 import constants
from paloco_drake.observation import proprioceptive_observation
from paloco_drake.rotations import (
    rotate,
    rotate_transposed,
    rotation_matrix_from_quaternion,
    yaw_from_quaternion,
    yaw_from_rotation_matrix,
)
from training.env import perturbation
from training.env.backends import BackendError, PhysicsBatch, make_physics, resolved_arrays
from training.env.config import EnvConfig
from training.env.curricula import Curricula
from training.env.gait import GaitStep, GaitTracker
from training.env.model import TrainingModel, build_training_model
from training.env.observations import OBSERVATION_GROUPS, ObservationBuilder, check_observation_groups
from training.env.randomization import (
    LEG_JOINT_INDICES,
    NominalActuators,
    NominalParameters,
    WorldParameters,
    randomize,
    randomize_actuators,
    replace_rows,
)
from training.env.rewards import RewardInputs, RewardParameters, check_reward_weights, compute_rewards
from training.env.terrain import TerrainMap, generate_terrain, sample_heights, stair_boxes

TIMING_SECTIONS = ("actions", "physics", "state", "rewards", "resets", "observations")
THIGH_AND_CALF_KINDS = np.flatnonzero(np.array(constants.JOINT_KINDS) != "hip")
"""A leg's joints (JOINT_KINDS order) that are not the abduction joint (indices: a mask waits for a GPU)."""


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
    ``force`` F_t (30, with its +-2 N noise), ``terrain`` T_t (187, with height noise), ``state`` S_t (28;
    40 with A_t appended when ``domain_randomization.actuators.observed``) and ``critic`` (o_t, F_t, S_t, T_t)
    without noise (290, or 302). ``extras["time_outs"]`` marks worlds reset by
    the time limit (or by a curriculum stage change), ``extras["simulation_failed"]`` those whose simulation
    blew up (non-finite state or a MuJoCo warning; reset like a fall), ``extras["log"]`` holds
    ``reward/<name>`` (the mean weighted term of the step), curriculum figures and the failure count.

    Public state a caller may read (and, for tests or evaluation from given states, write): ``qpos`` and
    ``qvel`` (N, nq) / (N, nv) views of the batch's state rows, MuJoCo's conventions (paloco_drake.go1_state);
    ``curricula`` (training.env.curricula.Curricula), ``gait`` (training.env.gait.GaitTracker),
    ``kick_clock`` (training.env.perturbation.KickClock), and the per-episode arrays below.
    """

    def __init__(
        self,
        config: EnvConfig,
        device: str | torch.device = "cpu",
        observation_groups: tuple[str, ...] = OBSERVATION_GROUPS,
        random_stream: TorchRandom | None = None,
    ):
        """device: where the returned tensors go (the networks' device); observation_groups: the groups returned
        (rsl_rl's storage copies every returned group at every step, so a stage that does not read H_t should
        leave out ``history``, 9 kB per world and step); random_stream: on the torch arrays path, the stream to
        draw with instead of a fresh TorchRandom of config.seed (a parity test passes one that replays numpy's
        draws)."""
        check_reward_weights(config.rewards.weights)
        check_observation_groups(observation_groups)
        self.observation_groups = tuple(observation_groups)
        self.cfg = config
        self.num_envs = config.num_envs
        self.num_actions = constants.NUM_JOINTS
        self.max_episode_length = config.max_episode_steps
        self.device = torch.device(device)
        self.dt = config.policy_time_step
        self.timing = dict.fromkeys(TIMING_SECTIONS, 0.0)
        """s spent per section of step() since construction (or the last reset_timing())."""
        self.timing_steps = 0

        self.arrays = resolved_arrays(config.physics.arrays, config.physics.device)
        """'numpy' or 'torch': the kind of every (N, ...) array of the env (physics.arrays)."""
        if self.arrays == "numpy":
            if random_stream is not None:
                raise BackendError("random_stream is for the torch arrays path; this env runs physics.arrays 'numpy'")
            self._rng = np.random.default_rng(config.seed)
            self._map_rng = self._rng
        else:
            float_dtype = torch.float32 if config.physics.backend == "warp" else torch.float64
            sim_device = torch.device(config.physics.device)
            self._rng = random_stream or TorchRandom(config.seed, sim_device, float_dtype)
            # The height map is made on the host, once: numpy draws it (the replayed stream's own, if any).
            self._map_rng = self._rng.host if self._rng.host is not None else np.random.default_rng(config.seed)
        self._curriculum_tracking_sigma = (
            config.rewards.tracking_sigma
            if config.rewards.curriculum_tracking_sigma is None
            else config.rewards.curriculum_tracking_sigma
        )
        self._reward_parameters = RewardParameters(
            policy_time_step=self.dt,
            tracking_sigma=config.rewards.tracking_sigma,
            yaw_rate_tracking_sigma=(
                config.rewards.tracking_sigma
                if config.rewards.yaw_rate_tracking_sigma is None
                else config.rewards.yaw_rate_tracking_sigma
            ),
            base_height_target=config.rewards.base_height_target,
            feet_air_time_target=config.rewards.feet_air_time_target,
            foot_end_sigma=config.rewards.foot_end_sigma,
            soft_dof_pos_limit=config.rewards.soft_dof_pos_limit,
            duty_factor_floor=config.rewards.duty_factor_floor,
            foot_clearance_target=config.rewards.foot_clearance_target,
            air_time_while_turning=config.rewards.air_time_while_turning,
        )
        self._terrain_map: TerrainMap | None = None
        if config.terrain.mode != "flat":
            self._terrain_map = generate_terrain(config.terrain, self._map_rng)

        N = self.num_envs
        self.curricula = Curricula(config, self._rng, N)
        self._build_batch()
        self.xp = namespace(self._qpos)
        """The env's array namespace: numpy, or array_api_compat's torch (paloco_drake.arrays)."""
        self._all_worlds = self.xp.arange(N, device=self._device_argument)
        self._episode_steps = self._zeros(N, self.xp.int64)
        self.nominal = NominalParameters.from_model(self.training_model.model, self.training_model.trunk_body).on(
            self._qpos
        )
        self.world_parameters = randomize(self.nominal, self._rng, config.domain_randomization, N)
        self._apply_world_parameters(self._all_worlds)
        self.nominal_actuators = NominalActuators.from_model(
            self.training_model.model, self.training_model.joint_dof, self.training_model.actuators
        ).on(self._qpos)
        self.actuator_parameters = randomize_actuators(
            self.nominal_actuators,
            self._rng,
            config.domain_randomization.actuators,
            N,
            self.curricula.actuator_range_scale,
        )
        self.apply_actuator_parameters(self._all_worlds)
        self._targets = copy(self.xp.broadcast_to(self._default_joint_angles, (N, constants.NUM_JOINTS)))
        self._previous_targets = copy(self._targets)
        """q* of the last policy step, which a world with an action delay still applies for one physics step."""

        self.commands = self._zeros((N, 3))
        self._held_commands = None
        self._holds_heading = self._zeros(N, self.xp.bool)
        """Whether each world's command holds a heading (CommandConfig.heading_hold_probability)."""
        self._target_heading = self._zeros(N)
        """rad; the heading a world's command holds: its yaw when the command was drawn."""
        self.actions = self._zeros((N, constants.NUM_JOINTS))
        self.last_joint_velocities = self._zeros((N, constants.NUM_JOINTS))
        self.episode_forces_W = self._zeros((N, 3))
        self.applied_force_W = self._zeros((N, 3))
        self.pulse_force_W = self._zeros((N, 3))
        """N; each world's current hit pulse (world frame), summed with the episode's force while it lasts."""
        self.pulse_steps_left = self._zeros(N, self.xp.int64)
        self._pulse_steps = max(int(round(config.perturbation.pulse_duration / self.dt)), 1)
        self.force_history_B = self._zeros((N, privileged.FORCE_HISTORY_LENGTH, 3))
        self._tracks_hit_heading = config.rewards.weights.get("hit_heading", 0.0) != 0.0
        """Whether the heading a hit leaves is tracked (only for the hit_heading term: it costs a yaw per step)."""
        self._hit_heading_steps = max(int(round(config.rewards.hit_heading_window / self.dt)), 1)
        self.hit_heading_reference = self._zeros(N)
        """rad; the heading each world should have after its last kick: its yaw at the kick, turned since by the
        commanded yaw rate."""
        self.hit_heading_steps_left = self._zeros(N, self.xp.int64)
        self.heading_error_since_hit = self._zeros(N)
        """rad; wrap(yaw - hit_heading_reference) after the step, inside a kick's window, else 0."""
        self.gait = GaitTracker(
            N, self.dt, config.rewards.contact_force_threshold, config.rewards.duty_factor_time_constant, self._qpos
        )
        self.origins_W = self._zeros((N, 3))
        self.episode_tracking_sum = self._zeros(N)
        self.episode_step_count = self._zeros(N, self.xp.int64)
        """Policy steps since each world's reset (episode_length_buf may start at a random phase)."""
        kick_interval_steps = int(round(config.perturbation.kick_interval / self.dt))
        # Kicks run on a clock of their own with a random phase per world, so that they neither line up
        # across worlds nor fall at the same point of every episode (e.g. always inside the force window).
        self.kick_clock = perturbation.KickClock(
            kick_interval_steps, self._rng.integers(0, max(kick_interval_steps, 1), size=N)
        )
        self._command_resampling_steps = max(int(round(config.commands.resampling_time / self.dt)), 1)
        self._observation_builder = ObservationBuilder(
            config.noise, self._rng, N, self.observation_groups, self.device, history_device=self._array_device
        )

        self._reset_worlds(self._all_worlds)
        self._observations = self._compute_observations(self._all_worlds)

    # ----------------------------------------------------------------------------------------------
    # Arrays of the env's kind

    @property
    def _array_device(self) -> torch.device:
        """The torch device of the env's arrays (the CPU on the numpy path)."""
        return self._qpos.device if self.arrays == "torch" else torch.device("cpu")

    def _zeros(self, shape, dtype=None):
        """Zeros of the env's kind and device; float64 on the numpy path and the simulator's float precision on the
        torch path, unless dtype says."""
        if dtype is None:
            dtype = self._qpos.dtype if self.arrays == "torch" else np.float64
        return self.xp.zeros(shape, dtype=dtype, device=self._device_argument)

    @property
    def _device_argument(self):
        """The device argument of the env's array constructors (None for numpy)."""
        return self._qpos.device if self.arrays == "torch" else None

    @property
    def _default_joint_angles(self):
        return constant(constants.DEFAULT_JOINT_ANGLES, self._qpos)

    @property
    def episode_length_buf(self) -> torch.Tensor:
        """(N,) int64 policy steps into each world's episode, a tensor (rsl_rl's); on the numpy path a view of the
        env's numpy counter, so that a write through it is the env's."""
        steps = self._episode_steps
        return steps if isinstance(steps, torch.Tensor) else torch.from_numpy(steps)

    @episode_length_buf.setter
    def episode_length_buf(self, value) -> None:
        steps = torch.as_tensor(value)
        if isinstance(self._episode_steps, torch.Tensor):
            self._episode_steps[:] = steps.to(self._episode_steps.device)
        else:
            self._episode_steps[:] = steps.cpu().numpy()

    @property
    def terrain_active(self) -> bool:
        """Whether the worlds walk on the terrain tiles (else on flat ground)."""
        return self.curricula.terrain_active

    @property
    def terrain_levels(self) -> np.ndarray:
        return self.curricula.terrain_levels

    @property
    def max_force_xy(self) -> float:
        """N; the force curriculum's current Fmax."""
        return self.curricula.max_force_xy

    @property
    def qpos(self) -> np.ndarray:
        """(N, nq) view of the worlds' positions (free joint first; a write is the next step's state)."""
        return self._qpos

    @property
    def qvel(self) -> np.ndarray:
        """(N, nv) view of the worlds' velocities (a write is the next step's state)."""
        return self._qvel

    def world_model_values(self) -> dict[str, np.ndarray]:
        """The randomized model values each world simulates with (copies): trunk mass (kg), trunk COM in
        the trunk frame (m), ground friction coefficient, and the trunk's external force now (N, world)."""
        trunk, ground = self.training_model.trunk_body, self.training_model.ground_geom
        return {
            "trunk_mass": copy(self._body_mass[:, trunk]),
            "trunk_com_B": copy(self._body_ipos[:, trunk]),
            "ground_friction": copy(self._geom_friction[:, ground, 0]),
            "trunk_external_force_W": copy(self._xfrc_applied[:, trunk, 0:3]),
        }

    # ----------------------------------------------------------------------------------------------
    # The batch

    def _build_batch(self) -> None:
        terrain = self._terrain_map if self.terrain_active else None
        boxes = (
            stair_boxes(terrain, self.cfg.terrain)
            if terrain is not None and self.cfg.terrain.stair_risers == "box"
            else []
        )
        self.training_model: TrainingModel = build_training_model(self.cfg.physics, terrain, boxes)
        self._kinematics_data: mujoco.MjData | None = None
        model = self.training_model.model
        physics = self.cfg.physics
        self.batch: PhysicsBatch = make_physics(
            physics.backend,
            model,
            self.num_envs,
            num_threads=physics.num_threads,
            device=physics.device,
            contacts_per_world=physics.warp_contacts_per_world,
            constraints_per_world=physics.warp_constraints_per_world,
            arrays=self.arrays,
        )
        # Views into the backend's state (writes are the next step's state) and its outputs.
        self._qpos = self.batch.bind("qpos")
        self._qvel = self.batch.bind("qvel")
        self._ctrl = self.batch.bind("ctrl")
        self._xfrc_applied = self.batch.bind("xfrc_applied")
        self._sensordata = self.batch.bind("sensordata")
        self._body_mass = self.batch.expand("body_mass")
        self._body_ipos = self.batch.expand("body_ipos")
        self._geom_friction = self.batch.expand("geom_friction")
        if self.cfg.domain_randomization.actuators.enabled:
            # Only then: every expanded field is a per-world copy the batch carries.
            self._dof_damping = self.batch.expand("dof_damping")
            self._dof_frictionloss = self.batch.expand("dof_frictionloss")
            self._dof_armature = self.batch.expand("dof_armature")
            self._actuator_gainprm = self.batch.expand("actuator_gainprm")
            self._actuator_biasprm = self.batch.expand("actuator_biasprm")
            self._actuator_forcerange = self.batch.expand("actuator_forcerange")
        data = mujoco.MjData(model)
        data.ctrl[self.training_model.actuators] = constants.DEFAULT_JOINT_ANGLES
        integration = mujoco.mjtState.mjSTATE_INTEGRATION
        self._initial_state = np.empty(mujoco.mj_stateSize(model, integration))
        mujoco.mj_getState(model, data, self._initial_state, integration)
        # The model's index arrays, on the arrays' device (copied there once per batch, not at each use).
        model_indices = self.training_model
        self._joint_qpos = self._on_device(model_indices.joint_qpos)
        self._joint_dof = self._on_device(model_indices.joint_dof)
        self._actuators = self._on_device(model_indices.actuators)
        sensors = model_indices.sensors
        self._sensor_columns = dataclasses.replace(
            sensors,
            **{
                field.name: self._on_device(getattr(sensors, field.name))
                for field in dataclasses.fields(sensors)
                if isinstance(getattr(sensors, field.name), np.ndarray)
            },
        )
        self._prepare_terrain_sampling()

    def _on_device(self, values: np.ndarray):
        """A host array of this env (index arrays, the height map) as an array of the env's kind and device: itself
        on the numpy path; on the torch path a copy there, floats in the simulator's precision."""
        if self.arrays == "numpy":
            return values
        if values.dtype.kind == "f":
            return torch.as_tensor(values, dtype=self._qpos.dtype, device=self._qpos.device)
        return torch.as_tensor(values, device=self._qpos.device)

    def _apply_world_parameters(self, ids: np.ndarray) -> None:
        trunk, ground = self.training_model.trunk_body, self.training_model.ground_geom
        self._body_mass[ids, trunk] = self.world_parameters.trunk_mass[ids]
        self._body_ipos[ids, trunk] = self.world_parameters.trunk_com_B[ids]
        self._geom_friction[ids, ground, 0] = self.world_parameters.friction[ids]
        boxes = self.training_model.terrain_box_geoms
        if boxes.size:  # the boxes are terrain too: the world's ground friction
            self._geom_friction[ids[:, None], constant(boxes, ids)[None, :], 0] = self.world_parameters.friction[ids][
                :, None
            ]
        # Mass and COM feed constants MuJoCo derives once (inverse weights that scale constraint softness).
        self.batch.set_const(ids)

    def _actuator_log(self) -> dict[str, float]:
        """Means over the worlds of the randomized joint and motor values (thigh and calf for the damping)."""
        parameters, xp = self.actuator_parameters, self.xp
        leg_joints = constant(LEG_JOINT_INDICES, parameters.joint_damping)
        return {
            "randomization/joint_damping": self._log_value(xp.mean(parameters.joint_damping[:, leg_joints])),
            "randomization/joint_friction": self._log_value(xp.mean(parameters.joint_friction)),
            "randomization/armature": self._log_value(xp.mean(parameters.armature)),
            "randomization/kp": self._log_value(xp.mean(parameters.kp)),
            "randomization/kd": self._log_value(xp.mean(parameters.kd)),
            "randomization/torque_limit": self._log_value(xp.mean(parameters.torque_limit)),
            "randomization/delayed_worlds": self._log_value(xp.mean(xp.astype(parameters.delay_steps, xp.float64))),
        }

    def _log_value(self, value):
        """A figure for extras["log"]: a float on the numpy path; on the torch path the 0-d tensor itself, so that
        the step does not wait for the device (rsl_rl's logger takes tensors)."""
        return float(value) if self.arrays == "numpy" else value.detach()

    def apply_actuator_parameters(self, ids: np.ndarray) -> None:
        """Writes the rows ids of actuator_parameters into those worlds' models (after a draw, or after a caller
        set chosen values). Only with actuator randomization on: otherwise the model's values are shared."""
        if not self.cfg.domain_randomization.actuators.enabled:
            return
        parameters, dof, act = self.actuator_parameters, self._joint_dof, self._actuators
        rows = ids[:, None]
        self._dof_damping[rows, dof] = parameters.joint_damping[ids]
        self._dof_frictionloss[rows, dof] = parameters.joint_friction[ids]
        self._dof_armature[rows, dof] = parameters.armature[ids]
        self._actuator_gainprm[rows, act, 0] = parameters.kp[ids]
        self._actuator_biasprm[rows, act, 1] = -parameters.kp[ids]
        self._actuator_biasprm[rows, act, 2] = -parameters.kd[ids]
        self._actuator_forcerange[rows, act, 0] = -parameters.torque_limit[ids]
        self._actuator_forcerange[rows, act, 1] = parameters.torque_limit[ids]
        # The armature enters the mass matrix, from which MuJoCo derives constants once.
        self.batch.set_const(ids)

    def enable_terrain(self) -> None:
        """Ends flat pre-training: every world moves onto the terrain tiles (all are reset)."""
        if self._terrain_map is None:
            self._terrain_map = generate_terrain(self.cfg.terrain, self._map_rng)
        self.curricula.terrain_active = True
        self._rebind_batch()
        self._reset_worlds(self._all_worlds)
        self._randomize_episode_phase()
        self._observations = self._compute_observations(self._all_worlds)

    def _rebind_batch(self) -> None:
        """A new batch (now on the terrain) with the worlds' randomized values written into it."""
        self._build_batch()
        self._apply_world_parameters(self._all_worlds)
        self.apply_actuator_parameters(self._all_worlds)

    def _randomize_episode_phase(self) -> None:
        """Spreads the worlds' episode clocks (time limit, force window) after a reset of every world."""
        self._episode_steps[:] = self._rng.integers(0, self.max_episode_length, self.num_envs)

    def _prepare_terrain_sampling(self) -> None:
        device = self._array_device
        self._terrain_points_H = torch.from_numpy(privileged.terrain_sample_points_H().astype(np.float32)).to(device)
        terrain = self.terrain_map
        self._terrain_heights_array = self._tile_centers_W = None
        if terrain is not None:
            heights = torch.from_numpy(terrain.heights.astype(np.float32))
            self._terrain_heights_tensor = heights.to(device)[None, None]
            self._terrain_heights_array = self._on_device(terrain.heights)
            self._tile_centers_W = self._on_device(terrain.tile_centers_W)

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
            values = copy(getattr(quantities, name))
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
        quaternion = copy(qpos[:, 3:7])
        R_WB = rotation_matrix_from_quaternion(quaternion)
        v_WB_W = qvel[:, 0:3]
        foot_contact = sensordata[:, columns.foot_contact]
        return RobotQuantities(
            p_WB=copy(qpos[:, 0:3]),
            quaternion_WB=quaternion,
            R_WB=R_WB,
            v_WB_B=rotate_transposed(R_WB, v_WB_W),
            w_WB_B=copy(qvel[:, 3:6]),
            joint_positions=qpos[:, self._joint_qpos],
            joint_velocities=qvel[:, self._joint_dof],
            # The sensor gives the foot's force on the terrain; the force on the foot is its opposite.
            foot_force_W=-foot_contact[:, :, 1:4],
            p_WF=sensordata[:, columns.foot_position],
            v_WF=sensordata[:, columns.foot_velocity],
            w_WF=sensordata[:, columns.foot_angular_velocity],
            thigh_contact=sensordata[:, columns.thigh_contact],
            calf_contact=sensordata[:, columns.calf_contact],
            trunk_contact=copy(sensordata[:, columns.trunk_contact]),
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
        so one MjData of the shared model serves every world. numpy arrays on either arrays path.
        """
        model = self.training_model.model
        if self._kinematics_data is None:
            self._kinematics_data = mujoco.MjData(model)
            self._foot_geoms = [model.geom(name).id for name in constants.FOOT_GEOM_NAMES]
        data = self._kinematics_data
        velocity = np.zeros(6)
        v_WF = np.zeros((self.num_envs, len(self._foot_geoms), 3))
        w_WF = np.zeros_like(v_WF)
        qpos, qvel = host_array(self._qpos), host_array(self._qvel)
        for world in range(self.num_envs):
            data.qpos[:] = qpos[world]
            data.qvel[:] = qvel[world]
            mujoco.mj_kinematics(model, data)
            mujoco.mj_comPos(model, data)
            mujoco.mj_comVel(model, data)
            for foot, geom in enumerate(self._foot_geoms):
                mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_GEOM, geom, velocity, 0)
                w_WF[world, foot], v_WF[world, foot] = velocity[:3], velocity[3:]
        return v_WF, w_WF

    def terrain_heights(self, p_WB: np.ndarray, R_WB: np.ndarray) -> np.ndarray:
        """m; (n, 187) terrain heights at the T_t samples of n worlds.

        The same points as paloco_drake.privileged.terrain_sample_points_W and the same bilinear
        interpolation as training.env.terrain.sample_heights (a test holds them equal), in float32 torch:
        ``grid_sample`` is 5x faster here than numpy's gathers from the large map.
        """
        terrain = self.terrain_map
        if terrain is None:
            return self._zeros((p_WB.shape[0], privileged.TERRAIN_OBSERVATION_SIZE), self.xp.float32)
        yaw = to_float32_tensor(self.xp.atan2(R_WB[:, 1, 0], R_WB[:, 0, 0]))[:, None]
        p_xy = to_float32_tensor(p_WB[:, :2])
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
        return heights[0, 0] if self.arrays == "torch" else heights[0, 0].numpy()

    def _off_the_map(self, p_WB: np.ndarray) -> np.ndarray:
        """Whether each trunk has left the terrain map (there is no ground beyond it to end a fall)."""
        terrain = self.terrain_map
        if terrain is None:
            return self._zeros(p_WB.shape[0], self.xp.bool)
        size_x, size_y = terrain.size_W
        x, y = p_WB[:, 0], p_WB[:, 1]
        return (x < 0.0) | (x > size_x) | (y < 0.0) | (y > size_y)

    def foot_clearance_above_ground(self, quantities: RobotQuantities) -> np.ndarray:
        """m; (N, 4) each foot's lowest point (centre - radius) above the terrain height under its centre."""
        return quantities.p_WF[..., 2] - constants.FOOT_RADIUS - self._ground_height(quantities.p_WF[..., :2])

    def _ground_height(self, points_W: np.ndarray) -> np.ndarray:
        terrain = self.terrain_map
        if terrain is None:
            return self._zeros(tuple(points_W.shape[:-1]))
        return sample_heights(terrain, points_W, self._terrain_heights_array)

    # ----------------------------------------------------------------------------------------------
    # Resets

    def _draw_commands(self, n: int):
        """(n, 3) fresh commands: vx, vy, wz uniform in their ranges, wz 0 with zero_yaw_rate_probability, vx and vy
        0 with turn_in_place_probability."""
        commands, xp = self.cfg.commands, self.xp
        vx = self._rng.uniform(*commands.lin_vel_x, size=n)
        vy = self._rng.uniform(*commands.lin_vel_y, size=n)
        wz = self._rng.uniform(*commands.ang_vel_z, size=n)
        if commands.zero_yaw_rate_probability > 0:
            wz = xp.where(self._rng.random(n) < commands.zero_yaw_rate_probability, 0.0, wz)
        if commands.turn_in_place_probability > 0:
            in_place = self._rng.random(n) < commands.turn_in_place_probability
            vx, vy = xp.where(in_place, 0.0, vx), xp.where(in_place, 0.0, vy)
        return xp.stack([vx, vy, wz], axis=-1)

    def _sample_commands(self, ids: np.ndarray) -> None:
        if self._held_commands is not None:
            self.commands[ids] = self._held_commands[ids]
            return
        self.commands[ids] = self._draw_commands(ids.shape[0])

    def hold_commands(self, commands: np.ndarray, rebuild_observation: bool = True) -> None:
        """Gives world i the command commands[i] ((N, 3): vx m/s, vy m/s in the trunk frame, wz rad/s) from now on,
        through resets and instead of the resampling, and rebuilds the observation with it: an evaluation of many
        commands in one batch (training.evaluation.command_range). rebuild_observation False leaves the current
        observation (and H_t, which a rebuild would push o_t into a second time) as it is: the next step's
        observation carries the command, as a command changed between two policy steps does (a heading hold
        updated at every step)."""
        commands = self.xp.asarray(commands, dtype=self.commands.dtype, device=self.commands.device)
        if tuple(commands.shape) != tuple(self.commands.shape):
            raise ValueError(f"hold_commands needs {tuple(self.commands.shape)} commands, got {tuple(commands.shape)}")
        self._held_commands = commands
        self.commands[...] = commands
        if rebuild_observation:
            self._observations = self._compute_observations(self._all_worlds)

    def _reset_worlds(self, ids: np.ndarray) -> None:
        """Spawns worlds ids in the air at the default pose, on their terrain tile, with fresh episode draws."""
        n = ids.shape[0]
        if n == 0:
            return
        config, xp = self.cfg, self.xp
        if config.domain_randomization.resample_on_reset:
            new = randomize(self.nominal, self._rng, config.domain_randomization, n)
            self.world_parameters = replace_rows(self.world_parameters, ids, new)
            self._apply_world_parameters(ids)
        if config.domain_randomization.actuators.enabled:
            new_actuators = randomize_actuators(
                self.nominal_actuators,
                self._rng,
                config.domain_randomization.actuators,
                n,
                self.curricula.actuator_range_scale,
            )
            self.actuator_parameters = replace_rows(self.actuator_parameters, ids, new_actuators)
            self.apply_actuator_parameters(ids)
        self._previous_targets[ids] = self._default_joint_angles
        terrain = self.terrain_map
        if terrain is None:
            origins = self._zeros((n, 2))
        else:
            origins = self._tile_centers_W[self.curricula.terrain_levels[ids], self.curricula.terrain_columns[ids]]
        jitter = config.terrain.spawn_jitter if terrain is not None else 0.0
        spawn_xy = origins + self._rng.uniform(-jitter, jitter, size=(n, 2))
        yaw = self._rng.uniform(-np.pi, np.pi, size=n) if config.spawn_random_yaw else self._zeros(n)
        self.batch.reset_state(ids, self._initial_state)
        self._qpos[ids, 0:2] = spawn_xy
        ground = self._ground_height(spawn_xy)
        self._qpos[ids, 2] = ground + config.spawn_height
        zeros = xp.zeros_like(yaw)
        self._qpos[ids, 3:7] = xp.stack([xp.cos(yaw / 2), zeros, zeros, xp.sin(yaw / 2)], axis=-1)
        self._qpos[ids[:, None], self._joint_qpos] = self._default_joint_angles
        self.origins_W[ids, :2] = spawn_xy
        self.origins_W[ids, 2] = ground
        # Sensors (contacts, foot positions) of the new state, so that the first observation is of it.
        self.batch.forward(ids)

        self._episode_steps[ids] = 0
        self._sample_commands(ids)
        self._draw_heading_holds(ids, yaw)
        self.actions[ids] = 0.0
        self.last_joint_velocities[ids] = 0.0
        self.episode_forces_W[ids] = perturbation.sample_episode_forces(
            self._rng, n, self.curricula.max_force_xy, config.perturbation.force_z
        )
        self.applied_force_W[ids] = 0.0
        self.pulse_force_W[ids] = 0.0
        self.pulse_steps_left[ids] = 0
        self.hit_heading_steps_left[ids] = 0
        self.heading_error_since_hit[ids] = 0.0
        self.force_history_B[ids] = 0.0
        self.gait.reset(ids)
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
        self._qpos[world] = self.xp.asarray(qpos, dtype=self._qpos.dtype, device=self._qpos.device)
        self._qvel[world] = self.xp.asarray(qvel, dtype=self._qvel.dtype, device=self._qvel.device)

    # ----------------------------------------------------------------------------------------------
    # Observations

    def noise_free_observation(self, ids: np.ndarray | None = None) -> np.ndarray:
        """o_t (n, 45) of the current state, commands and last actions, without noise (float64 on the numpy path,
        the simulator's precision on the torch path)."""
        ids = self._all_worlds if ids is None else ids
        qpos, qvel = self._qpos[ids], self._qvel[ids]
        return proprioceptive_observation(
            w_WB_B=qvel[:, 3:6],
            quaternion_WB_wxyz=qpos[:, 3:7],
            command=self.commands[ids],
            joint_positions=qpos[:, self._joint_qpos],
            joint_velocities=qvel[:, self._joint_dof],
            last_action=self.actions[ids],
        )

    def _compute_observations(
        self, reset_ids: np.ndarray, quantities: RobotQuantities | None = None, heights: np.ndarray | None = None
    ) -> TensorDict:
        """The observation groups of the current state; quantities and heights of the step are reused,
        except for the worlds just reset, whose rows are read again."""
        if quantities is None or heights is None:
            quantities = self._read_quantities()
            heights = self.terrain_heights(quantities.p_WB, quantities.R_WB)
        elif reset_ids.shape[0]:
            quantities = self._splice_quantities(quantities, reset_ids, self._read_quantities(reset_ids))
            heights = copy(heights)
            heights[reset_ids] = self.terrain_heights(quantities.p_WB[reset_ids], quantities.R_WB[reset_ids])
        foot_force_B = rotate_transposed(quantities.R_WB[:, None], quantities.foot_force_W)
        state = privileged.state_observation(
            v_WB_B=quantities.v_WB_B,
            added_mass=self.world_parameters.added_mass,
            friction=self.world_parameters.friction,
            com_displacement_B=self.world_parameters.com_displacement_B,
            foot_forces_B=foot_force_B,
            thigh_contact=quantities.thigh_contact > 0,
            calf_contact=quantities.calf_contact > 0,
        )
        if self.cfg.domain_randomization.actuators.observed:
            state = self.xp.concat([state, self.actuator_observation()], axis=-1)
        return self._observation_builder.build(
            self.noise_free_observation(), self.force_history_B, quantities.p_WB[:, 2], heights, state, reset_ids
        )

    def actuator_observation(self) -> np.ndarray:
        """A_t (N, 12) of the worlds' current joints and motors (paloco_drake.privileged.actuator_observation)."""
        parameters, nominal, xp = self.actuator_parameters, self.nominal_actuators, self.xp
        per_leg = (self.num_envs, constants.NUM_LEGS, len(constants.JOINT_KINDS))
        damping = xp.reshape(parameters.joint_damping, per_leg)
        thigh_calf = damping[:, :, constant(THIGH_AND_CALF_KINDS, damping)]
        return privileged.actuator_observation(
            leg_joint_damping=xp.mean(thigh_calf, axis=-1),
            leg_joint_friction=xp.mean(xp.reshape(parameters.joint_friction, per_leg), axis=-1),
            kp_ratio=xp.mean(parameters.kp / nominal.kp, axis=-1),
            kd_ratio=xp.mean(parameters.kd / nominal.kd, axis=-1),
            motor_strength=xp.mean(parameters.torque_limit / nominal.torque_limit, axis=-1),
            delay_steps=parameters.delay_steps,
        )

    def get_observations(self) -> TensorDict:
        return self._observations

    # ----------------------------------------------------------------------------------------------
    # Step: the named parts, in order

    def step(self, actions: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, dict]:
        clock = time.perf_counter()
        last_actions = self.actions
        self._apply_actions(actions)
        self._apply_perturbations()
        clock = self._tick("actions", clock)

        failed = self._step_physics()
        clock = self._tick("physics", clock)

        self._episode_steps += 1
        self.episode_step_count += 1
        quantities = self._read_quantities()
        failed |= self._simulation_failures()
        self._update_force_history(quantities.R_WB)
        self._update_hit_headings(quantities.R_WB)
        gait = self.gait.update(quantities.foot_force_W)
        clock = self._tick("state", clock)

        terrain_heights = self.terrain_heights(quantities.p_WB, quantities.R_WB)
        rewards, log = self._compute_rewards(quantities, gait, terrain_heights, last_actions, failed)
        self.last_joint_velocities = quantities.joint_velocities
        clock = self._tick("rewards", clock)

        terminated, timed_out = self._check_terminations(quantities, failed)
        reset_ids, done, timed_out = self._end_episodes(terminated, timed_out, log)
        resampled = self._resample_commands(done)
        self._update_heading_holds(resampled, done, quantities.R_WB)
        clock = self._tick("resets", clock)

        self._observations = self._compute_observations(reset_ids, quantities, terrain_heights)
        log.update(self.curricula.log())
        # A blown-up simulation is reset like a fall; the count is logged so that a run can see how often.
        log["env/simulation_failures"] = self._log_value(self.xp.sum(failed))
        if self.cfg.domain_randomization.actuators.enabled:
            log.update(self._actuator_log())
        extras = {"time_outs": self._tensor(timed_out), "log": log, "simulation_failed": self._tensor(failed)}
        self._tick("observations", clock)
        self.timing_steps += 1
        return self._observations, self._tensor(to_float32_tensor(rewards)), self._tensor(done), extras

    def _tensor(self, array) -> torch.Tensor:
        """array as a torch tensor on the env's device, as the observations (a numpy array is wrapped, not
        copied, on the CPU)."""
        tensor = array if isinstance(array, torch.Tensor) else torch.from_numpy(array)
        return tensor.to(self.device)

    def _apply_actions(self, actions: torch.Tensor) -> None:
        """Clipped actions -> joint targets q* in the batch's ctrl rows (the PD runs inside MuJoCo)."""
        if self.arrays == "torch":
            actions = actions.detach().to(device=self._qpos.device, dtype=self._qpos.dtype)
        else:
            actions = actions.detach().cpu().numpy().astype(np.float64)
        self.actions = clip_action(actions, self.cfg.action_clip)
        self._targets = joint_targets_from_action(self.actions)
        self._ctrl[:, self._actuators] = self._targets

    def _apply_perturbations(self) -> None:
        """Due kicks change the trunk velocity and may start a force pulse; the episode's constant force acts inside
        its window, the pulses on top of it."""
        config, xp, N = self.cfg.perturbation, self.xp, self.num_envs
        # Draws for every world and a select by the due mask (indices of the due worlds would wait for the device);
        # whether any world is due is known on the host.
        if self.kick_clock.any_due():
            due = self.kick_clock.due()[:, None]
            # The kick sets the trunk's angular velocity (trunk frame), as the authors' code does.
            kicks = perturbation.sample_kicks(self._rng, N, config.kick_max_angular_velocity)
            self._qvel[:, 3:6] = xp.where(due, kicks, self._qvel[:, 3:6])
            if config.kick_max_linear_velocity_xy > 0.0:
                # An impulse: the horizontal trunk velocity (world frame) changes by a random amount.
                impulses = perturbation.sample_linear_kicks(self._rng, N, config.kick_max_linear_velocity_xy)
                self._qvel[:, 0:2] += xp.where(due, impulses, 0.0)
            if config.pulse_max_impulse_xy > 0.0:
                max_impulse = config.pulse_max_impulse_xy * self.max_force_xy / config.max_force_xy_limit
                pulses = perturbation.sample_force_pulses(self._rng, N, max_impulse, self._pulse_steps * self.dt)
                self.pulse_force_W = xp.where(due, pulses, self.pulse_force_W)
                self.pulse_steps_left = xp.where(due[:, 0], self._pulse_steps, self.pulse_steps_left)
            if self._tracks_hit_heading:
                # The heading before the kick's physics steps: the kick itself may set a yaw rate.
                yaw = yaw_from_quaternion(self._qpos[:, 3:7])
                self.hit_heading_reference = xp.where(due[:, 0], yaw, self.hit_heading_reference)
                self.hit_heading_steps_left = xp.where(due[:, 0], self._hit_heading_steps, self.hit_heading_steps_left)
        self.kick_clock.advance()
        active = perturbation.force_window_active(self._episode_steps, self.max_episode_length, config.window)
        self.applied_force_W = self.episode_forces_W * active[:, None]
        if config.pulse_max_impulse_xy > 0.0:
            pulsing = (self.pulse_steps_left > 0)[:, None]
            self.applied_force_W = self.applied_force_W + xp.where(pulsing, self.pulse_force_W, 0.0)
            self.pulse_steps_left = xp.clip(self.pulse_steps_left - 1, min=0)
        self._xfrc_applied[:, self.training_model.trunk_body, 0:3] = self.applied_force_W

    def _step_physics(self) -> np.ndarray:
        """decimation physics steps of every world; (N,) whether a world's simulation failed.

        A world with an action delay keeps its previous joint targets for the first physics step. With the joints
        and motors randomized the first step is always a call of its own (whichever worlds are delayed: asking
        would wait for the device), which steps the physics as one call would."""
        decimation, xp = self.cfg.physics.decimation, self.xp
        failed = self._zeros(self.num_envs, xp.bool)
        if self.cfg.domain_randomization.actuators.enabled:
            delayed = (self.actuator_parameters.delay_steps > 0)[:, None]
            self._ctrl[:, self._actuators] = xp.where(delayed, self._previous_targets, self._targets)
            failed |= self.batch.step(1)
            self._ctrl[:, self._actuators] = self._targets
            decimation -= 1
        if decimation > 0:
            failed |= self.batch.step(decimation)
        self._previous_targets = self._targets
        return failed

    def _simulation_failures(self) -> np.ndarray:
        """(N,) worlds whose simulation blew up (training.env.backends.PhysicsBatch.failures)."""
        return self.batch.failures()

    def _update_force_history(self, R_WB: np.ndarray) -> None:
        """F_t's window: the applied force of the step in the trunk frame, newest last."""
        # From a copy: torch does not shift a tensor into itself in place.
        self.force_history_B[:, :-1] = copy(self.force_history_B[:, 1:])
        self.force_history_B[:, -1] = rotate_transposed(R_WB, self.applied_force_W)

    def _update_hit_headings(self, R_WB: np.ndarray) -> None:
        """The heading error a hit left (hit_heading's input), after the step's physics: each world inside a kick's
        window turns its reference by the step's commanded yaw rate and compares its yaw (from R_WB, (N, 3, 3))."""
        if not self._tracks_hit_heading:
            return
        xp = self.xp
        inside = self.hit_heading_steps_left > 0
        self.hit_heading_reference = wrap_angle(self.hit_heading_reference + self.commands[:, 2] * self.dt)
        error = wrap_angle(yaw_from_rotation_matrix(R_WB) - self.hit_heading_reference)
        self.heading_error_since_hit = xp.where(inside, error, 0.0)
        self.hit_heading_steps_left = xp.clip(self.hit_heading_steps_left - 1, min=0)

    def _foot_positions_in_hip_frames(self, quantities: RobotQuantities) -> np.ndarray:
        """(N, 4, 2) m; each foot relative to its hip, in the yaw-aligned frame (foot_end_position's input)."""
        R_WB, xp = quantities.R_WB, self.xp
        yaw = xp.atan2(R_WB[:, 1, 0], R_WB[:, 0, 0])
        cos_yaw, sin_yaw = xp.cos(yaw)[:, None], xp.sin(yaw)[:, None]
        p_WH = quantities.p_WB[:, None, :] + rotate(R_WB[:, None], constant(constants.p_TrunkHip_Trunk, R_WB))
        p_HipFoot_W = quantities.p_WF - p_WH
        return xp.stack(
            [
                cos_yaw * p_HipFoot_W[..., 0] + sin_yaw * p_HipFoot_W[..., 1],
                -sin_yaw * p_HipFoot_W[..., 0] + cos_yaw * p_HipFoot_W[..., 1],
            ],
            axis=-1,
        )

    def _compute_rewards(
        self,
        quantities: RobotQuantities,
        gait: GaitStep,
        terrain_heights: np.ndarray,
        last_actions: np.ndarray,
        failed: np.ndarray,
    ) -> tuple[np.ndarray, dict[str, float]]:
        """(N,) rewards (0 for failed worlds) and the log of each weighted term; accumulates episode tracking."""
        config, xp = self.cfg.rewards, self.xp
        inputs = RewardInputs(
            command=self.commands,
            v_WB_B=quantities.v_WB_B,
            w_WB_B=quantities.w_WB_B,
            projected_gravity=-quantities.R_WB[:, 2, :],
            # legged_gym's trunk height: above the mean terrain height of the T_t samples.
            # (the float32 samples averaged in the trunk position's precision: alike on numpy and torch)
            trunk_height_above_terrain=quantities.p_WB[:, 2]
            - xp.mean(xp.astype(terrain_heights, quantities.p_WB.dtype), axis=1),
            joint_positions=quantities.joint_positions,
            joint_velocities=quantities.joint_velocities,
            last_joint_velocities=self.last_joint_velocities,
            joint_torques=quantities.joint_torques,
            actions=self.actions,
            last_actions=last_actions,
            thigh_contact=quantities.thigh_contact,
            calf_contact=quantities.calf_contact,
            foot_contact=xp.astype(gait.foot_contact, self.commands.dtype),
            air_time_at_touchdown=gait.air_time_at_touchdown,
            first_contact=xp.astype(gait.first_contact, self.commands.dtype),
            p_HipFoot_H_xy=self._foot_positions_in_hip_frames(quantities),
            v_foot_W_xy=quantities.v_WF[..., :2],
            foot_duty_average=self.gait.foot_duty_average,
            foot_clearance_above_ground=self.foot_clearance_above_ground(quantities),
            heading_error_since_hit=self.heading_error_since_hit,
        )
        rewards, weighted_terms = compute_rewards(
            inputs, self._reward_parameters, self.reward_weights(), config.only_positive_total
        )
        # The curricula's score, with its own kernel (rewards.curriculum_tracking_sigma), not the reward's.
        tracking = xp.exp(
            -xp.sum((self.commands[:, :2] - quantities.v_WB_B[:, :2]) ** 2, axis=1) / self._curriculum_tracking_sigma
        )
        rewards = xp.where(failed, 0.0, rewards)
        tracking = xp.where(failed, 0.0, tracking)
        self.episode_tracking_sum += tracking
        log = {f"reward/{name}": self._finite_mean(values) for name, values in weighted_terms.items()}
        return rewards, log

    def reward_weights(self) -> dict[str, float]:
        """The weights in force: the config's, those of rewards.shaping_terms times the shaping curriculum's scale."""
        config, scale = self.cfg.rewards, self.curricula.shaping_scale
        return {
            name: weight * scale if name in config.shaping_terms else weight for name, weight in config.weights.items()
        }

    def _finite_mean(self, values):
        """The mean of a reward term over the worlds, a non-finite value counted as 0 (a log figure)."""
        if self.arrays == "numpy":
            return float(np.mean(np.nan_to_num(values)))
        return self._log_value(torch.nan_to_num(values).mean())

    def _check_terminations(self, quantities: RobotQuantities, failed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(terminated, timed_out): the trunk touched the ground, the simulation failed or the trunk left the
        map; or the time limit (a time-out bootstraps, a termination does not)."""
        terminated = (quantities.trunk_contact > 0) | failed | self._off_the_map(quantities.p_WB)
        timed_out = (self._episode_steps >= self.max_episode_length) & ~terminated
        return terminated, timed_out

    def _end_episodes(
        self, terminated: np.ndarray, timed_out: np.ndarray, log: dict[str, float]
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Scores the episodes that ended, lets the curricula decide, resets those worlds (or all of them when
        flat pre-training ends). Returns (reset ids, done, timed_out)."""
        xp = self.xp
        done = terminated | timed_out
        reset_ids = flatnonzero(done)
        self.curricula.tick()
        if reset_ids.shape[0] == 0:
            return reset_ids, done, timed_out
        episode_steps = self._episode_steps
        # A fall counts against tracking: its episode is scored over the full time limit.
        scored_steps = xp.where(timed_out[reset_ids], self.episode_step_count[reset_ids], self.max_episode_length)
        episode_tracking = self.episode_tracking_sum[reset_ids] / xp.clip(scored_steps, min=1)
        log["episode/tracking_lin_vel"] = self._log_value(xp.mean(episode_tracking))
        log["episode/length_s"] = self._log_value(xp.mean(xp.astype(episode_steps[reset_ids], xp.float64)) * self.dt)
        log["episode/terminated"] = self._log_value(xp.mean(xp.astype(terminated[reset_ids], xp.float64)))
        pushed = xp.any(self.applied_force_W[reset_ids] != 0.0, axis=1)
        self.curricula.end_episodes(reset_ids, timed_out[reset_ids], terminated[reset_ids], episode_tracking, pushed)
        if self.curricula.check_due:
            decision = self.curricula.decide()
            log["curriculum/interval_tracking_lin_vel"] = decision.mean_tracking
            if decision.start_terrain:
                self.enable_terrain()
                # Every world was moved; those not already ending count as time-outs (no terminal state).
                return self._all_worlds, xp.ones_like(done), ~terminated
        self._reset_worlds(reset_ids)
        return reset_ids, done, timed_out

    def _resample_commands(self, done: np.ndarray):
        """Commands are redrawn every resampling period within an episode. Returns the (N,) mask of the worlds
        redrawn (None while commands are held)."""
        # Fresh commands for every world and a select, as for the kicks.
        if self._held_commands is not None:
            return None
        resample = (self._episode_steps % self._command_resampling_steps == 0) & ~done
        self.commands[...] = self.xp.where(resample[:, None], self._draw_commands(self.num_envs), self.commands)
        return resample

    def _draw_heading_holds(self, ids: np.ndarray, heading: np.ndarray) -> None:
        """Worlds ids, given fresh commands at a reset, draw whether they hold a heading near `heading` (rad, (n,):
        their spawn yaw, which is then their yaw); a held heading's yaw rate starts at the heading hold's for its
        target (0 with the default heading_target_range of 0)."""
        commands = self.cfg.commands
        if commands.heading_hold_probability <= 0 or self._held_commands is not None:
            return
        holds = self._rng.random(ids.shape[0]) < commands.heading_hold_probability
        self._holds_heading[ids] = holds
        self._target_heading[ids] = self._held_heading_targets(heading)
        low, high = commands.ang_vel_z
        wz = heading_hold_yaw_rate(self._target_heading[ids], heading, HEADING_HOLD_GAIN, max(abs(low), abs(high)))
        self.commands[ids, 2] = self.xp.where(holds, self.xp.clip(wz, low, high), self.commands[ids, 2])

    def _held_heading_targets(self, heading):
        """rad, heading's shape; the targets of heading holds drawn at `heading` (rad): heading turned by an offset
        uniform in +-CommandConfig.heading_target_range (which draws nothing at a range of 0, so that the stream
        stays as it was without targets)."""
        target_range = self.cfg.commands.heading_target_range
        if target_range <= 0:
            return heading
        return heading + self._rng.uniform(-target_range, target_range, size=heading.shape[0])

    def _update_heading_holds(self, resampled, done: np.ndarray, R_WB: np.ndarray) -> None:
        """Heading holds after the step's resets and redraws: each redrawn world (resampled) draws whether its new
        command holds the heading it has now; then every holding world's yaw-rate command is the heading hold's
        (paloco_drake.heading) from its yaw now (R_WB: (N, 3, 3)), so that the next observation and the reward
        after it carry it. Worlds just reset (done) keep their fresh command: R_WB is their state before the
        reset."""
        commands = self.cfg.commands
        if commands.heading_hold_probability <= 0 or resampled is None:
            return
        xp = self.xp
        yaw = yaw_from_rotation_matrix(R_WB)
        holds = self._rng.random(self.num_envs) < commands.heading_hold_probability
        self._holds_heading = xp.where(resampled, holds, self._holds_heading)
        self._target_heading = xp.where(resampled, self._held_heading_targets(yaw), self._target_heading)
        low, high = commands.ang_vel_z
        wz = heading_hold_yaw_rate(self._target_heading, yaw, HEADING_HOLD_GAIN, max(abs(low), abs(high)))
        steering = self._holds_heading & ~done
        self.commands[:, 2] = xp.where(steering, xp.clip(wz, low, high), self.commands[:, 2])

    # ----------------------------------------------------------------------------------------------
    # Curricula in checkpoints (training.stages.runner saves and restores them beside the networks)

    def curriculum_state(self) -> dict:
        """The curricula and the env's random generator, as plain values and tensors."""
        rng_state = self._rng.state() if self.arrays == "torch" else self._rng.bit_generator.state
        return {**self.curricula.state_dict(), "rng_state": rng_state}

    def load_curriculum_state(self, state: dict) -> None:
        """Continues from curriculum_state(): force level, terrain stage and levels; the worlds are reset."""
        self.curricula.load_state_dict(state)
        self._load_random_state(state["rng_state"])
        if state["terrain_active"] and not self.terrain_active:
            self.enable_terrain()
        else:
            self._reset_worlds(self._all_worlds)
            self._randomize_episode_phase()
            self._observations = self._compute_observations(self._all_worlds)

    def _load_random_state(self, rng_state: dict) -> None:
        """A random state of a checkpoint; one saved by the other arrays path is refused by name."""
        from_torch = "generator" in rng_state
        if from_torch != (self.arrays == "torch"):
            made, here = ("torch", "numpy") if from_torch else ("numpy", "torch")
            raise BackendError(
                f"the checkpoint's random stream was saved by the {made} arrays path; this env runs physics.arrays "
                f"{here!r}: set physics.arrays to {made!r} to resume it"
            )
        if from_torch:
            self._rng.set_state(rng_state)
        else:
            self._rng.bit_generator.state = rng_state

    def reseed_random_stream(self, seed) -> None:
        """Restarts the env's random stream (draws, noise, curricula) from seed (an int or a tuple of ints), in
        place: e.g. each process of a distributed run after loading process 0's checkpoint."""
        if self.arrays == "torch":
            self._rng.seed(seed)
        else:
            self._rng.bit_generator.state = np.random.default_rng(seed).bit_generator.state

    def _tick(self, section: str, since: float) -> float:
        now = time.perf_counter()
        self.timing[section] += now - since
        return now

    def reset_timing(self) -> None:
        self.timing = dict.fromkeys(TIMING_SECTIONS, 0.0)
        self.timing_steps = 0

    def close(self) -> None:
        self.batch = None


__all__ = ["Go1MujocoEnv", "OBSERVATION_GROUPS", "WorldParameters"]
