"""Configuration of the batched MuJoCo training env: typed, frozen dataclasses loaded from YAML.

Presets live in ``training/presets/<name>.yaml`` and only name what differs from the
defaults below. The defaults are the paper's numbers (its tables are the specification;
where its authors' code differs, the choice is stated in the field's docstring). Loading
rejects an unknown key or a value of the wrong type with a message that names it.

Only the env is configured here; the learning algorithm has its own config (kept apart, as
rsl_rl keeps ``env.cfg`` apart from the runner's).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from paloco_drake import privileged
from paloco_drake.action import DEFAULT_ACTION_CLIP
from paloco_drake.cli import SEED_LIMIT
from paloco_drake.models.go1 import constants
from paloco_drake.observation import TRAINED_COMMAND_LIMITS
from paloco_drake.typed_yaml import (
    ConfigError,
    from_plain,
    merge_overrides,
    require,
    require_fraction,
    require_non_negative,
    require_one_of,
    require_ordered,
    require_positive,
)
from training.env.backends import ARRAY_LIBRARIES, BACKENDS
from training.typed_config import read_preset

TERRAIN_MODES = ("flat", "curriculum", "flat_then_curriculum")
STAIR_RISERS = ("ramp", "box")
"""How the stairs tiles' risers are made (TerrainCurriculumConfig.stair_risers)."""

PAPER_REWARD_WEIGHTS: dict[str, float] = {
    "tracking_lin_vel": 1.0,
    "tracking_ang_vel": 0.5,
    "lin_vel_z": -2.0,
    "ang_vel_xy": -0.05,
    "orientation": -1.0,
    "base_height": -5.0,
    "dof_acc": -1.0e-7,
    "torques": -2.0e-4,
    "action_rate": -0.005,
    "collision": -0.001,
    "feet_air_time": 1.0,
    "foot_end_position": 0.3,
    "dof_pos_limits": -1.0,
}
"""The paper's reward table, plus joint position limits (-1, from its authors' code)."""


@dataclass(frozen=True)
class PhysicsConfig:
    """MuJoCo model and solver options (the contact choice is explained in training/env/model.py)."""

    time_step: float = constants.SIMULATION_TIME_STEP
    """s; physics and PD rate."""
    decimation: int = constants.POLICY_DECIMATION
    """Physics steps per policy step."""
    cone: str = "pyramidal"
    """Friction cone, 'pyramidal' or 'elliptic' (elliptic with impratio 100 costs about 2.3x speed here)."""
    impratio: float = 10.0
    """Frictional-to-normal constraint impedance ratio; 1 (MuJoCo's default) lets standing feet creep."""
    solver_iterations: int = 20
    """Newton iterations per step at most (it usually stops on the tolerance after 2 to 4)."""
    solver_tolerance: float = 1.0e-8
    """Newton solver tolerance."""
    line_search_iterations: int = 20
    """Line-search iterations per Newton iteration at most."""
    num_threads: int = 2
    """Threads of the batch's pool (the machine's cores; the mujoco backend)."""
    backend: str = "mujoco"
    """'mujoco': C MuJoCo's mujoco.batch on the CPU (float64); 'warp': MuJoCo Warp (float32) on ``device``
    (training/env/backends.py; ``pip install mujoco-warp``)."""
    device: str = "cpu"
    """The warp backend's device: 'cpu' (correctness tests; slow), 'cuda' or 'cuda:<n>'."""
    arrays: str = "auto"
    """The arrays the env's own arithmetic (observations, rewards, resets, ...) runs on: 'numpy' on the host (with
    the warp backend on a GPU its arrays are then host mirrors, copied around every call), 'torch' tensors over the
    simulator's own arrays on its device (no copies in the step loop; float32 with warp, float64 with mujoco), or
    'auto': torch on a GPU, numpy on the CPU."""
    warp_contacts_per_world: int = 32
    """Contacts the warp backend allocates per world (a Go1 on stairs has about 12; overflow fails a world)."""
    warp_constraints_per_world: int = 192
    """Constraint rows the warp backend allocates per world (pyramidal contacts take 4 each, plus joint
    limits and friction loss)."""

    def __post_init__(self) -> None:
        require_positive(self, "time_step", "decimation", "impratio", "solver_iterations", "solver_tolerance")
        require_positive(self, "line_search_iterations", "num_threads")
        require_positive(self, "warp_contacts_per_world", "warp_constraints_per_world")
        require_one_of(self, "cone", ("pyramidal", "elliptic"))
        require_one_of(self, "backend", BACKENDS)
        require_one_of(self, "arrays", ARRAY_LIBRARIES)
        require(
            self.device == "cpu" or self.device == "cuda" or self.device.startswith("cuda:"),
            "device",
            self.device,
            "must be 'cpu', 'cuda' or 'cuda:<n>'",
        )
        require(
            self.backend == "warp" or self.device == "cpu",
            "device",
            self.device,
            "needs backend 'warp' (the mujoco backend runs on the CPU)",
        )


