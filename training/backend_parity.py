"""Parity of the training env's two physics backends: the same worlds, seeds and actions in C MuJoCo and MuJoCo Warp.

    python -m training.backend_parity [--terrain flat|curriculum] [--steps 200] [--num-envs 16]
                                      [--arrays numpy|torch] [--json]

The actions come from the shipped PA-LOCO teacher acting on the C MuJoCo env's observations, and both envs get
them. Two figures per quantity (trunk position, joint angles, noise-free o_t, reward):

- free-running: both envs run on their own from the same start. MuJoCo Warp computes in float32, C MuJoCo in
  float64, and walking with contacts is chaotic, so the difference grows from about 1e-7 until a contact
  happens a step earlier in one of them; the figures are percentiles over the worlds at chosen steps;
- one step from the same state: before every step the warp env's qpos and qvel are set to the C env's, so the
  difference is that of one policy step's physics (and the observation and reward of its outcome) alone.

On flat ground both agree closely; on the terrain's height field they do not collide alike (MuJoCo Warp runs the
general convex collision on its prisms, C MuJoCo its own height-field routine), which the figures show.

``--arrays torch`` runs the warp env's own arithmetic on torch tensors over MuJoCo Warp's arrays (the GPU path,
physics.arrays), in float32; the reference stays C MuJoCo with numpy.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass

import numpy as np
import torch

from paloco_drake.arrays import TorchRandom, host_array
from paloco_drake.cli import OneLineErrorParser, check_range
from training.env.backends import BackendError
from training.env.config import load_env_config
from training.env.go1_env import Go1MujocoEnv
from training.evaluation.protocols import env_config_for_policy

QUANTITIES = ("trunk_position", "joint_positions", "observation", "reward")


@dataclass
class StepRecord:
    trunk_position: np.ndarray
    joint_positions: np.ndarray
    observation: np.ndarray
    reward: np.ndarray
    done: np.ndarray


def parity_envs(
    terrain: str, num_envs: int, seed: int = 0, preset: str = "cpu", policy=None, arrays: str = "numpy"
) -> tuple[Go1MujocoEnv, Go1MujocoEnv]:
    """(C MuJoCo env, MuJoCo Warp env on the CPU with its arithmetic on `arrays`), alike in everything else; their
    state group is what `policy` reads (training.evaluation.protocols.env_config_for_policy) when one is given."""
    overrides = {"num_envs": num_envs, "seed": seed, "terrain": {"mode": terrain}}
    configs = [
        load_env_config(preset, {**overrides, "physics": {"backend": backend, "arrays": kind}})
        for backend, kind in (("mujoco", "numpy"), ("warp", arrays))
    ]
    if policy is not None:
        configs = [env_config_for_policy(config, policy) for config in configs]
    reference, candidate = configs
    # The same worlds: on torch arrays the warp env replays numpy's draws of the same seed (its own stream, a torch
    # Generator, would draw other commands, masses and noise).
    stream = None
    if arrays == "torch":
        stream = TorchRandom(candidate.seed, "cpu", torch.float32, host=np.random.default_rng(candidate.seed))
    return Go1MujocoEnv(reference), Go1MujocoEnv(candidate, random_stream=stream)


def _record(env: Go1MujocoEnv, rewards, dones) -> StepRecord:
    qpos = host_array(env.qpos).astype(np.float64)
    return StepRecord(
        trunk_position=qpos[:, 0:3],
        joint_positions=qpos[:, env.training_model.joint_qpos],
        # Noise-free: once two worlds end an episode at different steps, the shared random stream (noise included)
        # is drawn differently in the two envs.
        observation=host_array(env.noise_free_observation()).astype(np.float64),
        reward=host_array(rewards).astype(np.float64),
        done=host_array(dones).copy(),
    )


def copy_state(source: Go1MujocoEnv, target: Go1MujocoEnv) -> None:
    """target's worlds put in source's state (qpos, qvel), whatever the arrays of each."""
    for name in ("qpos", "qvel"):
        destination = getattr(target, name)
        values = host_array(getattr(source, name))
        if isinstance(destination, torch.Tensor):
            destination[:] = torch.as_tensor(values, dtype=destination.dtype, device=destination.device)
        else:
            destination[:] = values


def run_parity(
    reference: Go1MujocoEnv, candidate: Go1MujocoEnv, policy, steps: int, resync: bool
) -> tuple[list[StepRecord], list[StepRecord]]:
    """Steps both envs with the actions the policy takes on the reference env's observations."""
    observations = reference.get_observations()
    records: tuple[list[StepRecord], list[StepRecord]] = ([], [])
    for _ in range(steps):
        with torch.inference_mode():
            actions = policy(
                observations["policy"], observations["force"], observations["terrain"], observations["state"]
            )
        if resync:
            copy_state(reference, candidate)
        for env, log in zip((reference, candidate), records):
            step_observations, rewards, dones, _ = env.step(actions)
            log.append(_record(env, rewards, dones))
            if env is reference:
                observations = step_observations
    return records


