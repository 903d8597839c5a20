"""Speed, motor torque and joint speed of a policy walking at 1 m/s in the MuJoCo env, by joint damping.

python docs/issue13_generation6/experiments/damping/speed_and_torque_by_damping.py POLICY 0,1,2,2.5,3.5
(from the repository root, PYTHONPATH=.): 64 worlds, 8 s, the model's motors (the flat suite case's env), each
thigh and calf joint at the given damping (N m s/rad; abduction at the randomization's factor of it), no friction.
"""

import argparse
import math
import sys

import numpy as np

from paloco_drake.policies import load_policy
from training.env.config import load_env_config
from training.env.go1_env import Go1MujocoEnv
from training.evaluate import _arguments
from training.evaluation.protocols import env_config_for_policy, evaluation_env_config, policy_runner, with_joint_losses

SETTLE_STEPS = 100


def main(policy_name: str, dampings: list[float]) -> None:
    policy = load_policy(policy_name)
    arguments = _arguments(["--policy", policy_name, "--num-envs", "64", "--duration", "8"])
    base = load_env_config("cpu")
    for damping in dampings:
        config = evaluation_env_config(
            base,
            arguments.num_envs,
            arguments.duration,
            arguments.command,
            arguments.seed,
            arguments.force_window,
            arguments.actuators,
        )
        groups, act = policy_runner(policy)
        env_config = env_config_for_policy(with_joint_losses(config, damping, 0.0), policy)
        env = Go1MujocoEnv(env_config, observation_groups=groups)
        observations = env.get_observations()
        torques, joint_speeds, forward_speeds = [], [], []
        limits = env.actuator_parameters.torque_limit.copy()
        for step in range(env.max_episode_length - 1):
            observations, *_ = env.step(act(observations))
            quantities = env.robot_quantities()
            if step > SETTLE_STEPS:
                torques.append(quantities.joint_torques)
                joint_speeds.append(quantities.joint_velocities)
                forward_speeds.append(quantities.v_WB_B[:, 0])
        env.close()
        torques, joint_speeds = np.abs(np.stack(torques)), np.abs(np.stack(joint_speeds))
        saturated = torques >= 0.99 * limits[None]
        print(f"damping {damping}: forward velocity {np.mean(forward_speeds):.3f} m/s")
        for k, kind in enumerate(("hip", "thigh", "calf")):
            joints = [3 * leg + k for leg in range(4)]
            print(
                f"  {kind:5s} mean |tau| {torques[..., joints].mean():5.2f} N m (limit {limits[0, joints[0]]:.1f}), "
                f"saturated {100 * saturated[..., joints].mean():4.1f} %, "
                f"mean |qd| {joint_speeds[..., joints].mean():.2f} rad/s"
            )


def dampings(text: str) -> list[float]:
    """N m s/rad; a comma-separated list of finite values >= 0."""
    try:
        values = [float(value) for value in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a comma-separated list of numbers: {text!r}") from None
    if not values or not all(math.isfinite(value) and value >= 0.0 for value in values):
        raise argparse.ArgumentTypeError(f"dampings must be finite and >= 0, got {text!r}")
    return values


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policy", help="a shipped policy's name or a policy file")
    parser.add_argument("dampings", type=dampings, help="N m s/rad, e.g. 0,1,2")
    arguments = parser.parse_args()
    try:
        load_policy(arguments.policy)
    except (ValueError, OSError) as error:
        sys.exit(f"error: {error}")
    main(arguments.policy, arguments.dampings)