@dataclass(frozen=True)
class CommandConfig:
    lin_vel_x: tuple[float, float] = (-TRAINED_COMMAND_LIMITS[0], TRAINED_COMMAND_LIMITS[0])
    """m/s; range of the forward velocity command (the paper's; paloco_drake.observation.TRAINED_COMMAND_LIMITS)."""
    lin_vel_y: tuple[float, float] = (-TRAINED_COMMAND_LIMITS[1], TRAINED_COMMAND_LIMITS[1])
    """m/s; range of the lateral velocity command."""
    ang_vel_z: tuple[float, float] = (-TRAINED_COMMAND_LIMITS[2], TRAINED_COMMAND_LIMITS[2])
    """rad/s; range of the yaw rate command."""
    resampling_time: float = 10.0
    """s; a world draws a new command this often (and at each reset)."""
    zero_yaw_rate_probability: float = 0.0
    """Chance that a drawn command's yaw rate is exactly 0 (its velocities still drawn): walking straight is the
    most common command a user gives, and a policy that only ever sees a continuum of yaw rates learns no
    special care for 0, so it keeps a small turning bias there."""

    turn_in_place_probability: float = 0.0
    """Chance that a drawn command's velocities are exactly 0 (its yaw rate still drawn): with both velocities
    uniform in +-1 m/s, |v*_xy| < 0.1 (a turn in place) is 0.8 % of the commands, and policies trained so turned in
    place at 0.30 rad/s under a 0.5 rad/s command, shuffling with their feet down 70-87 % of the time
    (experiments/yaw_tracking/)."""

    heading_hold_probability: float = 0.0
    """Chance that a drawn command holds the heading the world has when it is drawn: its yaw rate is then, at every
    policy step, the heading hold's (paloco_drake.heading: wz = clip(0.5 wrap(target - yaw)), within ang_vel_z)
    instead of a drawn one, as legged_gym's heading command and Drake's HeadingHold steer. A yaw-rate command
    rewards no heading: a hit that turns the robot and a straight walk at the new heading afterwards earn the whole
    tracking reward, while the lateral offset LO, measured along a line fixed at the hit, counts the turn
    (experiments/from_scratch_recipe/). A held heading makes the turn cost reward until it is undone. It replaces the
    drawn yaw rate of any command, a turn in place's too (which then stands, holding its heading): of the drawn
    commands a share (1 - heading_hold_probability) (1 - zero_yaw_rate_probability) asks for a yaw rate. The target
    is the current heading turned by an offset drawn within heading_target_range, so with the default range of 0 a
    held heading starts at wz = 0, which ang_vel_z must include."""

    heading_target_range: float = 0.0
    """rad, in [0, pi]; a held heading's target is the heading the world has when the command is drawn, turned by an
    offset drawn uniformly in +-heading_target_range. At 0 a held heading only holds the course (and asks for no
    turn until something turns the robot); at pi the target is a uniformly drawn heading, legged_gym's heading
    command, whose yaw rate asks for a turn that ends at the target, so the commands keep turning."""

    def __post_init__(self) -> None:
        require_ordered(self, "lin_vel_x", "lin_vel_y", "ang_vel_z")
        require_positive(self, "resampling_time")
        require_fraction(self, "zero_yaw_rate_probability", "turn_in_place_probability", "heading_hold_probability")
        require(
            0.0 <= self.heading_target_range <= math.pi,
            "heading_target_range",
            self.heading_target_range,
            "must lie in [0, pi] rad",
        )
        if self.heading_hold_probability > 0:
            low, high = self.ang_vel_z
            require(low <= 0.0 <= high, "ang_vel_z", self.ang_vel_z, "must include 0 when heading_hold_probability > 0")


