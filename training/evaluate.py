"""``python -m training.evaluate --policy NAME_OR_PATH``: a deterministic evaluation in the MuJoCo env.

Every world walks one episode of --duration seconds on flat ground with the training-time domain
randomization and observation noise (seeded, so a run is repeatable), a fixed command, no angular
kicks and no curriculum force. ``--constant-force FX FY FZ --force-window T0 T1`` adds a constant
force (N, world frame; worlds spawn facing +x, so FY > 0 pushes a robot walking forward to its left)
on the trunk for T0 <= t < T1. Figures are taken after --settle seconds, over the worlds that
have not fallen yet; a world survives if its trunk never touched the ground.

``--lateral-impulse NS --trials K`` runs the paper's impact protocol instead: K worlds (one trial each) walk at
the command; each is hit once, at its own random time uniform in [3 s, 4 s) (after a 3 s settling period; the
1 s spread covers more than a stride, so hits land at every gait phase), by a 0.1 s force pulse of the given
impulse (F = NS / 0.1 s) on the trunk, horizontal, along the trunk's +y axis at the hit: from the robot's right,
pushing it left. LO is measured along that direction, fixed in the world at the hit (so a heading change after
it, walking off the line, adds to LO); RT watches the trunk-frame lateral velocity. Per trial and overall it reports
success (no fall within 5 s after the hit), LO, RT and HO as ``paloco_drake.metrics.impact_trial_metrics``
defines them (RT's tolerances: ``RecoveryTolerances``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import replace

import numpy as np

from paloco_drake.cli import OneLineErrorParser


def _arguments(argv: list[str] | None) -> argparse.Namespace:
    parser = OneLineErrorParser(prog="python -m training.evaluate", description=__doc__.splitlines()[0])
    parser.add_argument("--policy", required=True, help="a shipped policy name or a policy .pt file")
    parser.add_argument("--preset", default="cpu", help="env preset whose randomization and noise are used")
    parser.add_argument("--num-envs", type=int, default=256)
    parser.add_argument("--duration", type=float, default=20.0, help="s; episode length")
    parser.add_argument("--settle", type=float, default=2.0, help="s after spawn before figures are taken")
    parser.add_argument("--command", type=float, nargs=3, metavar=("VX", "VY", "WZ"), default=(1.0, 0.0, 0.0))
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--constant-force", type=float, nargs=3, metavar=("FX", "FY", "FZ"), default=None)
    parser.add_argument("--force-window", type=float, nargs=2, metavar=("T0", "T1"), default=None)
    parser.add_argument("--json", action="store_true", help="print one JSON line instead of a table")
    parser.add_argument(
        "--teacher",
        default=None,
        help="with a student or residual --policy: also its latent and action imitation errors against this teacher",
    )
    parser.add_argument("--lateral-impulse", type=float, default=None, metavar="NS", help="N s; the impact protocol")
    parser.add_argument("--trials", type=int, default=50, help="with --lateral-impulse: trials (one world each)")
    return parser.parse_args(argv)


def evaluation_env_config(base, num_envs: int, duration: float, command, seed: int, force_window=None):
    """The training env config turned into an evaluation: flat, fixed command, no kicks or curricula."""
    vx, vy, wz = (float(c) for c in command)
    perturbation = replace(
        base.perturbation,
        max_force_xy_start=0.0,
        max_force_xy_increment=0.0,
        force_z=0.0,
        kick_interval=0.0,
        window=(force_window[0] / duration, force_window[1] / duration) if force_window else base.perturbation.window,
    )
    return replace(
        base,
        num_envs=num_envs,
        seed=seed,
        episode_length=duration,
        spawn_random_yaw=False,
        commands=replace(
            base.commands, lin_vel_x=(vx, vx), lin_vel_y=(vy, vy), ang_vel_z=(wz, wz), resampling_time=2 * duration
        ),
        perturbation=perturbation,
        terrain=replace(base.terrain, mode="flat"),
    )


def policy_runner(policy):
    """obs TensorDict -> actions, for teacher policies (privileged groups) and history policies."""
    import torch

    from paloco_drake.policy.teacher import TeacherPolicy

    if isinstance(policy, TeacherPolicy):
        groups = ("policy", "force", "terrain", "state", "critic")

        def act(obs):
            return policy(obs["policy"], obs["force"], obs["terrain"], obs["state"])
    else:
        groups = ("policy", "history", "force", "terrain", "state", "critic")

        def act(obs):
            return policy(obs["history"])

    def run(obs):
        with torch.inference_mode():
            return act(obs)

    return groups, run


def _imitation_probe(policy, teacher):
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


def evaluate(policy, env_config, settle: float, constant_force=None, teacher=None) -> dict:
    """Runs one episode in every world and returns the figures (see the module docstring).

    teacher: with a student or residual policy, also the student's imitation errors on its own rollout: the
    mean squared error of its latent against the teacher's latent and of its action (a residual policy's
    student action) against the teacher's action, per entry, over the valid samples.
    """
    import torch

    from paloco_drake.metrics import duty_factors, foot_bottom_velocity, foot_slip_speed, masked_mean
    from paloco_drake.models.go1.constants import FOOT_RADIUS
    from training.env import Go1MujocoEnv

    groups, act = policy_runner(policy)
    probe = _imitation_probe(policy, teacher) if teacher is not None else None
    student_act = (policy.student if hasattr(policy, "student") else policy) if teacher is not None else None
    env = Go1MujocoEnv(env_config, observation_groups=groups)
    if constant_force is not None:
        env.episode_forces_W[:] = np.asarray(constant_force, dtype=float)
    latent_errors, action_errors = [], []
    obs = env.get_observations()
    steps = env.max_episode_length
    N = env.num_envs
    alive = np.ones(N, dtype=bool)
    records = {name: [] for name in ("valid", "v_WB_B", "w_WB_B", "height", "contact", "v_foot", "v_foot_sensor")}
    settle_steps = int(round(settle / env.dt))
    threshold = env_config.rewards.contact_force_threshold
    for step in range(steps):
        actions = act(obs)
        if probe is not None and alive.any() and step >= settle_steps:
            student_latent, teacher_latent, teacher_action = probe(obs)
            with torch.inference_mode():
                student_action = student_act(obs["history"]).numpy()
            latent_errors.append(((student_latent - teacher_latent) ** 2)[alive].ravel())
            action_errors.append(((student_action - teacher_action) ** 2)[alive].ravel())
        obs, _, dones, extras = env.step(actions)
        done = dones.numpy()
        timed_out = extras["time_outs"].numpy()
        alive &= ~(done & ~timed_out)
        if constant_force is not None:
            env.episode_forces_W[:] = np.asarray(constant_force, dtype=float)
        if step + 1 >= steps:
            break  # the env has just reset every world: this sample is of the new episode
        q = env.robot_quantities()
        records["valid"].append(alive & (step >= settle_steps))
        records["v_WB_B"].append(q.v_WB_B)
        records["w_WB_B"].append(q.w_WB_B)
        records["height"].append(q.p_WB[:, 2] - env.origins_W[:, 2])
        records["contact"].append(np.linalg.norm(q.foot_force_W, axis=-1) > threshold)
        # Slip is the motion of the foot where it touches (not of the sphere's centre, which rolls), after
        # the contact forces of the step acted (the sensors' velocity is from before them).
        v_WF, w_WF = env.current_foot_velocities()
        records["v_foot"].append(foot_bottom_velocity(v_WF, w_WF, FOOT_RADIUS)[..., :2])
        records["v_foot_sensor"].append(q.v_WF[..., :2])
    env.close()
    data = {name: np.stack(values) for name, values in records.items()}
    valid = data["valid"]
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
        "tracking_error_vx": masked_mean(np.abs(data["v_WB_B"][..., 0] - command[0]), valid),
        "tracking_error_vy": masked_mean(np.abs(data["v_WB_B"][..., 1] - command[1]), valid),
        "tracking_error_wz": masked_mean(np.abs(data["w_WB_B"][..., 2] - command[2]), valid),
        "mean_trunk_height": masked_mean(data["height"], valid),
        "mean_foot_slip_speed": foot_slip_speed(data["v_foot"], data["contact"], valid),
        # The same average over the sensors' foot-centre velocities (what the foot_slip reward penalizes).
        "mean_foot_sensor_speed_in_contact": foot_slip_speed(data["v_foot_sensor"], data["contact"], valid),
        "duty_factor": [float(value) for value in duty_factors(data["contact"], valid)],
    }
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


def impact_env_config(base, trials: int, command, seed: int):
    """The evaluation env of the impact protocol: one world a trial, long enough for the latest hit's outcome."""
    duration = IMPACT_SETTLE_S + IMPACT_HIT_SPREAD_S + IMPACT_OUTCOME_S + 0.5
    # The whole episode is the force window: the protocol sets each world's force at every step.
    return evaluation_env_config(base, trials, duration, command, seed, force_window=(0.0, duration))


