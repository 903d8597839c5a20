"""What every stage's run shares: options, opening a new or resumed run, the loop with its stop signals, the
iteration target, and writing policy.pt from the final checkpoint."""

from __future__ import annotations

import contextlib
import signal
import time
from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import torch

from paloco_drake.cli import SEED_LIMIT
from paloco_drake.policies import save_policy
from paloco_drake.typed_yaml import ConfigError
from training.env.backends import ARRAY_LIBRARIES, BACKENDS
from training.env.config import EnvConfig, actuators_observed
from training.env.go1_env import Go1MujocoEnv
from training.stages import distributed
from training.stages.checkpoints import CheckpointError
from training.stages.config import load_stage_config
from training.stages.run_folder import POLICY_FILE, RunFolder, newest_checkpoint, open_run, policy_from_checkpoint

INTERRUPTED_EXIT_STATUS = 130


@dataclass(frozen=True)
class StageOptions:
    """The arguments every stage takes (``python -m training.train STAGE ...``)."""

    preset: str = "cpu"
    """paper, cpu, smoke, or a YAML file (a new run)."""
    resume: Path | None = None
    """A run folder to continue."""
    iterations: int | None = None
    """Iterations to run from here (default: to the run's target, which a new run takes from its preset)."""
    run_dir: Path | None = None
    """Folder of a new run (default runs/<stage>/<label>_<preset>_<time>)."""
    seed: int | None = None
    """Overrides the env (and torch) seed of a new run."""
    show_progress: bool = True
    backend: str | None = None
    """Overrides the env's physics backend ('mujoco' or 'warp'; a new run records it in config.yaml)."""
    device: str = "cpu"
    """Torch device of the networks and observations ('cpu', 'cuda', 'cuda:<n>'), and MuJoCo Warp's with backend
    'warp' (C MuJoCo always steps on the CPU; its observations then move to the device)."""
    arrays: str | None = None
    """Overrides physics.arrays, the kind of the env's own arrays ('auto', 'numpy', 'torch')."""

    def __post_init__(self) -> None:
        if self.backend is not None and self.backend not in BACKENDS:
            raise ConfigError(f"--backend must be one of {', '.join(BACKENDS)}, got {self.backend!r}")
        if self.arrays is not None and self.arrays not in ARRAY_LIBRARIES:
            raise ConfigError(f"--arrays must be one of {', '.join(ARRAY_LIBRARIES)}, got {self.arrays!r}")
        if not (self.device == "cpu" or self.device == "cuda" or self.device.startswith("cuda:")):
            raise ConfigError(f"--device must be 'cpu', 'cuda' or 'cuda:<n>', got {self.device!r}")
        if self.iterations is not None and self.iterations < 1:
            raise ConfigError(f"--iterations must be at least 1, got {self.iterations}")
        if self.seed is not None and not 0 <= self.seed < SEED_LIMIT:
            raise ConfigError(f"--seed must be in [0, 2^32), got {self.seed}")
        if self.resume is not None and (self.run_dir is not None or self.seed is not None):
            raise ConfigError("--run-dir and --seed are for a new run; a resumed run keeps its own")


def new_stage_configs(stage: str, options: StageOptions) -> tuple[EnvConfig, Any]:
    """(env config, stage config) of a new run: the preset's, with --seed applied."""
    env_config, stage_config = load_stage_config(stage, options.preset)
    if options.seed is not None:
        env_config = replace(env_config, seed=options.seed)
    return with_backend(env_config, options), stage_config


def with_backend(env_config: EnvConfig, options: StageOptions) -> EnvConfig:
    """The env config with --backend, --device and --arrays applied (the warp backend simulates on the stage's
    device)."""
    physics = env_config.physics
    if options.arrays is not None:
        physics = replace(physics, arrays=options.arrays)
    if options.backend is not None:
        device = (
            distributed.process_device(options.device, distributed.current()) if options.backend == "warp" else "cpu"
        )
        physics = replace(physics, backend=options.backend, device=device)
    return replace(env_config, physics=physics)


def with_observed_actuators(env_config: EnvConfig, observed: bool, reason: str) -> EnvConfig:
    """The env config with A_t in its state group or not, as the network it feeds was trained (reason names
    it); a change from the preset is printed."""
    if env_config.domain_randomization.actuators.observed == observed:
        return env_config
    print(f"note: env.domain_randomization.actuators.observed set to {observed}: {reason}")
    return actuators_observed(env_config, observed)


def make_stage_env(env_config: EnvConfig, options: StageOptions, observation_groups: tuple[str, ...]) -> Go1MujocoEnv:
    """This process's env: in a process group, process r steps its own worlds with seed + r."""
    group = distributed.current()
    config = with_backend(env_config, options)
    config = replace(config, seed=(config.seed + group.rank) % SEED_LIMIT)
    torch.manual_seed(config.seed)
    return Go1MujocoEnv(config, device=stage_device(options), observation_groups=observation_groups)


def stage_device(options: StageOptions) -> str:
    return distributed.process_device(options.device, distributed.current())


def new_run_folder(stage: str, label: str, options: StageOptions, config: Any) -> RunFolder:
    preset_name = Path(options.preset).stem
    group = distributed.current()
    if group.is_distributed and options.run_dir is None:
        raise ConfigError("a run of several processes needs --run-dir (every process must name the same folder)")
    path = options.run_dir or Path("runs") / stage / f"{label}_{preset_name}_{time.strftime('%Y%m%d_%H%M%S')}"
    run = distributed.on_main_then_share(lambda: RunFolder.create(path, config))
    return run if group.is_main else open_run(path, stage, "--run-dir")