JOINT_LOSS_DRAWS = ("leg", "world")


@dataclass(frozen=True)
class ScaleCurriculumConfig:
    """A scale in [0, 1] that grows by ``step`` at each curriculum check whose mean episode tracking passes
    ``tracking_threshold`` (the force curriculum's rule, training.env.curricula), from ``start``; 1 is the configured
    value itself, so ``start: 1`` (the default) is no curriculum."""

    start: float = 1.0
    """The scale a new run begins at."""
    step: float = 0.2
    """Added at each check that passes the threshold; the scale stops at 1."""
    tracking_threshold: float = 0.6
    """Mean episode tracking (the curricula's kernel, 0..1) of the interval's finished episodes above which the scale
    grows."""

    def __post_init__(self) -> None:
        require_fraction(self, "start", "tracking_threshold")
        require(0.0 < self.step <= 1.0, "step", self.step, "must be in (0, 1]")


@dataclass(frozen=True)
class ActuatorRandomizationConfig:
    """Joints and motors drawn anew for every episode of every world; a range left None is not randomized (the
    model's value, no random draw). o_t and the action mapping stay as they are. With ``observed`` the draws
    also reach the teacher and the critic as A_t (paloco_drake.privileged.ACTUATOR_TERMS), appended to S_t, as
    motor strength is in other privileged-learning work; the student reads them from H_t, as the rest of S_t."""

    joint_damping: tuple[float, float] | None = None
    """N m s/rad; viscous damping of the thigh and calf joints (published Go1 models: 1 to 2)."""
    abduction_damping_factor: float = constants.ABDUCTION_DAMPING_FACTOR
    """The hip abduction joints' damping is this times the draw for the leg's other joints."""
    joint_friction: tuple[float, float] | None = None
    """N m; dry friction (MuJoCo's frictionloss) of every joint."""
    joint_loss_draws: str = "leg"
    """How the damping and friction are drawn: 'leg' (a damping draw per leg, a friction draw per joint) or
    'world' (one damping and one friction draw per world, every joint alike). With per-leg draws a world whose
    four legs are all heavily damped is rare (all four above 2 of 2.5 N m s/rad: 0.2^4 = 0.16 %), and a policy
    meets a whole damped robot, as a real one is, almost never in training."""
    armature: tuple[float, float] | None = None
    """kg m^2; rotor inertia reflected at every joint (the model's: 0.01)."""
    kp_factor: tuple[float, float] | None = None
    """Multiplies the PD's Kp, per world."""
    kd_factor: tuple[float, float] | None = None
    """Multiplies the PD's Kd, per world."""
    motor_strength: tuple[float, float] | None = None
    """Multiplies the motors' output and their torque limits, per world."""
    action_delay_probability: float = 0.0
    """Chance per episode that a world's new joint targets reach its PD one physics step late (else at once)."""
    model_joint_probability: float = 0.0
    """Chance per episode that a world keeps the model's joints and motors (no damping or friction, the model's
    armature, gains and torque limits, no delay) instead of its draws."""
    observed: bool = False
    """The state group is S_t followed by A_t (40) instead of S_t (28): teachers can adapt to the joints and
    motors they drew instead of averaging over them (a teacher and its student and residual runs agree on it)."""
    range_curriculum: ScaleCurriculumConfig = field(default_factory=ScaleCurriculumConfig)
    """Every draw is pulled towards the model's value by a scale s: value = model + s (draw - model), and the delay's
    chance is s times its probability; s grows with tracking (ScaleCurriculumConfig). With s starting at 0 a new
    policy first learns to walk on the model's joints and motors and meets the heavy damping and weak motors
    (2.5 N m s/rad is 25 N m at 10 rad/s, more than the 23.7 N m torque limit) only once it walks: a cpu teacher
    trained from scratch under the full ranges from the start stood still (vx 0.000 after 552 iterations)."""

    @property
    def enabled(self) -> bool:
        ranges = (self.joint_damping, self.joint_friction, self.armature, self.kp_factor, self.kd_factor)
        return any(value is not None for value in (*ranges, self.motor_strength)) or self.action_delay_probability > 0

    def __post_init__(self) -> None:
        for name in ("joint_damping", "joint_friction", "armature", "kp_factor", "kd_factor", "motor_strength"):
            if getattr(self, name) is not None:
                require_ordered(self, name)
                require_non_negative(self, name)
        for name in ("kp_factor", "kd_factor", "motor_strength"):
            value = getattr(self, name)
            require(value is None or value[0] > 0, name, value, "must be positive factors")
        require_non_negative(self, "abduction_damping_factor")
        require_fraction(self, "action_delay_probability", "model_joint_probability")
        require_one_of(self, "joint_loss_draws", JOINT_LOSS_DRAWS)