def _errors(reference: list[StepRecord], candidate: list[StepRecord], quantity: str, step: int) -> np.ndarray:
    """(N,) largest absolute difference per world of a quantity at a step."""
    difference = np.abs(getattr(reference[step], quantity) - getattr(candidate[step], quantity))
    return difference.reshape(difference.shape[0], -1).max(axis=1)


def summarize(reference: list[StepRecord], candidate: list[StepRecord], checkpoints: list[int]) -> dict:
    """Percentiles over the worlds (median, 90 %, max) of each quantity's difference at each checkpoint step,
    the worst over all steps, and how many episode ends the two disagree on."""
    summary: dict = {"steps": len(reference), "quantities": {}}
    for quantity in QUANTITIES:
        per_step = np.stack([_errors(reference, candidate, quantity, k) for k in range(len(reference))])
        summary["quantities"][quantity] = {
            "at_step": {
                str(step + 1): {
                    "median": float(np.median(per_step[step])),
                    "p90": float(np.percentile(per_step[step], 90)),
                    "max": float(per_step[step].max()),
                }
                for step in checkpoints
                if step < len(reference)
            },
            "max_over_steps_median_world": float(np.median(per_step, axis=1).max()),
            "max_over_steps": float(per_step.max()),
        }
    summary["episode_end_disagreements"] = int(sum(int((r.done != c.done).sum()) for r, c in zip(reference, candidate)))
    return summary


def _arguments(argv: list[str] | None):
    parser = OneLineErrorParser(prog="python -m training.backend_parity", description=__doc__.splitlines()[0])
    parser.add_argument("--terrain", choices=("flat", "curriculum"), default="flat")
    parser.add_argument("--steps", type=int, default=200, help="policy steps (50 Hz)")
    parser.add_argument("--num-envs", type=int, default=16)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--arrays", choices=("numpy", "torch"), default="numpy", help="the warp env's arithmetic (physics.arrays)"
    )
    parser.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    arguments = parser.parse_args(argv)
    check_range(parser, "--steps", arguments.steps, 1, 100_000)
    check_range(parser, "--num-envs", arguments.num_envs, 1, 65_536)
    return arguments


def main(argv: list[str] | None = None) -> int:
    arguments = _arguments(argv)
    from paloco_drake.policies import load_policy

    try:
        policy = load_policy("paloco_teacher")
        results = {
            "terrain": arguments.terrain,
            "num_envs": arguments.num_envs,
            "seed": arguments.seed,
            "arrays": arguments.arrays,
        }
        checkpoints = [k - 1 for k in (1, 10, 50, 100, 200, 500, 1000) if k <= arguments.steps]
        for mode, resync in (("free_running", False), ("one_step", True)):
            reference, candidate = parity_envs(
                arguments.terrain, arguments.num_envs, arguments.seed, policy=policy, arrays=arguments.arrays
            )
            records = run_parity(reference, candidate, policy, arguments.steps, resync)
            results[mode] = summarize(*records, checkpoints)
    except BackendError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    if arguments.json:
        print(json.dumps(results, indent=1))
        return 0
    print(
        f"backend parity, {arguments.terrain}, {arguments.num_envs} worlds, {arguments.steps} policy steps, "
        f"warp env on {arguments.arrays}"
    )
    for mode in ("free_running", "one_step"):
        print(f"{mode}: episode ends that differ: {results[mode]['episode_end_disagreements']}")
        for quantity, figures in results[mode]["quantities"].items():
            cells = "  ".join(
                f"@{step}: {f['median']:.1e}/{f['p90']:.1e}/{f['max']:.1e}" for step, f in figures["at_step"].items()
            )
            print(f"  {quantity:16s} median/p90/max {cells}  worst {figures['max_over_steps']:.1e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
