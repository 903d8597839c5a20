"""``python -m training.train teacher --variant {paloco,sefa,robust} --preset {paper,cpu,smoke}``.

Each run lives in a folder (default runs/teacher/<variant>_<preset>_<time>) holding config.yaml
(the full config the run was made from), TensorBoard event files, train.log (rsl_rl's per-iteration
report), atomic checkpoints checkpoint_<iteration>.pt and, at the end, policy.pt: the deterministic
teacher as a torch-only paloco_drake policy file. ``--resume RUN`` continues a run from its newest
checkpoint with its own config.yaml (iteration count, optimizer, learning rate and curricula).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import yaml


class _OneLineErrorParser(argparse.ArgumentParser):
    def error(self, message: str) -> None:
        self.exit(2, f"error: {message} (see --help)\n")


def _arguments(argv: list[str] | None) -> argparse.Namespace:
    parser = _OneLineErrorParser(prog="python -m training.train", description="Train a PA-LOCO stage.")
    stages = parser.add_subparsers(dest="stage", required=True, parser_class=_OneLineErrorParser)
    teacher = stages.add_parser("teacher", help="PPO teacher with privileged encoders")
    teacher.add_argument("--variant", choices=("paloco", "sefa", "robust"), default="paloco")
    teacher.add_argument("--preset", default="cpu", help="paper, cpu, smoke, or a YAML file")
    teacher.add_argument("--resume", type=Path, default=None, help="a run folder to continue")
    teacher.add_argument("--iterations", type=int, default=None, help="iterations to run (default: the preset's)")
    teacher.add_argument("--run-dir", type=Path, default=None, help="folder of a new run")
    teacher.add_argument("--seed", type=int, default=None, help="override the env and torch seed")
    teacher.add_argument("--no-progress", action="store_true", help="no progress bar (e.g. in logs)")
    return parser.parse_args(argv)


def _progress_fields(log: dict[str, float]) -> dict[str, str]:
    fields = {}
    for key, label, fmt in (
        ("episode/tracking_lin_vel", "track", "{:.2f}"),
        ("curriculum/terrain_level", "terrain", "{:.2f}"),
        ("curriculum/max_force_xy", "Fmax", "{:.0f}N"),
    ):
        if key in log:
            fields[label] = fmt.format(log[key])
    return fields


def train_teacher(arguments: argparse.Namespace) -> int:
    import torch

    from paloco_drake.policies import save_policy
    from training.checkpoints import CheckpointError, latest_checkpoint
    from training.config import ConfigError, config_from_dict
    from training.env import Go1MujocoEnv
    from training.runner import TrainingRunner
    from training.stage_config import (
        TeacherRunConfig,
        TeacherStageConfig,
        load_teacher_run_config,
        rsl_rl_teacher_config,
    )

    if arguments.iterations is not None and arguments.iterations < 1:
        raise ConfigError(f"--iterations must be at least 1, got {arguments.iterations}")
    if arguments.resume is not None:
        run_dir = arguments.resume
        config_file = run_dir / "config.yaml"
        if not config_file.is_file():
            raise ConfigError(f"--resume {str(run_dir)!r}: no config.yaml there; give the folder of a teacher run")
        saved = yaml.safe_load(config_file.read_text())
        variant = saved["variant"]
        from training.config import EnvConfig

        config = TeacherRunConfig(
            env=config_from_dict(EnvConfig, saved["env"], "env"),
            teacher=config_from_dict(TeacherStageConfig, saved["teacher"], "teacher"),
        )
        checkpoint = latest_checkpoint(run_dir)
        if checkpoint is None:
            raise CheckpointError(f"--resume {str(run_dir)!r}: no checkpoint_*.pt in it yet")
    else:
        variant = arguments.variant
        config = load_teacher_run_config(arguments.preset)
        if arguments.seed is not None:
            from dataclasses import replace

            config = TeacherRunConfig(env=replace(config.env, seed=arguments.seed), teacher=config.teacher)
        preset_name = Path(arguments.preset).stem
        run_dir = (
            arguments.run_dir or Path("runs") / "teacher" / f"{variant}_{preset_name}_{time.strftime('%Y%m%d_%H%M%S')}"
        )
        if latest_checkpoint(run_dir) is not None:
            raise ConfigError(f"{str(run_dir)!r} already holds a run; use --resume {run_dir} to continue it")
        run_dir.mkdir(parents=True, exist_ok=True)
        (run_dir / "config.yaml").write_text(
            yaml.safe_dump({"stage": "teacher", "variant": variant, **config.to_dict()}, sort_keys=False)
        )
        checkpoint = None

    torch.manual_seed(config.env.seed)
    env = Go1MujocoEnv(config.env, observation_groups=("policy", "force", "terrain", "state", "critic"))
    runner = TrainingRunner(env, rsl_rl_teacher_config(variant, config.teacher), run_dir)
    if checkpoint is not None:
        runner.load_checkpoint(checkpoint)
        print(f"resuming {run_dir} from {checkpoint.name} (iteration {runner.completed_iterations})")
    remaining = config.teacher.iterations - runner.completed_iterations
    iterations = arguments.iterations if arguments.iterations is not None else max(remaining, 0)
    print(f"teacher {variant}: {config.env.num_envs} worlds, {iterations} iterations, run folder {run_dir}")
    started = time.time()
    try:
        runner.learn(
            iterations,
            init_at_random_ep_len=True,
            checkpoint_interval=config.teacher.checkpoint_interval,
            progress_fields=_progress_fields,
            show_progress=not arguments.no_progress,
        )
    except KeyboardInterrupt:
        print(f"interrupted; the last checkpoint in {run_dir} holds iteration {runner.completed_iterations}")
        return 130
    actor = runner.alg.get_policy()
    save_policy(actor.to_teacher_policy(), "teacher", actor.teacher_policy_kwargs(), run_dir / "policy.pt")
    print(
        f"done: {runner.completed_iterations} iterations, {runner.logger.tot_timesteps} env steps, "
        f"{time.time() - started:.0f} s; wrote {run_dir / 'policy.pt'}"
    )
    return 0


def main(argv: list[str] | None = None) -> int:
    arguments = _arguments(argv)
    from training.checkpoints import CheckpointError
    from training.config import ConfigError

    try:
        if arguments.stage == "teacher":
            return train_teacher(arguments)
    except (ConfigError, CheckpointError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    return 2


if __name__ == "__main__":
    sys.exit(main())