@dataclass(frozen=True)
class DomainRandomizationConfig:
    added_mass: tuple[float, float] = (-1.0, 1.0)
    """kg; added to the trunk's nominal mass."""
    com_displacement: tuple[float, float] = (-0.03, 0.03)
    """m; per axis, added to the trunk's nominal COM (trunk frame)."""
    friction: tuple[float, float] = (0.25, 1.5)
    """Ground friction coefficient (the ground's geom has priority, so it is the contact's)."""
    resample_on_reset: bool = False
    """False: each world keeps the parameters drawn at start-up (as the authors' code does); True: redraw
    them at every reset of the world."""
    actuators: ActuatorRandomizationConfig = field(default_factory=ActuatorRandomizationConfig)
    """Joint and motor parameters, drawn for every episode."""

    def __post_init__(self) -> None:
        require_ordered(self, "added_mass", "com_displacement", "friction")
        require_non_negative(self, "friction")


@dataclass(frozen=True)
class NoiseConfig:
    noise_level: float = 1.0
    """Multiplies every noise amplitude; 0 turns observation noise off."""
    height_noise: float = privileged.TERRAIN_NOISE
    """m; half-width of the uniform noise on T_t's heights (before the x5 scale)."""
    force_noise: float = privileged.FORCE_NOISE
    """N; half-width of the uniform noise on F_t's components (before scaling)."""

    def __post_init__(self) -> None:
        require_non_negative(self, "noise_level", "height_noise", "force_noise")