def resumed_run(stage: str, options: StageOptions) -> tuple[RunFolder, Path | None]:
    """(run, checkpoint to continue from) of ``--resume``: its newest readable checkpoint; None for a run that
    has none yet but started from another run's (``init_from``), which the stage then takes up."""
    run = open_run(options.resume, stage, "--resume")
    if newest_checkpoint(run.path) is None:
        if getattr(run.config, "init_from", None):
            return run, None
        raise CheckpointError(f"--resume {str(run.path)!r}: no checkpoint_*.pt in it yet")
    checkpoint, _ = run.checkpoint()
    run.print_notes()
    return run, checkpoint


def progress_fields(log: dict[str, float]) -> dict[str, str]:
    """The figures a locomotion run is watched by, for the progress bar."""
    fields = {}
    for key, label, fmt in (
        ("episode/tracking_lin_vel", "track", "{:.2f}"),
        ("curriculum/terrain_level", "terrain", "{:.2f}"),
        ("curriculum/max_force_xy", "Fmax", "{:.0f}N"),
    ):
        if key in log:
            fields[label] = fmt.format(log[key])
    return fields


@contextlib.contextmanager
def stop_signals_raise_keyboard_interrupt() -> Iterator[None]:
    """SIGTERM, and SIGINT, stop training the way Ctrl-C does: the runner checkpoints the last iteration.

    Without this a `kill` ends the process before the runner's checkpoint, and a job started in the
    background (`nohup ... &`) ignores SIGINT altogether (the shell sets it to SIG_IGN), so it could only
    be killed, losing up to checkpoint_interval iterations.
    """

    def raise_keyboard_interrupt(signal_number: int, frame: object) -> None:
        raise KeyboardInterrupt(signal.Signals(signal_number).name)

    previous = {
        signal_number: signal.signal(signal_number, raise_keyboard_interrupt)
        for signal_number in (signal.SIGTERM, signal.SIGINT)
    }
    try:
        yield
    finally:
        for signal_number, handler in previous.items():
            signal.signal(signal_number, handler)


def run_stage(run: RunFolder, runner, checkpoint: Path | None, options: StageOptions, name: str, resumed: bool) -> int:
    """Loads the checkpoint (if any), trains to the run's iteration target, writes policy.pt.

    The target: ``completed + --iterations`` when given, else a resumed run's saved target, else (a new run) the
    preset's iteration count; it is saved in config.yaml before the loop, so that a stopped run resumes to it.
    Returns 0, or 130 when a signal stopped the run (its last iteration checkpointed).
    """
    if checkpoint is not None:
        runner.load_checkpoint(checkpoint)
        source = checkpoint.name if checkpoint.parent == run.path else str(checkpoint)
        if distributed.current().is_main:
            print(f"continuing {run.path} from {source} (iteration {runner.completed_iterations})")
    completed = runner.completed_iterations
    if options.iterations is not None:
        target = completed + options.iterations
    elif resumed:
        target = run.target_iterations
    else:
        target = run.config.stage_config.iterations
    group = distributed.current()
    if group.is_main:
        run.set_target_iterations(target)
    iterations = max(target - completed, 0)
    if resumed and iterations == 0:
        print(f"{run.path} is at its target of {target} iterations; --iterations N trains N more")
    processes = f" x {group.world_size} processes" if group.is_distributed else ""
    if group.is_main:
        print(
            f"{name}: {runner.env.num_envs} worlds{processes}, {iterations} iterations to iteration {target}, "
            f"run folder {run.path}"
        )
    started = time.time()
    try:
        with stop_signals_raise_keyboard_interrupt():
            runner.learn(
                iterations,
                init_at_random_ep_len=True,
                checkpoint_interval=runner.cfg["save_interval"],
                progress_fields=progress_fields,
                show_progress=options.show_progress and group.is_main,
            )
    except KeyboardInterrupt:
        print(f"interrupted; the last checkpoint in {run.path} holds iteration {runner.completed_iterations}")
        return INTERRUPTED_EXIT_STATUS
    elapsed = time.time() - started
    if not group.is_main:
        return 0
    final_checkpoint = run.path / f"checkpoint_{runner.completed_iterations:06d}.pt"
    if not final_checkpoint.is_file():
        runner.save_checkpoint(final_checkpoint)  # nothing trained here (e.g. at the target already)
    policy, architecture, kwargs, _ = policy_from_checkpoint(run, final_checkpoint)
    save_policy(policy, architecture, kwargs, run.path / POLICY_FILE)
    print(
        f"done: {runner.completed_iterations} iterations, {runner.logger.tot_timesteps} env steps, "
        f"{elapsed:.0f} s; wrote {run.path / POLICY_FILE}"
    )
    return 0


def continue_curricula(env, curriculum: dict) -> None:
    """Starts a later stage at the teacher's terrain and force curriculum ("the same curricula"), when the
    teacher's per-world terrain levels fit this env (same number of worlds); else the curricula restart."""
    if int(curriculum["terrain_levels"].shape[0]) != env.num_envs:
        print(
            f"note: the teacher ran {curriculum['terrain_levels'].shape[0]} worlds, this stage {env.num_envs}; "
            "its curricula start afresh"
        )
        return
    env.load_curriculum_state(curriculum)
    env.curricula.hold_terrain_levels()
