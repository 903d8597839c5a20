"""How long the front feet press on MuJoCo's risers: in the 5 cm stairs pit (training.evaluate --stairs 0.05's
worlds, 32 x 10 s unless --worlds, the `cpu` preset), with the height field's ramps or with box risers, per world
up to its fall or its arrival at the top, the 0.02 s steps in which a front foot's net contact force pushes it back
more than up (F_x < -|F_z|, |F| > 10 N: a face, or a nose met from the front). Drake's figure of the same kind is
riser_contacts.py's (its contacts' normals, every 0.01 s).

    PYTHONPATH=. python experiments/stairs_sim_to_sim/mujoco_riser_presses.py POLICY [POLICY ...] [--risers box]
        [--hold-heading] [--worlds 32]

One JSON line per policy: the worlds, those that reached the top, and per world the seconds of front-foot presses
(median, 90th percentile, largest) and the share of worlds with a press of 0.09 s or more in one run."""

from __future__ import annotations

import json
import sys

import numpy as np

PRESS_FORCE_N = 10.0
LONG_PRESS_S = 0.09
"""s; the shortest of the line's Drake presses per trial (riser_contacts_5cm.jsonl: 0.09-0.44 s)."""


def measure(policy_name: str, risers: str, hold_heading: bool = False, worlds: int = 32) -> dict:
    from stairs_trials import hold_the_heading

    from paloco_drake.policies import load_policy
    from training.env.config import load_env_config
    from training.env.go1_env import Go1MujocoEnv
    from training.evaluation.protocols import (
        env_config_for_policy,
        evaluation_env_config,
        policy_runner,
        stairs_env_config,
        stairs_top_x,
    )

    policy = load_policy(policy_name)
    config = stairs_env_config(
        evaluation_env_config(load_env_config("cpu"), num_envs=worlds, duration=10.0, command=(1, 0, 0), seed=1),
        0.05,
        risers,
    )
    groups, act = policy_runner(policy, None)
    env = Go1MujocoEnv(env_config_for_policy(config, policy), observation_groups=groups)
    top_x = stairs_top_x(config, env.terrain_map)
    obs = env.get_observations()
    alive = np.ones(env.num_envs, dtype=bool)
    climbing = np.ones(env.num_envs, dtype=bool)
    pressed = np.zeros((env.max_episode_length, env.num_envs), dtype=bool)
    for step in range(env.max_episode_length - 1):  # the last step resets every world
        if hold_heading:  # as mujoco_drake_flight.py's
            hold_the_heading(env)
        obs, _, dones, extras = env.step(act(obs))
        alive &= ~(dones.numpy() & ~extras["time_outs"].numpy())
        q = env.robot_quantities()
        climbing &= alive & (np.asarray(q.p_WB)[:, 0] < top_x)
        force = np.asarray(q.foot_force_W)[:, :2]  # the front feet (FR, FL)
        press = (force[..., 0] < -np.abs(force[..., 2])) & (np.linalg.norm(force, axis=-1) > PRESS_FORCE_N)
        pressed[step] = press.any(axis=1) & climbing
    dt = env.dt
    reached = alive & (np.asarray(env.robot_quantities().p_WB)[:, 0] >= top_x)
    env.close()
    seconds = pressed.sum(axis=0) * dt
    longest = np.zeros(env.num_envs)
    for world in range(env.num_envs):
        run = 0
        for value in pressed[:, world]:
            run = run + 1 if value else 0
            longest[world] = max(longest[world], run * dt)
    return {
        "policy": policy_name,
        "risers": risers,
        "hold_heading": hold_heading,
        "worlds": int(env.num_envs),
        "reached_top": int(reached.sum()),
        "press_s_median": float(np.median(seconds)),
        "press_s_p90": float(np.percentile(seconds, 90)),
        "press_s_max": float(seconds.max()),
        "share_with_a_long_press": float((longest >= LONG_PRESS_S - 1e-9).mean()),
    }


def main(argv: list[str] | None = None) -> int:
    from paloco_drake.cli import OneLineErrorParser

    parser = OneLineErrorParser(description=__doc__.splitlines()[0])
    parser.add_argument("policies", nargs="+")
    parser.add_argument("--risers", choices=("ramp", "box"), default="box")
    parser.add_argument("--hold-heading", action="store_true", help="Drake's heading hold, as mujoco_drake_flight.py's")
    parser.add_argument(
        "--worlds", type=int, default=32, help="worlds walked (32 in the files made before it was a setting)"
    )
    arguments = parser.parse_args(argv)
    if not 1 <= arguments.worlds <= 1024:
        parser.error(f"--worlds must be in [1, 1024], got {arguments.worlds}")
    from stairs_trials import load_policies

    load_policies(parser, arguments.policies)
    for name in arguments.policies:
        print(json.dumps(measure(name, arguments.risers, arguments.hold_heading, arguments.worlds)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