@dataclass(frozen=True)
class PerturbationConfig:
    window: tuple[float, float] = (0.60, 0.95)
    """Fraction of each episode during which the constant force is applied."""
    max_force_xy_start: float = 5.0
    """N; the curriculum's starting Fmax (Fx, Fy uniform in +-Fmax)."""
    max_force_xy_limit: float = 60.0
    """N; the curriculum's cap on Fmax."""
    max_force_xy_increment: float = 3.0
    """N; Fmax grows by this when velocity tracking passes the threshold."""
    force_z: float = 10.0
    """N; Fz uniform in +-this."""
    tracking_threshold: float = 0.85
    """Mean episode linear-velocity tracking (exp term, 0..1) of the worlds that finished an episode above
    which Fmax grows."""
    curriculum_interval: float = 20.0
    """s of simulated time between two checks of the force curriculum."""
    hold_until_terrain: bool = False
    """With terrain mode 'flat_then_curriculum': Fmax stays at max_force_xy_start until flat pre-training has
    ended, so that the curricula come in order (flat walking, then tiles and forces) and growing forces cannot
    keep the tracking that ends flat pre-training out of reach. No effect in the other terrain modes."""
    kick_interval: float = 15.0
    """s; each world's trunk gets an angular velocity kick this often within an episode (0: never)."""
    kick_max_angular_velocity: tuple[float, float, float] = (2.5, 2.5, 2.5)
    """rad/s; per trunk axis (x, y, z), the kick is uniform in +-this."""
    kick_max_linear_velocity_xy: float = 0.0
    """m/s; a kick also adds a horizontal trunk velocity change uniform in +-this per world axis (x, y), like
    legged_gym's pushes and a short impact's impulse / mass; 0 (the paper's kicks) adds none."""
    pulse_max_impulse_xy: float = 0.0
    """N s; a kick also starts a horizontal force pulse on the trunk of impulse uniform in [0, this x Fmax /
    max_force_xy_limit] in a uniformly random world direction, held for pulse_duration, through the constant
    force's path (applied at the trunk, summed with the episode's force, recorded in F_t): the evaluation's hits
    (16.6 N s is 166 N for 0.1 s) then lie inside what E^F and the student's estimate of l^F were trained on, which
    velocity kicks, never seen by F_t, do not give. Scaled by the force curriculum, so that pulses grow as the robot
    learns to take forces. 0: no pulses."""
    pulse_duration: float = 0.1
    """s; a pulse's duration (the evaluation protocol's, training.evaluation.protocols.IMPACT_PULSE_S), rounded to
    whole policy steps."""

    def __post_init__(self) -> None:
        require_ordered(self, "window")
        require(0.0 <= self.window[0] and self.window[1] <= 1.0, "window", list(self.window), "must lie in [0, 1]")
        require_non_negative(
            self,
            "max_force_xy_start",
            "max_force_xy_increment",
            "force_z",
            "kick_interval",
            "kick_max_angular_velocity",
        )
        require_non_negative(self, "kick_max_linear_velocity_xy", "pulse_max_impulse_xy")
        require_positive(self, "pulse_duration")
        require(
            self.pulse_max_impulse_xy == 0.0 or self.max_force_xy_limit > 0.0,
            "pulse_max_impulse_xy",
            self.pulse_max_impulse_xy,
            "needs a positive max_force_xy_limit (pulses scale with the force curriculum)",
        )
        require(
            self.pulse_max_impulse_xy == 0.0 or self.kick_interval > 0.0,
            "pulse_max_impulse_xy",
            self.pulse_max_impulse_xy,
            "needs kicks (kick_interval > 0): a pulse starts with each kick",
        )
        require(
            self.max_force_xy_limit >= self.max_force_xy_start,
            "max_force_xy_limit",
            self.max_force_xy_limit,
            f"must be at least max_force_xy_start ({self.max_force_xy_start})",
        )
        require_fraction(self, "tracking_threshold")
        require_positive(self, "curriculum_interval")


