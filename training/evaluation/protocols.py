"""The MuJoCo evaluation protocols behind ``python -m training.evaluate`` (see that module for what each measures):
walking on flat ground (optionally under a constant force) and the paper's lateral-impulse protocol.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np

from paloco_drake.metrics import LATERAL_OFFSET_PARTS


def evaluation_env_config(
    base, num_envs: int, duration: float, command, seed: int, force_window=None, actuators: str = "nominal"
):
    """The training env config turned into an evaluation: flat, one fixed command for every world, no kicks or
    curricula, the joints and motors as `actuators` says (ACTUATOR_MODES; by default the model's, whatever the preset
    randomizes)."""
    vx, vy, wz = (float(c) for c in command)
    perturbation = replace(
        base.perturbation,
        max_force_xy_start=0.0,
        max_force_xy_increment=0.0,
        force_z=0.0,
        kick_interval=0.0,
        pulse_max_impulse_xy=0.0,
        window=(force_window[0] / duration, force_window[1] / duration) if force_window else base.perturbation.window,
    )
    base = with_actuators(base, actuators)
    return replace(
        base,
        num_envs=num_envs,
        seed=seed,
        episode_length=duration,
        spawn_random_yaw=False,
        # Every world walks the evaluated command: the preset's command mixing (zero yaw rates, turns in place,
        # heading holds) is training's, and left on it sent a quarter of the worlds of a cpu-preset yaw evaluation at
        # wz = 0.
        commands=replace(
            base.commands,
            lin_vel_x=(vx, vx),
            lin_vel_y=(vy, vy),
            ang_vel_z=(wz, wz),
            resampling_time=2 * duration,
            zero_yaw_rate_probability=0.0,
            turn_in_place_probability=0.0,
            heading_hold_probability=0.0,
        ),
        perturbation=perturbation,
        terrain=replace(base.terrain, mode="flat"),
    )


STAIRS_MAX_STEP_HEIGHT_M = 0.25
"""m; a stair step at most for --stairs (the Go1's legs are 0.43 m from hip to foot)."""
STAIRS_TOP_MARGIN_M = 0.5
"""m; a stairs world reached the top if, upright at the end, its trunk is this far beyond the last riser (as
Drake's stairs walk counts it)."""


def stairs_env_config(config, step_height: float, risers: str | None = None):
    """config (an evaluation's) on one stairs_up tile of `step_height` m steps: worlds spawn on the pit's platform
    (terrain.spawn_jitter around its centre, facing +x) and walk out, up every step of the tile, onto the flat border
    at the top. The map keeps the preset's horizontal_resolution, whose riser ramps are one sample wide; `risers`
    'box' stands a box on every step instead, with a vertical riser (None: the preset's terrain.stair_risers)."""
    if not 0.0 < step_height <= STAIRS_MAX_STEP_HEIGHT_M:
        raise ValueError(f"stairs step height must be in (0, {STAIRS_MAX_STEP_HEIGHT_M:g}] m, got {step_height:g}")
    terrain = replace(
        config.terrain,
        mode="curriculum",
        num_levels=1,
        num_columns=1,
        max_initial_level=0,
        proportions={"stairs_up": 1.0},
        step_height=(step_height, step_height),
        stair_risers=risers if risers is not None else config.terrain.stair_risers,
    )
    return replace(config, terrain=terrain)


def stairs_top_x(env_config, terrain_map) -> float:
    """m; world x past which a world of a stairs_env_config run has reached the top: STAIRS_TOP_MARGIN_M beyond the
    last riser, one tread in from the tile's edge (the outermost tread is level with the flat border)."""
    terrain = env_config.terrain
    last_riser_x = float(terrain_map.tile_centers_W[0, 0, 0]) + terrain.tile_size / 2.0 - terrain.step_width
    return last_riser_x + STAIRS_TOP_MARGIN_M


ACTUATOR_MODES = ("nominal", "training", "low", "high", "weak")
"""How an evaluation sets the joints and motors (`--actuators`): 'nominal' the model's (no randomization, the
default, so that figures compare across presets); 'training' the preset's per-episode ranges; 'low' / 'high'
every range at its lower / upper end (no action delay / always one); 'weak' the hardest corner: most damping,
friction and armature, the lowest gains and motor strength, always delayed."""


def with_actuators(config, mode: str):
    """config with its actuator randomization set by `mode` (ACTUATOR_MODES). A range the preset does not
    randomize stays at the model's value in every mode, and every mode draws from its ranges at their full width
    (no range curriculum)."""
    from training.env.config import ActuatorRandomizationConfig, ScaleCurriculumConfig

    if mode not in ACTUATOR_MODES:
        raise ValueError(f"actuators mode must be one of {', '.join(ACTUATOR_MODES)}, got {mode!r}")
    actuators = config.domain_randomization.actuators
    if mode == "nominal":
        actuators = ActuatorRandomizationConfig(
            abduction_damping_factor=actuators.abduction_damping_factor, observed=actuators.observed
        )
    elif mode != "training":
        losses = ("joint_damping", "joint_friction", "armature")
        strengths = ("kp_factor", "kd_factor", "motor_strength")

        def end(name: str) -> tuple[float, float] | None:
            value = getattr(actuators, name)
            if value is None:
                return None
            upper = mode == "high" or (mode == "weak" and name in losses)
            return (value[1], value[1]) if upper else (value[0], value[0])

        delayed = actuators.action_delay_probability > 0 and mode != "low"
        actuators = replace(
            actuators,
            **{name: end(name) for name in (*losses, *strengths)},
            action_delay_probability=1.0 if delayed else 0.0,
        )
    # A preset's range curriculum starts a new run at the model's joints and motors (scale 0): inherited here, it
    # would pull every corner and every --joint-damping back to the model's values.
    actuators = replace(actuators, range_curriculum=ScaleCurriculumConfig())
    return replace(config, domain_randomization=replace(config.domain_randomization, actuators=actuators))


def with_joint_losses(config, damping: float | None, friction: float | None):
    """config with every thigh and calf joint at viscous damping `damping` (N m s/rad; abduction joints at the
    randomization's abduction factor of it) and every joint at dry friction `friction` (N m); None: unchanged."""
    actuators = config.domain_randomization.actuators
    if damping is not None:
        actuators = replace(actuators, joint_damping=(damping, damping))
    if friction is not None:
        actuators = replace(actuators, joint_friction=(friction, friction))
    return replace(config, domain_randomization=replace(config.domain_randomization, actuators=actuators))


def env_config_for_policy(config, policy):
    """config as `policy` was trained: its action clip (a policy module's ``action_clip``; a module without one
    keeps config's), and its state group, S_t or S_t with A_t for a teacher trained observing its joints and
    motors (a student or residual policy reads only H_t)."""
    from paloco_drake import privileged
    from paloco_drake.policy.teacher import TeacherPolicy
    from training.env.config import actuators_observed

    if hasattr(policy, "action_clip"):
        config = replace(config, action_clip=float(policy.action_clip))
    if not isinstance(policy, TeacherPolicy):
        return config
    return actuators_observed(config, policy.state_size == privileged.STATE_WITH_ACTUATORS_SIZE)


def teacher_inputs(obs, blind: str | None = None) -> tuple:
    """(o_t, F_t, T_t, S_t) of a teacher from the env's observation groups, with the blinded channel (one of
    paloco_drake.privileged.BLINDABLE_CHANNELS) replaced by its nil value: a zero force history, flat ground at the
    nominal trunk height, the nominal state (paloco_drake.privileged); None blinds nothing."""
    from paloco_drake import privileged
    from paloco_drake.arrays import constant
    from paloco_drake.observation import OBSERVATION_SCALES, OBSERVATION_SLICES

    inputs = {"force": obs["force"], "terrain": obs["terrain"], "state": obs["state"]}
    if blind == "force":
        inputs["force"] = privileged.nil_force_observation(obs["force"])
    elif blind == "terrain":
        inputs["terrain"] = privileged.nil_terrain_observation(obs["terrain"])
    elif blind == "state":
        commands = OBSERVATION_SLICES["command"]
        command = obs["policy"][..., commands] / constant(OBSERVATION_SCALES[commands], obs["policy"])
        inputs["state"] = privileged.nominal_state_observation(command, obs["state"])
    elif blind is not None:
        raise ValueError(f"blind must be one of {', '.join(privileged.BLINDABLE_CHANNELS)} or None, got {blind!r}")
    return obs["policy"], inputs["force"], inputs["terrain"], inputs["state"]


def policy_runner(policy, blind: str | None = None):
    """obs TensorDict -> actions, for teacher policies (privileged groups, one of them blinded if ``blind`` names
    it: teacher_inputs) and history policies."""
    import torch

    from paloco_drake.policy.teacher import TeacherPolicy

    if isinstance(policy, TeacherPolicy):
        groups = ("policy", "force", "terrain", "state", "critic")

        def act(obs):
            return policy(*teacher_inputs(obs, blind))
    else:
        if blind is not None:
            raise ValueError("--blind is for a teacher policy: a student or residual reads only o_t's history")
        groups = ("policy", "history", "force", "terrain", "state", "critic")

        def act(obs):
            return policy(obs["history"])

    def run(obs):
        with torch.inference_mode():
            return act(obs)

    return groups, run


def imitation_probe(policy, teacher):
    """obs -> (student latent, teacher latent, teacher action) on a student's rollout, for imitation errors."""
    import torch

    from paloco_drake.policy.student import ResidualPolicy, StudentPolicy
    from paloco_drake.policy.teacher import TeacherPolicy

    student = policy.student if isinstance(policy, ResidualPolicy) else policy
    if not isinstance(student, StudentPolicy) or not isinstance(teacher, TeacherPolicy):
        raise ValueError("--teacher needs a student or residual --policy and a teacher policy")
    if student.latent_dim != teacher.encoder.latent_dim:
        raise ValueError(
            f"the student's latent has {student.latent_dim} entries, the teacher's {teacher.encoder.latent_dim}"
        )

    def probe(obs):
        with torch.inference_mode():
            force, terrain, state = obs["force"], obs["terrain"], obs["state"]
            return (
                student.latent(obs["history"]).numpy(),
                teacher.latent(force, terrain, state).numpy(),
                teacher(obs["policy"], force, terrain, state).numpy(),
            )

    return probe


class NonFiniteError(RuntimeError):
    """An evaluation met a non-finite policy output or simulation state: no figure is made from it."""


def check_step(actions, extras: dict, step: int, dt: float) -> None:
    """NonFiniteError naming the worlds and the time when a policy output or a world's simulation is not finite."""
    import torch

    bad_actions = (~torch.isfinite(actions)).any(dim=-1).nonzero().flatten().tolist()
    if bad_actions:
        raise NonFiniteError(f"the policy's action is not finite at t = {step * dt:.2f} s in worlds {bad_actions[:5]}")
    failed = extras["simulation_failed"].nonzero().flatten().tolist()
    if failed:
        raise NonFiniteError(
            f"the simulation of worlds {failed[:5]} failed (non-finite state) at t = {(step + 1) * dt:.2f} s"
        )


FINAL_WINDOW_S = 1.0
"""s at the end of a walking evaluation over which final_second_forward_velocity is taken."""


def evaluate(
    policy,
    env_config,
    settle: float,
    constant_force=None,
    teacher=None,
    stairs: bool = False,
    blind: str | None = None,
    recorder=None,
) -> dict:
    """Runs one episode in every world and returns the figures (see the module docstring).

    recorder: a training.evaluation.hit_record.HitRecorder, with constant_force: every world's inputs and latents
    from before the force window's start (its "hit") to the end of the episode.

    stairs: env_config is a stairs_env_config; the figures add ``reached_top_rate`` (worlds upright at the end with
    the trunk past stairs_top_x) and ``step_height``.

    teacher: with a student or residual policy, also the student's imitation errors on its own rollout: the
    mean squared error of its latent against the teacher's latent and of its action (a residual policy's
    student action) against the teacher's action, per entry, over the valid samples.
    """
    import torch

    from paloco_drake.metrics import (
        duty_factors,
        foot_bottom_velocity,
        foot_slip_speed,
        masked_mean,
        mean_abs_per_world_mean,
    )
    from paloco_drake.models.go1.constants import FOOT_RADIUS
    from training.env.go1_env import Go1MujocoEnv
    from training.env.perturbation import force_window_active

    groups, act = policy_runner(policy, blind)
    probe = imitation_probe(policy, teacher) if teacher is not None else None
    student_act = (policy.student if hasattr(policy, "student") else policy) if teacher is not None else None
    env = Go1MujocoEnv(env_config_for_policy(env_config, policy), observation_groups=groups)
    if constant_force is not None:
        env.episode_forces_W[:] = np.asarray(constant_force, dtype=float)
    latent_errors, action_errors = [], []
    obs = env.get_observations()
    steps = env.max_episode_length
    N = env.num_envs
    alive = np.ones(N, dtype=bool)
    records = {
        name: []
        for name in ("valid", "v_WB_B", "w_WB_B", "height", "lateral", "x", "contact", "v_foot", "v_foot_sensor")
    }
    settle_steps = int(round(settle / env.dt))
    threshold = env_config.rewards.contact_force_threshold
    if recorder is not None:
        if constant_force is None:
            raise ValueError("a walk's record needs a constant force: its window's start is the hit")
        window = env_config.perturbation.window
        force_start = int(np.flatnonzero(force_window_active(np.arange(steps), steps, window))[0])
        # The last step's observation is of the next episode (the env resets every world there).
        recorder.start(np.full(N, force_start), env.dt, steps - 1 - force_start)
    for step in range(steps):
        actions = act(obs)
        if probe is not None and alive.any() and step >= settle_steps:
            student_latent, teacher_latent, teacher_action = probe(obs)
            with torch.inference_mode():
                student_action = student_act(obs["history"]).numpy()
            latent_errors.append(((student_latent - teacher_latent) ** 2)[alive].ravel())
            action_errors.append(((student_action - teacher_action) ** 2)[alive].ravel())
        obs, _, dones, extras = env.step(actions)
        check_step(actions, extras, step, env.dt)
        done = dones.numpy()
        timed_out = extras["time_outs"].numpy()
        alive &= ~(done & ~timed_out)
        if constant_force is not None:
            env.episode_forces_W[:] = np.asarray(constant_force, dtype=float)
        if step + 1 >= steps:
            break  # the env has just reset every world: this sample is of the new episode
        if recorder is not None:
            recorder.record(step, obs, env, ~alive)
        q = env.robot_quantities()
        records["valid"].append(alive & (step >= settle_steps))
        records["v_WB_B"].append(q.v_WB_B)
        records["w_WB_B"].append(q.w_WB_B)
        records["height"].append(q.p_WB[:, 2] - env.origins_W[:, 2])
        records["lateral"].append(q.p_WB[:, 1] - env.origins_W[:, 1])
        records["x"].append(q.p_WB[:, 0])
        records["contact"].append(np.linalg.norm(q.foot_force_W, axis=-1) > threshold)
        # Slip is the motion of the foot where it touches (not of the sphere's centre, which rolls), after
        # the contact forces of the step acted (the sensors' velocity is from before them).
        v_WF, w_WF = env.current_foot_velocities()
        records["v_foot"].append(foot_bottom_velocity(v_WF, w_WF, FOOT_RADIUS)[..., :2])
        records["v_foot_sensor"].append(q.v_WF[..., :2])
    top_x = stairs_top_x(env_config, env.terrain_map) if stairs else None
    env.close()
    data = {name: np.stack(values) for name, values in records.items()}
    valid = data["valid"]
    final_steps = min(int(round(FINAL_WINDOW_S / env.dt)), valid.shape[0])
    command = np.array(
        [env_config.commands.lin_vel_x[0], env_config.commands.lin_vel_y[0], env_config.commands.ang_vel_z[0]]
    )
    figures = {
        "num_envs": N,
        "duration_s": env_config.episode_length,
        "command": command.tolist(),
        "survival_rate": float(alive.mean()),
        "mean_forward_velocity": masked_mean(data["v_WB_B"][..., 0], valid),
        "mean_lateral_velocity": masked_mean(data["v_WB_B"][..., 1], valid),
        "mean_yaw_rate": masked_mean(data["w_WB_B"][..., 2], valid),
        "mean_abs_world_yaw_rate": mean_abs_per_world_mean(data["w_WB_B"][..., 2], valid),
        "tracking_error_vx": masked_mean(np.abs(data["v_WB_B"][..., 0] - command[0]), valid),
        "tracking_error_vy": masked_mean(np.abs(data["v_WB_B"][..., 1] - command[1]), valid),
        "tracking_error_wz": masked_mean(np.abs(data["w_WB_B"][..., 2] - command[2]), valid),
        "mean_trunk_height": masked_mean(data["height"], valid),
        # The whole window, not only its mean: a late stop, a crouch or a turn shows here.
        "final_second_forward_velocity": masked_mean(data["v_WB_B"][-final_steps:, :, 0], valid[-final_steps:]),
        "lowest_trunk_height": float(data["height"][valid].min()) if valid.any() else float("nan"),
        "max_lateral_drift": float(np.abs(data["lateral"][-1][valid[-1]]).max()) if valid[-1].any() else float("nan"),
        "mean_foot_slip_speed": foot_slip_speed(data["v_foot"], data["contact"], valid),
        # The same average over the sensors' foot-centre velocities (what the foot_slip reward penalizes).
        "mean_foot_sensor_speed_in_contact": foot_slip_speed(data["v_foot_sensor"], data["contact"], valid),
        "duty_factor": [float(value) for value in duty_factors(data["contact"], valid)],
    }
    if stairs:
        figures["step_height"] = float(env_config.terrain.step_height[0])
        figures["reached_top_rate"] = float(np.mean(alive & (data["x"][-1] > top_x)))
    if probe is not None:
        figures["imitation_latent_mse"] = float(np.concatenate(latent_errors).mean())
        figures["imitation_action_mse"] = float(np.concatenate(action_errors).mean())
    return figures


IMPACT_SETTLE_S = 3.0
"""s of walking before the earliest hit."""
IMPACT_HIT_SPREAD_S = 1.0
"""s over which the hit times are spread (uniformly) after the settling period."""
IMPACT_PULSE_S = 0.1
"""s; the pulse's duration (the paper's pendulum contact, roughly)."""
IMPACT_OUTCOME_S = 5.0
"""s after the hit within which a fall counts as a failure."""
IMPACT_TRIAL_FIGURES = ("lateral_offset", "recovery_time", "height_offset", *LATERAL_OFFSET_PARTS)
"""Each trial's figures in an impact evaluation (paloco_drake.metrics.impact_trial_metrics)."""


def impact_env_config(base, trials: int, command, seed: int, actuators: str = "nominal"):
    """The evaluation env of the impact protocol: one world a trial, long enough for the latest hit's outcome."""
    duration = IMPACT_SETTLE_S + IMPACT_HIT_SPREAD_S + IMPACT_OUTCOME_S + 0.5
    # The whole episode is the force window: the protocol sets each world's force at every step.
    return evaluation_env_config(base, trials, duration, command, seed, (0.0, duration), actuators)


def evaluate_impacts(
    policy,
    env_config,
    impulse: float,
    seed: int,
    show_progress: bool = True,
    blind: str | None = None,
    recorder=None,
) -> dict:
    """The impact protocol (module docstring) in every world of env_config; figures per trial and overall.

    recorder: a training.evaluation.hit_record.HitRecorder: every trial's inputs and latents from before its hit to
    the end of its outcome window.
    """
    from tqdm import tqdm

    from paloco_drake.metrics import RecoveryTolerances, impact_summary, impact_trial_metrics
    from paloco_drake.rotations import yaw_from_rotation_matrix
    from training.env.go1_env import Go1MujocoEnv

    groups, act = policy_runner(policy, blind)
    env = Go1MujocoEnv(env_config_for_policy(env_config, policy), observation_groups=groups)
    N, dt = env.num_envs, env.dt
    rng = np.random.default_rng(seed)
    hit_index = np.round((IMPACT_SETTLE_S + rng.uniform(0.0, IMPACT_HIT_SPREAD_S, N)) / dt).astype(int)
    pulse_steps = int(round(IMPACT_PULSE_S / dt))
    force_magnitude = impulse / (pulse_steps * dt)
    push_direction_W = np.zeros((N, 2))
    steps = int(hit_index.max()) + int(round(IMPACT_OUTCOME_S / dt)) + 1
    if steps >= env.max_episode_length:
        raise ValueError(f"the episode ({env.max_episode_length} steps) is shorter than the protocol ({steps})")
    if recorder is not None:
        recorder.start(hit_index, dt, int(round(IMPACT_OUTCOME_S / dt)))
    obs = env.get_observations()
    fallen = np.zeros(N, dtype=bool)
    records = {name: [] for name in ("p_WB_xy", "v_WB_B_y", "yaw", "height", "fallen")}
    for step in tqdm(range(steps), desc="impact trials", unit="step", disable=not show_progress, leave=False):
        q = env.robot_quantities()
        records["p_WB_xy"].append(q.p_WB[:, :2].copy())
        records["v_WB_B_y"].append(q.v_WB_B[:, 1].copy())
        records["yaw"].append(np.asarray(yaw_from_rotation_matrix(q.R_WB)))
        records["height"].append(q.p_WB[:, 2] - env.origins_W[:, 2])
        records["fallen"].append(fallen.copy())
        hitting = hit_index == step
        if hitting.any():
            # Horizontal +y of the trunk at the hit, held for the pulse (a pendulum from the right hits along it).
            y_axis_W = q.R_WB[hitting][:, :2, 1]
            push_direction_W[hitting] = y_axis_W / np.linalg.norm(y_axis_W, axis=-1, keepdims=True)
        in_pulse = (step >= hit_index) & (step < hit_index + pulse_steps)
        env.episode_forces_W[:] = 0.0
        env.episode_forces_W[in_pulse, :2] = force_magnitude * push_direction_W[in_pulse]
        actions = act(obs)
        obs, _, dones, extras = env.step(actions)
        check_step(actions, extras, step, env.dt)
        fallen |= dones.numpy() & ~extras["time_outs"].numpy()
        if recorder is not None:
            recorder.record(step, obs, env, fallen)
    env.close()
    p_WB_xy = np.stack(records["p_WB_xy"])
    lateral_position = np.einsum("tnk,nk->tn", p_WB_xy, push_direction_W)
    tolerances = RecoveryTolerances()
    trials = impact_trial_metrics(
        lateral_position,
        np.stack(records["v_WB_B_y"]),
        np.stack(records["height"]),
        np.stack(records["fallen"]),
        hit_index,
        dt,
        pulse_duration=pulse_steps * dt,
        outcome_window=IMPACT_OUTCOME_S,
        tolerances=tolerances,
        # Every push is along the trunk's +y at its hit (its left), so the yaw itself turns + toward the push.
        heading=np.stack(records["yaw"]),
    )
    per_trial = [
        {
            "hit_time": float(hit_index[k] * dt),
            "success": bool(trials["success"][k]),
            **{name: float(trials[name][k]) for name in IMPACT_TRIAL_FIGURES},
        }
        for k in range(N)
    ]
    return {
        "trials": N,
        "lateral_impulse": float(impulse),
        "pulse_force": float(force_magnitude),
        "pulse_duration_s": float(pulse_steps * dt),
        "command": [
            env_config.commands.lin_vel_x[0],
            env_config.commands.lin_vel_y[0],
            env_config.commands.ang_vel_z[0],
        ],
        **impact_summary(trials),
        "recovery_tolerances": {
            "lateral_velocity": tolerances.lateral_velocity,
            "height": tolerances.height,
            "hold_s": tolerances.hold,
            "smoothing_s": tolerances.smoothing,
        },
        "per_trial": per_trial,
    }


def json_line(figures: dict) -> str:
    """figures as one line of strict JSON: an undefined figure (NaN, e.g. the recovery time when no trial
    recovered) is null, since NaN is not JSON and strict parsers (jq, JavaScript) reject it."""

    def strict(value):
        if isinstance(value, float) and not math.isfinite(value):
            return None
        if isinstance(value, dict):
            return {key: strict(item) for key, item in value.items()}
        if isinstance(value, list | tuple):
            return [strict(item) for item in value]
        return value

    return json.dumps(strict(figures), allow_nan=False)
