"""Benchmark: a teacher's PPO update with the mirror loss, rsl_rl's PPO against MirrorPPO, on the same data size.

    python -m training.bench_update [--preset cpu] [--variant paloco] [--num-envs 1024] [--rounds 3] [--json]

Each round fills one rollout (the preset's steps per env, the env's own observations under the policy's actions)
for each algorithm, built from the same seed, then times its ``update()`` (the preset's epochs and mini-batches,
its mirror augmentation and mirror loss). Rounds alternate between the two and the best of each is kept, since
other jobs on the machine only ever slow a round down. MirrorPPO's mirror loss reads the action means of PPO's own
pass over the augmented batch (training/algorithms/ppo.py); rsl_rl's runs the actor a second time.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import io
import json
import sys
import time

import torch

from paloco_drake.cli import OneLineErrorParser, check_range
from paloco_drake.typed_yaml import ConfigError
from paloco_drake.variants import TEACHER_VARIANTS
from training.env.go1_env import Go1MujocoEnv
from training.stages.config import load_stage_config, rsl_rl_teacher_config

ALGORITHMS = {"rsl_rl PPO": "PPO", "MirrorPPO": "training.algorithms.ppo:MirrorPPO"}


def _algorithm(class_name: str, env: Go1MujocoEnv, train_cfg: dict):
    from rsl_rl.utils import resolve_callable

    config = copy.deepcopy(train_cfg)
    config["algorithm"]["class_name"] = class_name
    config["multi_gpu"] = None
    torch.manual_seed(0)
    with contextlib.redirect_stdout(io.StringIO()):  # rsl_rl prints the model summaries
        algorithm = resolve_callable(class_name).construct_algorithm(env.get_observations(), env, config, "cpu")
    algorithm.train_mode()
    return algorithm


def _timed_update(algorithm, env: Go1MujocoEnv, steps: int) -> float:
    observations = env.get_observations()
    with torch.inference_mode():
        for _ in range(steps):
            actions = algorithm.act(observations)
            observations, rewards, dones, extras = env.step(actions)
            algorithm.process_env_step(observations, rewards, dones, extras)
        algorithm.compute_returns(observations)
    begin = time.perf_counter()
    algorithm.update()
    return time.perf_counter() - begin


def main(argv: list[str] | None = None) -> int:
    parser = OneLineErrorParser(prog="python -m training.bench_update", description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="cpu")
    parser.add_argument("--variant", choices=TEACHER_VARIANTS, default="paloco")
    parser.add_argument("--num-envs", type=int, default=1024)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--json", action="store_true")
    arguments = parser.parse_args(argv)
    check_range(parser, "--num-envs", arguments.num_envs, 1, 65536)
    check_range(parser, "--rounds", arguments.rounds, 1, 100)
    try:
        env_config, stage = load_stage_config("teacher", arguments.preset)
    except ConfigError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    if not stage.ppo.mirror_augmentation:
        print(f"error: {arguments.preset}: teacher.ppo.mirror_augmentation is off; nothing to compare", file=sys.stderr)
        return 2
    env = Go1MujocoEnv(dataclasses.replace(env_config, num_envs=arguments.num_envs))
    train_cfg = rsl_rl_teacher_config(arguments.variant, stage)
    algorithms = {name: _algorithm(class_name, env, train_cfg) for name, class_name in ALGORITHMS.items()}
    best = {name: float("inf") for name in algorithms}
    for _ in range(arguments.rounds):
        for name, algorithm in algorithms.items():
            best[name] = min(best[name], _timed_update(algorithm, env, stage.ppo.num_steps_per_env))
    figures = {
        "preset": arguments.preset,
        "variant": arguments.variant,
        "num_envs": arguments.num_envs,
        "samples_per_update": arguments.num_envs * stage.ppo.num_steps_per_env,
        "mirror_loss_coefficient": stage.ppo.mirror_loss_coefficient,
        "update_s": best,
        "speedup": best["rsl_rl PPO"] / best["MirrorPPO"],
    }
    if arguments.json:
        print(json.dumps(figures))
    else:
        for name, seconds in best.items():
            print(f"{name:>12}: {seconds:.3f} s per update (best of {arguments.rounds})")
        print(f"MirrorPPO / rsl_rl PPO speed-up: {figures['speedup']:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