@dataclass(frozen=True)
class TerrainCurriculumConfig:
    mode: str = "flat_then_curriculum"
    """'flat' (a plane), 'curriculum' (height-field tiles from the start) or 'flat_then_curriculum' (flat
    pre-training, then the tiles once tracking passes flat_tracking_threshold)."""
    num_levels: int = 10
    """Difficulty levels (rows of tiles along x)."""
    num_columns: int = 20
    """Tiles per level (along y); terrain types are assigned to columns by proportion."""
    tile_size: float = 8.0
    """m; side of a square tile."""
    horizontal_resolution: float = 0.1
    """m; height-field cell size."""
    border: float = 8.0
    """m; flat margin around the tiles."""
    proportions: dict[str, float] = field(
        default_factory=lambda: {
            "rough_flat": 0.1,
            "smooth_slope": 0.1,
            "rough_slope": 0.25,
            "stairs_up": 0.2,
            "stairs_down": 0.2,
            "discrete_obstacles": 0.15,
        }
    )
    """Share of the columns per terrain type (normalized; unknown type names are an error)."""
    max_initial_level: int = 2
    """Worlds start on levels 0..this."""
    roughness: tuple[float, float] = (0.01, 0.05)
    """m; half-width of the uniform height noise of rough tiles at the easiest and hardest level."""
    roughness_resolution: float | None = None
    """m; spacing of the rough tiles' random heights, interpolated bilinearly onto the map (legged_gym's
    downsampled scale), so that a finer horizontal_resolution sharpens stair risers and block edges without making
    the noise spikier; None: one random height per map sample."""
    slope: tuple[float, float] = (0.0, 0.4)
    """Rise over run of the slopes at the easiest and hardest level."""
    step_height: tuple[float, float] = (0.03, 0.15)
    """m; stair step height at the easiest and hardest level (the authors' 0.05..0.23 m is for a bigger
    robot than the Go1's 0.3 m legs)."""
    step_width: float = 0.31
    """m; stair tread depth."""
    stair_risers: str = "ramp"
    """'ramp': the height field's own risers, ramps one sample wide (a 5 cm step at 0.025 m is a 63 degree slope,
    which pushes a foot that meets it up); 'box': a box geom over each step of the stairs tiles, whose riser is a
    vertical face, as Drake's stairs are (training.env.terrain.stair_boxes; it stands up to one sample in front of
    the height field's riser, over the ramp)."""
    obstacle_height: tuple[float, float] = (0.03, 0.15)
    """m; discrete obstacle height at the easiest and hardest level."""
    platform_size: float = 3.0
    """m; flat square in the centre of each tile, where worlds spawn."""
    spawn_jitter: float = 1.0
    """m; spawn position uniform in +-this around the tile centre (x and y)."""
    promote_tracking: float = 0.8
    """A world that reaches the time limit with a mean episode tracking (0..1) above this moves up a level."""
    demote_tracking: float = 0.5
    """A world whose episode tracking is below this, or that fell, moves down a level."""
    flat_tracking_threshold: float = 0.8
    """In 'flat_then_curriculum', the mean tracking of finished episodes that ends flat pre-training."""
    flat_until_curricula_complete: bool = False
    """In 'flat_then_curriculum', flat pre-training also waits for the actuator range and shaping scales to reach 1:
    the tiles arrive after the full randomization, not at the same check as its first widening."""
    keep_level_after_pushed_falls: bool = False
    """A world that falls while its episode's constant force acts keeps its terrain level instead of being demoted
    (the fall is the force curriculum's doing as much as the terrain's); False: the paper's rule, every fall
    demotes."""
    warm_start_hold: float = 0.0
    """s of simulated time after a later stage (student, residual) takes the teacher's terrain levels during which
    no world is demoted (promotions go on): the new policy's first falls would otherwise undo the teacher's
    curriculum before it has learned to walk there. 0: no hold."""

    def __post_init__(self) -> None:
        require_one_of(self, "mode", TERRAIN_MODES)
        require_one_of(self, "stair_risers", STAIR_RISERS)
        require_positive(self, "num_levels", "num_columns", "tile_size", "horizontal_resolution", "step_width")
        require_positive(self, "platform_size")
        require_non_negative(self, "border", "spawn_jitter", "roughness", "slope", "step_height", "obstacle_height")
        require_non_negative(self, "warm_start_hold")
        require_ordered(self, "roughness", "slope", "step_height", "obstacle_height")
        require(
            0 <= self.max_initial_level < self.num_levels,
            "max_initial_level",
            self.max_initial_level,
            f"must be in [0, num_levels - 1 = {self.num_levels - 1}]",
        )
        require(self.platform_size <= self.tile_size, "platform_size", self.platform_size, "must fit in tile_size")
        if self.roughness_resolution is not None:
            require(
                self.horizontal_resolution <= self.roughness_resolution < self.tile_size,
                "roughness_resolution",
                self.roughness_resolution,
                f"must be in [horizontal_resolution = {self.horizontal_resolution:g}, tile_size)",
            )
        require(
            self.horizontal_resolution < self.tile_size,
            "horizontal_resolution",
            self.horizontal_resolution,
            "must be finer than tile_size",
        )
        shares = self.proportions.values()
        require(
            all(share >= 0 for share in shares) and sum(shares) > 0,
            "proportions",
            self.proportions,
            "must be shares >= 0 with a positive sum",
        )
        require_fraction(self, "promote_tracking", "demote_tracking", "flat_tracking_threshold")


