"""``python -m training.evaluate --policy NAME_OR_PATH``: a deterministic evaluation in the MuJoCo env.

Every world walks one episode of --duration seconds on flat ground with the training-time domain
randomization and observation noise (seeded, so a run is repeatable), a fixed command, no angular
kicks and no curriculum force. ``--constant-force FX FY FZ --force-window T0 T1`` adds a constant
force (N, world frame; worlds spawn facing +x, so FY > 0 pushes a robot walking forward to its left)
on the trunk for T0 <= t < T1. Figures are taken after --settle seconds, over the worlds that
have not fallen yet; a world survives if its trunk never touched the ground.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace

import numpy as np


class _OneLineErrorParser(argparse.ArgumentParser):
    def error(self, message: str) -> None:
        self.exit(2, f"error: {message} (see --help)\n")


def _arguments(argv: list[str] | None) -> argparse.Namespace:
    parser = _OneLineErrorParser(prog="python -m training.evaluate", description=__doc__.splitlines()[0])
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


def evaluate(policy, env_config, settle: float, constant_force=None) -> dict:
    """Runs one episode in every world and returns the figures (see the module docstring)."""
    from paloco_drake.metrics import duty_factors, foot_slip_speed, masked_mean
    from training.env import Go1MujocoEnv

    groups, act = policy_runner(policy)
    env = Go1MujocoEnv(env_config, observation_groups=groups)
    if constant_force is not None:
        env.episode_forces_W[:] = np.asarray(constant_force, dtype=float)
    obs = env.get_observations()
    steps = env.max_episode_length
    N = env.num_envs
    alive = np.ones(N, dtype=bool)
    records = {name: [] for name in ("valid", "v_WB_B", "w_WB_B", "height", "contact", "v_foot")}
    settle_steps = int(round(settle / env.dt))
    threshold = env_config.rewards.contact_force_threshold
    for step in range(steps):
        obs, _, dones, extras = env.step(act(obs))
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
        records["v_foot"].append(q.v_WF[..., :2])
    env.close()
    data = {name: np.stack(values) for name, values in records.items()}
    valid = data["valid"]
    command = np.array(
        [env_config.commands.lin_vel_x[0], env_config.commands.lin_vel_y[0], env_config.commands.ang_vel_z[0]]
    )
    return {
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
        "duty_factor": [float(value) for value in duty_factors(data["contact"], valid)],
    }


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
    env_config = evaluation_env_config(
        base, arguments.num_envs, arguments.duration, arguments.command, arguments.seed, arguments.force_window
    )
    figures = evaluate(policy, env_config, arguments.settle, arguments.constant_force)
    figures["policy"] = arguments.policy
    if arguments.constant_force is not None:
        figures["constant_force"] = list(arguments.constant_force)
        figures["force_window"] = list(arguments.force_window)
    if arguments.json:
        print(json.dumps(figures))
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
