"""Does a teacher that observes A_t respond to its damping entries? Its state latent and action, with A_t's
damping set to 0 and to 2 N m s/rad on the same 256 walking worlds (cpu preset, after 3 s of walking).

python docs/issue13_generation6/experiments/damping/teacher_reads_damping.py TEACHER_POLICY (PYTHONPATH=.)
"""

import sys

import torch

from paloco_drake import privileged
from paloco_drake.policies import load_policy
from training.env.config import load_env_config
from training.env.go1_env import Go1MujocoEnv
from training.evaluation.protocols import env_config_for_policy, policy_runner

WALKING_STEPS = 150


def main(policy_name: str) -> None:
    teacher = load_policy(policy_name)
    config = load_env_config("cpu", {"num_envs": 256})
    groups, act = policy_runner(teacher)
    env = Go1MujocoEnv(env_config_for_policy(config, teacher), observation_groups=groups)
    observations = env.get_observations()
    for _ in range(WALKING_STEPS):
        observations, *_ = env.step(act(observations))
    env.close()
    damping = privileged.ACTUATOR_SLICES["joint_damping"]
    columns = slice(privileged.STATE_OBSERVATION_SIZE + damping.start, privileged.STATE_OBSERVATION_SIZE + damping.stop)
    state = observations["state"]
    undamped, damped = state.clone(), state.clone()
    undamped[:, columns] = 0.0
    damped[:, columns] = 2.0 * privileged.ACTUATOR_SCALES[damping][0]
    encoder = teacher.encoder.state_encoder
    others = (observations["policy"], observations["force"], observations["terrain"])
    with torch.inference_mode():
        latent_spread = encoder(state).std(0)
        latent_change = (encoder(damped) - encoder(undamped)).abs().mean(0)
        action_undamped, action_damped = teacher(*others, undamped), teacher(*others, damped)
    print("state latent's spread across worlds", latent_spread.numpy().round(3))
    print("its mean |change|, damping 0 -> 2  ", latent_change.numpy().round(3))
    change = (action_damped - action_undamped).pow(2)
    print(f"action rms {action_undamped.pow(2).mean().sqrt():.3f}, rms change {change.mean().sqrt():.3f}")
    print("rms change per joint", change.mean(0).sqrt().numpy().round(3))


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(f"usage: {sys.argv[0]} TEACHER_POLICY (a teacher trained observing A_t)")
    try:
        teacher = load_policy(sys.argv[1])
    except (ValueError, OSError) as error:
        sys.exit(f"error: {error}")
    if getattr(teacher, "state_size", None) != privileged.STATE_WITH_ACTUATORS_SIZE:
        sys.exit(
            f"error: {sys.argv[1]} is not a teacher that observes A_t (S_t of {privileged.STATE_WITH_ACTUATORS_SIZE})"
        )
    main(sys.argv[1])