@dataclass(frozen=True)
class RewardConfig:
    weights: dict[str, float] = field(default_factory=lambda: dict(PAPER_REWARD_WEIGHTS))
    """Per term (names of training.env.rewards.REWARD_TERMS), multiplied by the policy time step. A term that is
    not named has weight 0 and is not computed; a name that is not a term is an error. Departures from the
    paper's table are in the presets."""
    tracking_sigma: float = 0.25
    """(m/s)^2 and (rad/s)^2; the tracking terms are exp(-err^2 / sigma)."""
    yaw_rate_tracking_sigma: float | None = None
    """(rad/s)^2; tracking_ang_vel's own sigma (None: tracking_sigma, the paper's). A narrower kernel pays more
    for the last few hundredths of a rad/s, which at 0.25 cost under 2 % of the term."""
    curriculum_tracking_sigma: float | None = None
    """(m/s)^2; the kernel of the episode tracking score, exp(-|v_xy - v*_xy|^2 / sigma) averaged over an episode,
    that the terrain curriculum (promote_tracking, demote_tracking), the force curriculum (tracking_threshold) and
    the end of flat pre-training compare with their thresholds (None: tracking_sigma). The thresholds are set for
    the paper's 0.25: a narrower reward kernel scores the same walking lower and would hold both curricula back."""
    base_height_target: float = 0.28
    """m; trunk height above the terrain below it (the authors' code; the paper's plots show 0.29-0.30 m)."""
    feet_air_time_target: float = 0.5
    """s; the air-time term rewards (t_air - target) at touch-down."""
    air_time_while_turning: bool = False
    """The air-time term also pays under a turn in place (|wz*| > 0.1 with |v*_xy| < 0.1). The paper's term, as
    legged_gym's, is zero whenever |v*_xy| < 0.1, so a turn in place is scored as a command to stand."""
    foot_end_sigma: float = 0.02
    """m^2; the foot end position term is exp(-|p_foot_xy - p_hip_xy - offset|^2 / sigma) per foot."""
    soft_dof_pos_limit: float = 0.95
    """Fraction of each joint's range inside which dof_pos_limits is zero."""
    contact_force_threshold: float = 1.0
    """N; a foot is in contact when its normal contact force exceeds this."""
    duty_factor_floor: float = 0.4
    """The duty_factor_floor term penalizes each foot's running duty factor below this fraction."""
    foot_clearance_target: float = 0.07
    """m; the foot_clearance term penalizes a moving swing foot whose lowest point is less than this above the
    terrain under it."""
    duty_factor_time_constant: float = 1.0
    """s; time constant of the running (exponentially weighted) duty factor, a few strides."""
    hit_heading_window: float = 5.0
    """s; for this long after each kick (and the force pulse it may start) the hit_heading term penalizes the turn
    the hit left: the heading minus the one the world had at the kick turned by the commanded yaw rate since. A
    yaw-rate command rewards no heading, so a hit that turns the robot costs the tracking terms nothing once the
    turn has stopped, while the lateral offset LO, measured along a line fixed at the hit over the impact
    protocol's 5 s, counts the turn in full (experiments/heading_commands/). Used only when hit_heading has a
    weight."""
    only_positive_total: bool = True
    """Clip the summed reward of a step at zero from below (the authors' code)."""
    shaping_terms: tuple[str, ...] = ()
    """Terms (names in ``weights``) whose weights are multiplied by the shaping curriculum's scale."""
    shaping_curriculum: ScaleCurriculumConfig = field(default_factory=ScaleCurriculumConfig)
    """The scale of the shaping terms' weights: gait-style penalties that make moving cost more than standing while
    a new policy has no gait yet come in once it tracks."""

    def __post_init__(self) -> None:
        unknown = sorted(set(self.shaping_terms) - set(self.weights))
        require(not unknown, "shaping_terms", list(self.shaping_terms), f"names terms without a weight: {unknown}")
        require_positive(self, "tracking_sigma", "foot_end_sigma", "duty_factor_time_constant", "hit_heading_window")
        for name in ("yaw_rate_tracking_sigma", "curriculum_tracking_sigma"):
            value = getattr(self, name)
            require(value is None or value > 0, name, value, "must be positive (or null for tracking_sigma)")
        require_non_negative(
            self, "base_height_target", "feet_air_time_target", "contact_force_threshold", "foot_clearance_target"
        )
        require_fraction(self, "duty_factor_floor")
        require(
            0.0 < self.soft_dof_pos_limit <= 1.0, "soft_dof_pos_limit", self.soft_dof_pos_limit, "must be in (0, 1]"
        )


