"""Benchmark: the env's policy steps per second against MuJoCo's raw physics on the same model and batch.

    python -m training.bench_env --num-envs 1024 [--json] [--preset cpu] [--terrain flat|curriculum]
        [--backend warp [--device cuda] [--arrays numpy|torch]] [--torch-arrays]

Measures, interleaved over --repeats rounds (the best of each is kept, since other jobs on
the machine only ever slow a round down):

- the physics limit: the env's model and batch size, robots standing held by the PD
  (ctrl = default pose), 4 substeps per policy step, no observations or rewards, with
  ``mujoco.rollout.Rollout`` (what the issue names) and with ``mujoco.batch.Batch`` (what the
  env steps); the limit is the faster of the two;
- the env: ``Go1MujocoEnv.step`` with random actions (normal, --action-std), observations,
  rewards, randomization, perturbations, kicks and resets, and where its time goes;
- the same physics under the env's own random actions (the batch alone, replaying the env's
  targets), which separates the env's overhead from the dearer physics of a flailing robot;
- with --backend warp, the env on MuJoCo Warp (its arithmetic on --arrays), and with --torch-arrays the C MuJoCo
  env with its arithmetic on torch tensors (physics.arrays torch) instead of numpy, in the same rounds.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time

import mujoco
import mujoco.batch
import mujoco.rollout
import numpy as np
import torch

from paloco_drake.action import joint_targets_from_action
from paloco_drake.cli import OneLineErrorParser, check_range, check_seed, finite_float
from paloco_drake.models.go1 import constants
from paloco_drake.typed_yaml import ConfigError
from training.env.backends import BackendError
from training.env.config import load_env_config
from training.env.go1_env import TIMING_SECTIONS, Go1MujocoEnv

SETTLE_POLICY_STEPS = 75
"""1.5 s: the spawned robots land and come to rest before the standing-limit timings."""


def _standing_batch(env: Go1MujocoEnv) -> mujoco.batch.Batch:
    """A batch of the env's model with the env's spawn states, settled to standing under the PD."""
    model = env.training_model.model
    batch = mujoco.batch.Batch(model, env.num_envs, nthread=env.cfg.physics.num_threads)
    batch.state[:] = env.batch.state
    batch.bind("ctrl")[:] = constants.DEFAULT_JOINT_ANGLES
    batch.bind("xfrc_applied")[:] = 0.0
    batch.step(nstep=SETTLE_POLICY_STEPS * env.cfg.physics.decimation)
    return batch


def _time_batch(batch: mujoco.batch.Batch, targets: list[np.ndarray], decimation: int, start: np.ndarray) -> float:
    batch.state[:] = start
    ctrl = batch.bind("ctrl")
    begin = time.perf_counter()
    for q_target in targets:
        ctrl[:] = q_target
        batch.step(nstep=decimation)
    return len(targets) * batch.nsim / (time.perf_counter() - begin)


def _time_rollout(
    rollout: mujoco.rollout.Rollout,
    model: mujoco.MjModel,
    datas: list[mujoco.MjData],
    initial_states: np.ndarray,
    num_policy_steps: int,
    decimation: int,
) -> float:
    num_worlds = initial_states.shape[0]
    nstate = initial_states.shape[1]
    control = np.ascontiguousarray(np.broadcast_to(constants.DEFAULT_JOINT_ANGLES, (num_worlds, decimation, model.nu)))
    states = np.empty((num_worlds, decimation, nstate))
    sensordata = np.empty((num_worlds, decimation, model.nsensordata))
    current = initial_states.copy()
    models = [model] * num_worlds
    begin = time.perf_counter()
    for _ in range(num_policy_steps):
        rollout.rollout(
            models, datas, current, control, state=states, sensordata=sensordata, skip_checks=True, nstep=decimation
        )
        current[:] = states[:, -1]
    return num_policy_steps * num_worlds / (time.perf_counter() - begin)


def _full_physics_states(model: mujoco.MjModel, batch: mujoco.batch.Batch) -> np.ndarray:
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    states = np.empty((batch.nsim, mujoco.mj_stateSize(model, spec)))
    data = mujoco.MjData(model)
    for world in range(batch.nsim):  # set-up only, not timed
        batch.get_data(world, data)
        mujoco.mj_getState(model, data, states[world], spec)
    return states


def _time_env(env: Go1MujocoEnv, actions: list[torch.Tensor]) -> float:
    """Policy steps per second of env.step over actions (env.timing holds where the time went)."""
    env.reset_timing()
    begin = time.perf_counter()
    for action in actions:
        env.step(action)
    return len(actions) * env.num_envs / (time.perf_counter() - begin)


def run_benchmark(
    num_envs: int,
    preset: str,
    terrain_mode: str,
    num_policy_steps: int,
    repeats: int,
    action_std: float,
    seed: int,
    backend: str = "mujoco",
    device: str = "cpu",
    arrays: str = "auto",
    torch_arrays: bool = False,
) -> dict:
    """The figures above; with backend 'warp' also the same env on MuJoCo Warp (on device, its arithmetic on
    `arrays`), and with torch_arrays the C MuJoCo env on torch arrays, each timed in the same rounds with the same
    actions, with its ratio to the C MuJoCo env on numpy."""
    config = load_env_config(preset, {"num_envs": num_envs, "seed": seed, "terrain": {"mode": terrain_mode}})
    config = dataclasses.replace(config, physics=dataclasses.replace(config.physics, arrays="numpy"))
    env = Go1MujocoEnv(config)
    warp_env = torch_env = None
    if backend == "warp":
        warp_physics = dataclasses.replace(config.physics, backend="warp", device=device, arrays=arrays)
        warp_env = Go1MujocoEnv(dataclasses.replace(config, physics=warp_physics))
    if torch_arrays:
        torch_physics = dataclasses.replace(config.physics, arrays="torch")
        torch_env = Go1MujocoEnv(dataclasses.replace(config, physics=torch_physics))
    model = env.training_model.model
    decimation = config.physics.decimation
    rng = np.random.default_rng(seed)
    actions = [torch.from_numpy(rng.normal(0.0, action_std, size=(num_envs, constants.NUM_JOINTS)).astype(np.float32))]
    actions *= num_policy_steps

    standing = _standing_batch(env)
    standing_start = np.array(standing.state)
    standing_targets = [
        np.broadcast_to(constants.DEFAULT_JOINT_ANGLES, (num_envs, constants.NUM_JOINTS))
    ] * num_policy_steps
    rollout = mujoco.rollout.Rollout(nthread=config.physics.num_threads)
    rollout_datas = [mujoco.MjData(model) for _ in range(max(config.physics.num_threads, 1))]
    rollout_start = _full_physics_states(model, standing)
    replay = mujoco.batch.Batch(model, num_envs, nthread=config.physics.num_threads)

    # Warm up every path once (thread pools, allocations, the env's first resets).
    for k in range(5):
        env.step(actions[k])
        if warp_env is not None:
            warp_env.step(actions[k])  # the first call also compiles (or loads) MuJoCo Warp's kernels
        if torch_env is not None:
            torch_env.step(actions[k])
    best = {"rollout": 0.0, "batch_standing": 0.0, "env": 0.0, "batch_same_actions": 0.0, "torch_env": 0.0}
    best_warp_timing, best_warp_rate = None, 0.0
    best_timing, best_env_rate = None, 0.0
    for _ in range(repeats):
        best["rollout"] = max(
            best["rollout"], _time_rollout(rollout, model, rollout_datas, rollout_start, num_policy_steps, decimation)
        )
        best["batch_standing"] = max(
            best["batch_standing"], _time_batch(standing, standing_targets, decimation, standing_start)
        )
        env_start = np.array(env.batch.state)
        env_rate = _time_env(env, actions)
        if env_rate > best_env_rate:
            best_env_rate, best_timing = env_rate, dict(env.timing)
        best["env"] = max(best["env"], env_rate)
        env_targets = [joint_targets_from_action(action.numpy().astype(np.float64)) for action in actions]
        best["batch_same_actions"] = max(
            best["batch_same_actions"], _time_batch(replay, env_targets, decimation, env_start)
        )
        if warp_env is not None:
            warp_rate = _time_env(warp_env, actions)
            if warp_rate > best_warp_rate:
                best_warp_rate, best_warp_timing = warp_rate, dict(warp_env.timing)
        if torch_env is not None:
            best["torch_env"] = max(best["torch_env"], _time_env(torch_env, actions))
    rollout.close()

    physics_limit = max(best["rollout"], best["batch_standing"])
    total = sum(best_timing.values())
    warp = {}
    if warp_env is not None:
        warp_total = sum(best_warp_timing.values())
        warp = {
            "warp_device": device,
            "warp_arrays": warp_env.arrays,
            "warp_env_policy_steps_per_s": round(best_warp_rate),
            "warp_vs_mujoco_env": round(best_warp_rate / best["env"], 3),
            "warp_env_step_ms": round(1000.0 * warp_total / num_policy_steps, 2),
            "warp_env_step_breakdown_ms": {
                k: round(1000.0 * best_warp_timing[k] / num_policy_steps, 2) for k in TIMING_SECTIONS
            },
        }
    if torch_env is not None:
        warp["torch_arrays_env_policy_steps_per_s"] = round(best["torch_env"])
        warp["torch_arrays_vs_numpy_env"] = round(best["torch_env"] / best["env"], 3)
    return {
        "num_envs": num_envs,
        "preset": preset,
        "terrain": terrain_mode,
        "physics_limit_policy_steps_per_s": round(physics_limit),
        "env_policy_steps_per_s": round(best["env"]),
        "ratio": round(best["env"] / physics_limit, 3),
        "rollout_standing_policy_steps_per_s": round(best["rollout"]),
        "batch_standing_policy_steps_per_s": round(best["batch_standing"]),
        "batch_same_actions_policy_steps_per_s": round(best["batch_same_actions"]),
        "ratio_vs_same_actions_physics": round(best["env"] / best["batch_same_actions"], 3),
        "env_step_ms": round(1000.0 * total / num_policy_steps, 2),
        "env_step_breakdown_ms": {k: round(1000.0 * best_timing[k] / num_policy_steps, 2) for k in TIMING_SECTIONS},
        "env_step_breakdown_fraction": {k: round(best_timing[k] / total, 3) for k in TIMING_SECTIONS},
        "action_std": action_std,
        "policy_steps_timed": num_policy_steps,
        "repeats": repeats,
        **warp,
    }


def main() -> None:
    parser = OneLineErrorParser(prog="python -m training.bench_env", description=__doc__.split("\n\n")[0])
    parser.add_argument("--num-envs", type=int, default=1024)
    parser.add_argument("--preset", default="cpu")
    parser.add_argument("--terrain", default="flat", choices=("flat", "curriculum"), help="plane or height-field tiles")
    parser.add_argument("--steps", type=int, default=40, help="policy steps per timed round")
    parser.add_argument("--repeats", type=int, default=3, help="interleaved rounds; the best of each is kept")
    parser.add_argument("--action-std", type=finite_float, default=0.5, help="std of the random actions (policy units)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true", help="print one JSON line")
    parser.add_argument(
        "--backend",
        choices=("mujoco", "warp"),
        default="mujoco",
        help="warp: also time the env on MuJoCo Warp, beside the C MuJoCo env, in the same rounds",
    )
    parser.add_argument("--device", default="cpu", help="MuJoCo Warp's device with --backend warp: cpu, cuda, cuda:N")
    parser.add_argument(
        "--arrays",
        choices=("auto", "numpy", "torch"),
        default="auto",
        help="the warp env's arithmetic (physics.arrays; auto: torch on a GPU, numpy on the CPU)",
    )
    parser.add_argument(
        "--torch-arrays", action="store_true", help="also time the C MuJoCo env with its arithmetic on torch tensors"
    )
    arguments = parser.parse_args()
    check_range(parser, "--num-envs", arguments.num_envs, 1, 65536)
    check_range(parser, "--steps", arguments.steps, 1, 100_000)
    check_range(parser, "--repeats", arguments.repeats, 1, 100)
    check_range(parser, "--action-std", arguments.action_std, 0.0, 100.0)
    check_seed(parser, "--seed", arguments.seed)
    try:
        load_env_config(arguments.preset, {"physics": {"backend": arguments.backend, "device": arguments.device}})
        result = run_benchmark(
            arguments.num_envs,
            arguments.preset,
            arguments.terrain,
            arguments.steps,
            arguments.repeats,
            arguments.action_std,
            arguments.seed,
            arguments.backend,
            arguments.device,
            arguments.arrays,
            arguments.torch_arrays,
        )
    except (ConfigError, BackendError) as error:
        print(f"error: {error}", file=sys.stderr)
        sys.exit(2)
    if arguments.json:
        print(json.dumps(result))
        return
    print(f"{result['num_envs']} worlds, preset {result['preset']}, terrain {result['terrain']}")
    print(
        f"  physics limit (standing, PD held): {result['physics_limit_policy_steps_per_s']:>9,} policy steps/s"
        f"  (rollout {result['rollout_standing_policy_steps_per_s']:,},"
        f" batch {result['batch_standing_policy_steps_per_s']:,})"
    )
    print(
        f"  env, random actions:               {result['env_policy_steps_per_s']:>9,} policy steps/s"
        f"  ratio {result['ratio']:.3f}"
    )
    print(
        f"  physics alone under those actions: {result['batch_same_actions_policy_steps_per_s']:>9,} policy steps/s"
        f"  env / that {result['ratio_vs_same_actions_physics']:.3f}"
    )
    print(f"  env step {result['env_step_ms']:.2f} ms:")
    for section in TIMING_SECTIONS:
        print(
            f"    {section:<13} {result['env_step_breakdown_ms'][section]:7.2f} ms"
            f"  {100 * result['env_step_breakdown_fraction'][section]:5.1f} %"
        )
    if "warp_env_policy_steps_per_s" in result:
        print(
            f"  env on MuJoCo Warp ({result['warp_device']}, {result['warp_arrays']}): "
            f"{result['warp_env_policy_steps_per_s']:>9,} policy steps/s  warp / C MuJoCo env "
            f"{result['warp_vs_mujoco_env']:.3f}"
        )
        print(f"  warp env step {result['warp_env_step_ms']:.2f} ms:")
        for section in TIMING_SECTIONS:
            print(f"    {section:<13} {result['warp_env_step_breakdown_ms'][section]:7.2f} ms")
    if "torch_arrays_env_policy_steps_per_s" in result:
        print(
            f"  env on torch arrays (C MuJoCo):    {result['torch_arrays_env_policy_steps_per_s']:>9,} policy steps/s"
            f"  torch / numpy env {result['torch_arrays_vs_numpy_env']:.3f}"
        )


if __name__ == "__main__":
    main()