def evaluate_impacts(policy, env_config, impulse: float, seed: int, show_progress: bool = True) -> dict:
    """The impact protocol (module docstring) in every world of env_config; figures per trial and overall."""
    from tqdm import tqdm

    from paloco_drake.metrics import RecoveryTolerances, impact_summary, impact_trial_metrics
    from training.env import Go1MujocoEnv

    groups, act = policy_runner(policy)
    env = Go1MujocoEnv(env_config, observation_groups=groups)
    N, dt = env.num_envs, env.dt
    rng = np.random.default_rng(seed)
    hit_index = np.round((IMPACT_SETTLE_S + rng.uniform(0.0, IMPACT_HIT_SPREAD_S, N)) / dt).astype(int)
    pulse_steps = int(round(IMPACT_PULSE_S / dt))
    force_magnitude = impulse / (pulse_steps * dt)
    push_direction_W = np.zeros((N, 2))
    steps = int(hit_index.max()) + int(round(IMPACT_OUTCOME_S / dt)) + 1
    if steps >= env.max_episode_length:
        raise ValueError(f"the episode ({env.max_episode_length} steps) is shorter than the protocol ({steps})")
    obs = env.get_observations()
    fallen = np.zeros(N, dtype=bool)
    records = {name: [] for name in ("p_WB_xy", "v_WB_B_y", "height", "fallen")}
    for step in tqdm(range(steps), desc="impact trials", unit="step", disable=not show_progress, leave=False):
        q = env.robot_quantities()
        records["p_WB_xy"].append(q.p_WB[:, :2].copy())
        records["v_WB_B_y"].append(q.v_WB_B[:, 1].copy())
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
        obs, _, dones, extras = env.step(act(obs))
        fallen |= dones.numpy() & ~extras["time_outs"].numpy()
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
    )
    per_trial = [
        {
            "hit_time": float(hit_index[k] * dt),
            "success": bool(trials["success"][k]),
            "lateral_offset": float(trials["lateral_offset"][k]),
            "recovery_time": float(trials["recovery_time"][k]),
            "height_offset": float(trials["height_offset"][k]),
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


def main(argv: list[str] | None = None) -> int:
    arguments = _arguments(argv)

    def fail(message: str) -> int:
        print(f"error: {message}", file=sys.stderr)
        return 2

    if arguments.num_envs < 1:
        return fail(f"--num-envs must be at least 1, got {arguments.num_envs}")
    if not arguments.duration > arguments.settle >= 0.0:
        return fail(f"need --duration > --settle >= 0, got {arguments.duration} and {arguments.settle}")
    if (arguments.constant_force is None) != (arguments.force_window is None):
        return fail("--constant-force and --force-window go together")
    if arguments.force_window is not None:
        t0, t1 = arguments.force_window
        if not 0.0 <= t0 < t1 <= arguments.duration:
            return fail(f"--force-window needs 0 <= T0 < T1 <= duration, got {t0} {t1}")

    from paloco_drake.policies import PolicyLoadError, load_policy
    from training.config import ConfigError, load_env_config

    try:
        policy = load_policy(arguments.policy)
        base = load_env_config(arguments.preset)
    except (PolicyLoadError, ConfigError) as error:
        return fail(str(error))
    if arguments.lateral_impulse is not None:
        if arguments.trials < 1 or arguments.lateral_impulse < 0.0:
            return fail(
                f"need --trials >= 1 and --lateral-impulse >= 0, got {arguments.trials}, {arguments.lateral_impulse}"
            )
        env_config = impact_env_config(base, arguments.trials, arguments.command, arguments.seed)
        figures = evaluate_impacts(policy, env_config, arguments.lateral_impulse, arguments.seed)
        figures["policy"] = arguments.policy
        if arguments.json:
            print(json_line(figures))
            return 0
        per_trial = figures.pop("per_trial")
        for name, value in figures.items():
            print(f"{name:<20}  {value:.3f}" if isinstance(value, float) else f"{name:<20}  {value}")
        print("trial  hit_time  success  LO (m)  RT (s)  HO (m)")
        for k, trial in enumerate(per_trial):
            print(
                f"{k:>5}  {trial['hit_time']:>8.2f}  {trial['success']!s:>7}  {trial['lateral_offset']:>6.3f}  "
                f"{trial['recovery_time']:>6.2f}  {trial['height_offset']:>6.3f}"
            )
        return 0
    env_config = evaluation_env_config(
        base, arguments.num_envs, arguments.duration, arguments.command, arguments.seed, arguments.force_window
    )
    teacher = None
    if arguments.teacher is not None:
        try:
            teacher = load_policy(arguments.teacher)
            _imitation_probe(policy, teacher)
        except (PolicyLoadError, ValueError) as error:
            return fail(str(error))
    figures = evaluate(policy, env_config, arguments.settle, arguments.constant_force, teacher)
    figures["policy"] = arguments.policy
    if teacher is not None:
        figures["teacher"] = arguments.teacher
    if arguments.constant_force is not None:
        figures["constant_force"] = list(arguments.constant_force)
        figures["force_window"] = list(arguments.force_window)
    if arguments.json:
        print(json_line(figures))
    else:
        width = max(len(name) for name in figures)
        for name, value in figures.items():
            shown = (
                ", ".join(f"{v:.3f}" for v in value)
                if isinstance(value, list)
                else (f"{value:.3f}" if isinstance(value, float) else str(value))
            )
            print(f"{name:<{width}}  {shown}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