@dataclass(frozen=True)
class EnvConfig:
    num_envs: int = 4096
    """Worlds stepped together."""
    seed: int = 0
    """Seeds every random draw of the env (numpy Generator)."""
    episode_length: float = 20.0
    """s; time limit of an episode."""
    spawn_height: float = constants.INITIAL_TRUNK_HEIGHT
    """m; trunk height above the terrain at spawn (in the air, at the default pose)."""
    spawn_random_yaw: bool = True
    """Spawn with a uniform random heading (else facing +x)."""
    action_clip: float = DEFAULT_ACTION_CLIP
    """Actions are clipped to +-this (the authors' code: 100); exported policy files carry it (``action_clip``)."""
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    commands: CommandConfig = field(default_factory=CommandConfig)
    domain_randomization: DomainRandomizationConfig = field(default_factory=DomainRandomizationConfig)
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    perturbation: PerturbationConfig = field(default_factory=PerturbationConfig)
    terrain: TerrainCurriculumConfig = field(default_factory=TerrainCurriculumConfig)
    rewards: RewardConfig = field(default_factory=RewardConfig)

    def __post_init__(self) -> None:
        require_positive(self, "num_envs", "spawn_height", "action_clip")
        require(0 <= self.seed < SEED_LIMIT, "seed", self.seed, f"must be in [0, {SEED_LIMIT})")
        require(
            self.episode_length >= self.policy_time_step,
            "episode_length",
            self.episode_length,
            f"must be at least one policy step ({self.policy_time_step} s)",
        )
        require(
            self.rewards.weights.get("hit_heading", 0.0) == 0.0 or self.perturbation.kick_interval > 0.0,
            "rewards.weights.hit_heading",
            self.rewards.weights.get("hit_heading"),
            "needs kicks (perturbation.kick_interval > 0): its window starts at each kick",
        )

    @property
    def policy_time_step(self) -> float:
        """s; one env step."""
        return self.physics.time_step * self.physics.decimation

    @property
    def max_episode_steps(self) -> int:
        return int(round(self.episode_length / self.policy_time_step))


def actuators_observed(config: EnvConfig, observed: bool) -> EnvConfig:
    """config with A_t in its state group (``domain_randomization.actuators.observed``) or without."""
    randomization = config.domain_randomization
    actuators = replace(randomization.actuators, observed=observed)
    return replace(config, domain_randomization=replace(randomization, actuators=actuators))


def load_env_config(preset_or_path: str | Path = "paper", overrides: dict[str, Any] | None = None) -> EnvConfig:
    """The env config of a preset name ('paper', 'cpu', 'smoke') or a YAML file, with optional overrides.

    The YAML holds an ``env:`` mapping. Reward weights are replaced as a whole (a preset lists every
    term it uses), other mappings are merged key by key.
    """
    path, document = read_preset(preset_or_path)
    data = document.get("env") or {}
    if overrides:
        data = merge_overrides(data, overrides, replaced=("weights",))
    try:
        return from_plain(EnvConfig, data)
    except ConfigError as error:
        raise ConfigError(f"{path}: {error}") from None
