"""Train a PA-LOCO stage:

``python -m training.train teacher --variant {paloco,sefa,robust} --preset {paper,cpu,smoke}``
``python -m training.train student --variant {paloco,sefa,robust} --teacher TEACHER_RUN_OR_POLICY --preset ...``
    latent distillation: E^H(H_t) and pi^S (warm-started from pi^T) imitate the teacher's latent and action on
    trajectories that the student rolls out (training.distillation).
``python -m training.train residual --student STUDENT_RUN_OR_POLICY [--teacher TEACHER_RUN] --preset ...``
    PPO on the residual R(o_t, l_t) over the frozen student, the critic starting from the teacher run's
    (by default the teacher that the student run was distilled from).

Each run lives in a folder (default runs/<stage>/<variant>_<preset>_<time>) holding config.yaml
(the full config the run was made from), TensorBoard event files, train.log (rsl_rl's per-iteration
report), atomic checkpoints checkpoint_<iteration>.pt and, at the end, policy.pt: the deterministic
policy (TeacherPolicy, StudentPolicy or ResidualPolicy) as a torch-only paloco_drake policy file.
``--resume RUN`` continues a run from its newest checkpoint with its own config.yaml (iteration count,
optimizer, learning rate and curricula). ``teacher --init-from SOURCE`` starts a new run under this run's
preset, a fine-tune with changed rewards or curricula, recorded as ``init_from`` in its config.yaml. SOURCE is
a teacher checkpoint file or run folder (its newest checkpoint: the same state as a resume), or a teacher
policy, shipped name or file: then only E and pi^T are taken, the action noise starts at
``--init-noise-std`` and the new critic learns alone for ``--critic-warmup`` iterations (actor frozen) before
PPO moves the actor on its advantages.
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import yaml

from paloco_drake.cli import OneLineErrorParser


def _arguments(argv: list[str] | None) -> argparse.Namespace:
    parser = OneLineErrorParser(prog="python -m training.train", description="Train a PA-LOCO stage.")
    stages = parser.add_subparsers(dest="stage", required=True, parser_class=OneLineErrorParser)
    teacher = stages.add_parser("teacher", help="PPO teacher with privileged encoders")
    teacher.add_argument("--variant", choices=("paloco", "sefa", "robust"), default="paloco")
    teacher.add_argument(
        "--init-from",
        default=None,
        help="start this new run (a fine-tune under this run's preset) from a teacher checkpoint file or run "
        "folder, or from a teacher policy (shipped name or file: encoders and pi^T only)",
    )
    teacher.add_argument(
        "--critic-warmup",
        type=int,
        default=None,
        help="with --init-from a policy: iterations that train only the new critic (default 20)",
    )
    teacher.add_argument(
        "--init-noise-std",
        type=float,
        default=None,
        help="with --init-from a policy: initial action noise std (default 0.3; the preset's is for a new actor)",
    )
    student = stages.add_parser("student", help="distil a teacher into the proprioceptive-history student")
    student.add_argument(
        "--variant", choices=("paloco", "sefa", "robust"), default=None, help="must match the teacher's (checked)"
    )
    student.add_argument(
        "--teacher",
        default=None,
        help="a teacher run folder (newest checkpoint), one of its checkpoint files, a shipped name or a policy file",
    )
    residual = stages.add_parser("residual", help="PPO on the residual over a frozen student")
    residual.add_argument("--student", default=None, help="a student run folder, shipped policy name or policy file")
    residual.add_argument(
        "--teacher",
        type=Path,
        default=None,
        help="teacher run folder or checkpoint file whose critic starts the stage (default: the student's teacher)",
    )
    for stage in (teacher, student, residual):
        stage.add_argument("--preset", default="cpu", help="paper, cpu, smoke, or a YAML file")
        stage.add_argument("--resume", type=Path, default=None, help="a run folder to continue")
        stage.add_argument("--iterations", type=int, default=None, help="iterations to run (default: the preset's)")
        stage.add_argument("--run-dir", type=Path, default=None, help="folder of a new run")
        stage.add_argument("--seed", type=int, default=None, help="override the env and torch seed")
        stage.add_argument("--no-progress", action="store_true", help="no progress bar (e.g. in logs)")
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


DEFAULT_CRITIC_WARMUP_ITERATIONS = 20
DEFAULT_FINETUNE_NOISE_STD = 0.3


def _initial_teacher_state(reference: str, variant: str) -> tuple[Path | None, object | None]:
    """(checkpoint file, None) or (None, TeacherPolicy) that a teacher --init-from run starts from.

    A checkpoint file or a run folder (its newest checkpoint) carries the whole training state; anything else
    is resolved as a teacher policy (shipped name or policy file). The variant is checked either way.
    """
    from training.checkpoints import CheckpointError, latest_checkpoint, load_checkpoint
    from training.config import ConfigError
    from training.stage_sources import resolve_teacher

    path = Path(reference)
    if path.is_dir():
        checkpoint = latest_checkpoint(path)
        if checkpoint is None:
            raise ConfigError(f"--init-from {reference!r}: a folder without checkpoint_*.pt; give a teacher run")
        path = checkpoint
    if path.is_file():
        try:
            load_checkpoint(path)
        except CheckpointError:
            path = None  # not a checkpoint: a policy file, resolved below
    if path is not None and path.is_file():
        config_file = path.parent / "config.yaml"
        if config_file.is_file():
            saved = yaml.safe_load(config_file.read_text())
            if saved.get("stage") != "teacher" or saved.get("variant") != variant:
                raise ConfigError(
                    f"--init-from {reference!r} is from a {saved.get('stage')} {saved.get('variant')} run, "
                    f"not a teacher {variant} run"
                )
        return path, None
    source = resolve_teacher(reference)
    if source.actor_kwargs["variant"] != variant:
        raise ConfigError(f"--init-from {reference!r} is a {source.actor_kwargs['variant']} teacher, not {variant}")
    return None, source.policy


def train_teacher(arguments: argparse.Namespace) -> int:
    from dataclasses import replace

    import torch

    from paloco_drake.policies import save_policy
    from training.config import ConfigError, EnvConfig, config_from_dict
    from training.env import Go1MujocoEnv
    from training.runner import TrainingRunner
    from training.stage_config import (
        TeacherRunConfig,
        TeacherStageConfig,
        load_teacher_run_config,
        rsl_rl_teacher_config,
    )

    document = None
    initial_checkpoint = initial_policy = None
    if arguments.resume is None:
        config = load_teacher_run_config(arguments.preset)
        if arguments.seed is not None:
            config = TeacherRunConfig(env=replace(config.env, seed=arguments.seed), teacher=config.teacher)
        init_record: dict = {}
        if arguments.init_from is not None:
            initial_checkpoint, initial_policy = _initial_teacher_state(arguments.init_from, arguments.variant)
            init_record["init_from"] = str(initial_checkpoint.resolve()) if initial_checkpoint else arguments.init_from
        if initial_policy is not None:
            noise_std = arguments.init_noise_std
            noise_std = DEFAULT_FINETUNE_NOISE_STD if noise_std is None else noise_std
            warmup = DEFAULT_CRITIC_WARMUP_ITERATIONS if arguments.critic_warmup is None else arguments.critic_warmup
            if noise_std <= 0.0 or warmup < 0:
                raise ConfigError("--init-noise-std must be positive and --critic-warmup at least 0")
            teacher_stage = replace(config.teacher, ppo=replace(config.teacher.ppo, init_noise_std=noise_std))
            config = TeacherRunConfig(env=config.env, teacher=teacher_stage)
            init_record["critic_warmup_iterations"] = warmup
        elif arguments.critic_warmup is not None or arguments.init_noise_std is not None:
            raise ConfigError("--critic-warmup and --init-noise-std apply to --init-from a teacher policy only")
        document = {"variant": arguments.variant, **init_record, **config.to_dict()}
    elif arguments.init_from is not None:
        raise ConfigError("--init-from starts a new run; a resumed run continues from its own checkpoint")
    run_dir, saved, checkpoint = _open_run("teacher", arguments.variant, arguments, document)
    if checkpoint is None and initial_checkpoint is not None:
        checkpoint = initial_checkpoint
    from_policy = "critic_warmup_iterations" in saved
    if arguments.resume is not None and from_policy and checkpoint is not None and checkpoint.parent != run_dir:
        # A fine-tune from a policy that stopped before its first checkpoint starts again from the policy.
        checkpoint = None
        initial_policy = _initial_teacher_state(saved["init_from"], saved["variant"])[1]
    variant = saved["variant"]
    config = TeacherRunConfig(
        env=config_from_dict(EnvConfig, saved["env"], "env"),
        teacher=config_from_dict(TeacherStageConfig, saved["teacher"], "teacher"),
    )

    torch.manual_seed(config.env.seed)
    env = Go1MujocoEnv(config.env, observation_groups=("policy", "force", "terrain", "state", "critic"))
    runner = TrainingRunner(env, rsl_rl_teacher_config(variant, config.teacher), run_dir)
    runner.actor_frozen_iterations = int(saved.get("critic_warmup_iterations", 0))
    if initial_policy is not None:
        try:
            runner.alg.actor.encoder.load_state_dict(initial_policy.encoder.state_dict())
            runner.alg.actor.mlp.load_state_dict(initial_policy.actor.state_dict())
        except RuntimeError as error:
            raise ConfigError(
                f"--init-from {saved['init_from']!r} does not fit this preset's teacher networks ({error}); "
                "use the preset it was trained with"
            ) from None
    status, elapsed = _run_stage(
        runner, env, checkpoint, config.teacher.iterations, arguments, run_dir, f"teacher {variant}"
    )
    if status != 0:
        return status
    actor = runner.alg.get_policy()
    save_policy(actor.to_teacher_policy(), "teacher", actor.teacher_policy_kwargs(), run_dir / "policy.pt")
    _report_done(runner, elapsed, run_dir)
    return 0


def _report_done(runner, elapsed: float, run_dir: Path) -> None:
    print(
        f"done: {runner.completed_iterations} iterations, {runner.logger.tot_timesteps} env steps, "
        f"{elapsed:.0f} s; wrote {run_dir / 'policy.pt'}"
    )


def _open_run(stage: str, label: str, arguments: argparse.Namespace, document: dict | None):
    """(run folder, saved config document, checkpoint to resume from or None) of a new or resumed run.

    document: the config.yaml of a new run (None when resuming, which reads the run's own).
    """
    from training.checkpoints import CheckpointError, latest_checkpoint
    from training.config import ConfigError

    if arguments.iterations is not None and arguments.iterations < 1:
        raise ConfigError(f"--iterations must be at least 1, got {arguments.iterations}")
    if arguments.resume is not None:
        run_dir = arguments.resume
        config_file = run_dir / "config.yaml"
        if not config_file.is_file():
            raise ConfigError(f"--resume {str(run_dir)!r}: no config.yaml there; give the folder of a {stage} run")
        saved = yaml.safe_load(config_file.read_text())
        if saved.get("stage") != stage:
            raise ConfigError(f"--resume {str(run_dir)!r} is a {saved.get('stage')!r} run, not a {stage} run")
        checkpoint = latest_checkpoint(run_dir)
        if checkpoint is None and saved.get("init_from"):
            checkpoint = Path(saved["init_from"])  # a fine-tune stopped before its first checkpoint
        if checkpoint is None:
            raise CheckpointError(f"--resume {str(run_dir)!r}: no checkpoint_*.pt in it yet")
        return run_dir, saved, checkpoint
    preset_name = Path(arguments.preset).stem
    run_dir = arguments.run_dir or Path("runs") / stage / f"{label}_{preset_name}_{time.strftime('%Y%m%d_%H%M%S')}"
    if latest_checkpoint(run_dir) is not None:
        raise ConfigError(f"{str(run_dir)!r} already holds a run; use --resume {run_dir} to continue it")
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "config.yaml").write_text(yaml.safe_dump({"stage": stage, **document}, sort_keys=False))
    return run_dir, document, None


def _stage_configs(stage: str, arguments: argparse.Namespace):
    """(env config, stage config) of a new run: the preset's, with --seed applied."""
    from dataclasses import replace

    from training.stage_config import load_stage_config

    env_config, stage_config = load_stage_config(stage, arguments.preset)
    if arguments.seed is not None:
        env_config = replace(env_config, seed=arguments.seed)
    return env_config, stage_config


@contextlib.contextmanager
def _stop_signals_raise_keyboard_interrupt() -> Iterator[None]:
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


def _run_stage(
    runner, env, checkpoint, total_iterations: int, arguments: argparse.Namespace, run_dir: Path, name: str
) -> tuple[int, float]:
    """Resume if asked, then the loop; (130 when interrupted else 0, wall-clock seconds)."""
    if checkpoint is not None:
        runner.load_checkpoint(checkpoint)
        source = checkpoint.name if checkpoint.parent == run_dir else str(checkpoint)
        print(f"continuing {run_dir} from {source} (iteration {runner.completed_iterations})")
    remaining = total_iterations - runner.completed_iterations
    iterations = arguments.iterations if arguments.iterations is not None else max(remaining, 0)
    print(f"{name}: {env.num_envs} worlds, {iterations} iterations, run folder {run_dir}")
    started = time.time()
    try:
        with _stop_signals_raise_keyboard_interrupt():
            runner.learn(
                iterations,
                init_at_random_ep_len=True,
                checkpoint_interval=runner.cfg["save_interval"],
                progress_fields=_progress_fields,
                show_progress=not arguments.no_progress,
            )
    except KeyboardInterrupt:
        print(f"interrupted; the last checkpoint in {run_dir} holds iteration {runner.completed_iterations}")
        return 130, time.time() - started
    return 0, time.time() - started


def train_student(arguments: argparse.Namespace) -> int:
    import torch

    from paloco_drake.policies import save_policy
    from training.config import ConfigError, EnvConfig, config_from_dict, config_to_dict
    from training.env import Go1MujocoEnv
    from training.runner import TrainingRunner
    from training.stage_config import StudentStageConfig, rsl_rl_student_config
    from training.stage_sources import resolve_teacher

    teacher = None
    if arguments.resume is None:
        env_config, stage = _stage_configs("student", arguments)
        teacher = resolve_teacher(arguments.teacher or stage.teacher_policy)
        variant = teacher.actor_kwargs["variant"]
        if arguments.variant is not None and arguments.variant != variant:
            raise ConfigError(f"--variant {arguments.variant} but the teacher {teacher.reference!r} is {variant!r}")
        latent_dim = int(teacher.policy.encoder.latent_dim)
        student_kwargs = {
            "latent_dim": latent_dim,
            "history_hidden": list(stage.history_hidden),
            "actor_hidden": list(teacher.actor_kwargs["hidden_dims"]),
            "activation": teacher.actor_kwargs["activation"],
        }
        document = {
            "variant": variant,
            "teacher": teacher.reference,
            "teacher_actor_kwargs": teacher.actor_kwargs,
            "student_policy_kwargs": student_kwargs,
            "env": config_to_dict(env_config),
            "student": config_to_dict(stage),
        }
    else:
        document = None
    run_dir, saved, checkpoint = _open_run("student", document["variant"] if document else "", arguments, document)
    if checkpoint is not None:
        env_config = config_from_dict(EnvConfig, saved["env"], "env")
        stage = config_from_dict(StudentStageConfig, saved["student"], "student")
    latent_dim = int(saved["student_policy_kwargs"]["latent_dim"])

    torch.manual_seed(env_config.seed)
    # The teacher reads the privileged groups, the student H_t; no critic in distillation.
    env = Go1MujocoEnv(env_config, observation_groups=("policy", "history", "force", "terrain", "state"))
    train_cfg = rsl_rl_student_config(stage, saved["teacher_actor_kwargs"], latent_dim)
    runner = TrainingRunner(env, train_cfg, run_dir)
    if teacher is not None:
        # A new run: the teacher's weights into the labelling model, pi^T into pi^S (the paper's warm start).
        runner.alg.teacher.encoder.load_state_dict(teacher.policy.encoder.state_dict())
        runner.alg.teacher.mlp.load_state_dict(teacher.policy.actor.state_dict())
        runner.alg.student.warm_start_from(runner.alg.teacher)
        if teacher.checkpoint is not None and "env_curriculum" in teacher.checkpoint:
            _continue_curricula(env, teacher.checkpoint["env_curriculum"])
    runner.alg.teacher_loaded = True  # on resume the checkpoint carries the teacher's weights
    status, elapsed = _run_stage(
        runner, env, checkpoint, stage.iterations, arguments, run_dir, f"student {saved['variant']}"
    )
    if status != 0:
        return status
    student = runner.alg.get_policy().to_student_policy()
    save_policy(student, "student", student.policy_kwargs(), run_dir / "policy.pt")
    _report_done(runner, elapsed, run_dir)
    return 0


def _continue_curricula(env, curriculum: dict) -> None:
    """Starts a later stage at the teacher's terrain and force curriculum ("the same curricula"), when the
    teacher's per-world terrain levels fit this env (same number of worlds); else the curricula restart."""
    if int(curriculum["terrain_levels"].shape[0]) != env.num_envs:
        print(
            f"note: the teacher ran {curriculum['terrain_levels'].shape[0]} worlds, this stage {env.num_envs}; "
            "its curricula start afresh"
        )
        return
    env.load_curriculum_state(curriculum)


def train_residual(arguments: argparse.Namespace) -> int:
    import torch

    from paloco_drake.policies import save_policy
    from training.config import ConfigError, EnvConfig, config_from_dict, config_to_dict
    from training.env import Go1MujocoEnv
    from training.runner import TrainingRunner
    from training.stage_config import ResidualStageConfig, rsl_rl_residual_config
    from training.stage_sources import resolve_student, teacher_critic, teacher_run_reference

    student = critic = curriculum = None
    if arguments.resume is None:
        env_config, stage = _stage_configs("residual", arguments)
        student = resolve_student(arguments.student or stage.student_policy)
        teacher_reference = arguments.teacher if arguments.teacher is not None else student.teacher_reference
        teacher_run = teacher_run_reference(teacher_reference) if teacher_reference else None
        if arguments.teacher is not None and teacher_run is None:
            raise ConfigError(
                f"--teacher {str(arguments.teacher)!r} is not a teacher run folder or one of its checkpoint files"
            )
        critic_hidden, exclude_force = tuple(stage.critic_hidden), False
        if teacher_run is not None:
            critic, critic_hidden, exclude_force, curriculum = teacher_critic(*teacher_run)
        else:
            print("note: no teacher run to take the critic from; the critic starts untrained")
        document = {
            "student": student.reference,
            "critic_from": str(Path(teacher_reference).resolve()) if teacher_run is not None else None,
            "student_policy_kwargs": student.policy.policy_kwargs(),
            "critic_hidden": list(critic_hidden),
            "critic_exclude_force": exclude_force,
            "env": config_to_dict(env_config),
            "residual": config_to_dict(stage),
        }
    else:
        document = None
    run_dir, saved, checkpoint = _open_run("residual", "residual", arguments, document)
    if checkpoint is not None:
        env_config = config_from_dict(EnvConfig, saved["env"], "env")
        stage = config_from_dict(ResidualStageConfig, saved["residual"], "residual")

    torch.manual_seed(env_config.seed)
    env = Go1MujocoEnv(env_config, observation_groups=("history", "critic"))
    train_cfg = rsl_rl_residual_config(
        stage, saved["student_policy_kwargs"], saved["critic_hidden"], saved["critic_exclude_force"]
    )
    runner = TrainingRunner(env, train_cfg, run_dir)
    if student is not None:
        runner.alg.actor.load_student(student.policy)
        if critic is not None:
            runner.alg.critic.load_state_dict(critic)
        if curriculum is not None:
            _continue_curricula(env, curriculum)
    status, elapsed = _run_stage(runner, env, checkpoint, stage.iterations, arguments, run_dir, "residual")
    if status != 0:
        return status
    policy = runner.alg.get_policy().to_residual_policy()
    save_policy(policy, "residual", policy.policy_kwargs(), run_dir / "policy.pt")
    _report_done(runner, elapsed, run_dir)
    return 0


def main(argv: list[str] | None = None) -> int:
    arguments = _arguments(argv)
    from paloco_drake.policies import PolicyLoadError
    from training.checkpoints import CheckpointError
    from training.config import ConfigError

    try:
        if arguments.stage == "teacher":
            return train_teacher(arguments)
        if arguments.stage == "student":
            return train_student(arguments)
        if arguments.stage == "residual":
            return train_residual(arguments)
    except (ConfigError, CheckpointError, PolicyLoadError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    return 2


if __name__ == "__main__":
    sys.exit(main())
