"""The teacher stage: PPO on a teacher variant with privileged encoders (``python -m training.train teacher``).

``init_from`` starts a new run, a fine-tune under this run's preset, recorded in its config.yaml. It is a teacher
checkpoint file or run folder (its newest checkpoint: the same state as a resume), or a teacher policy, shipped
name or file: then only E and pi^T are taken, the action noise starts at ``init_noise_std`` and the new critic
learns alone for ``critic_warmup`` iterations (actor frozen) before PPO moves the actor on its advantages.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from paloco_drake.policy.teacher import TeacherPolicy
from paloco_drake.typed_yaml import ConfigError
from training.modules.teacher import with_state_input
from training.stages.checkpoints import CheckpointError, load_checkpoint
from training.stages.config import rsl_rl_teacher_config
from training.stages.launch import (
    StageOptions,
    make_stage_env,
    new_run_folder,
    new_stage_configs,
    resumed_run,
    run_stage,
    stage_device,
)
from training.stages.run_folder import TeacherRunConfig, is_run_checkpoint, open_run
from training.stages.runner import TrainingRunner
from training.stages.sources import resolve_teacher

DEFAULT_CRITIC_WARMUP_ITERATIONS = 20
DEFAULT_FINETUNE_NOISE_STD = 0.3
TEACHER_OBSERVATION_GROUPS = ("policy", "force", "terrain", "state", "critic")


def initial_teacher_state(reference: str, variant: str) -> tuple[Path | None, TeacherPolicy | None]:
    """(checkpoint file, None) or (None, TeacherPolicy) that a ``teacher --init-from`` run starts from.

    A teacher run folder (its newest readable checkpoint) or a checkpoint file carries the whole training state;
    anything else is resolved as a teacher policy (shipped name or policy file). The variant is checked.
    """
    path = Path(reference)
    run = None
    if path.is_dir():
        run = open_run(path, "teacher", "--init-from")
        path, _ = run.checkpoint()
        run.print_notes()
    elif is_run_checkpoint(path):
        run = open_run(path.parent, "teacher", "--init-from")
    elif path.is_file():
        try:
            load_checkpoint(path)
        except CheckpointError:
            path = None  # not a checkpoint: a policy file, resolved below
    else:
        path = None
    if run is not None and run.config.variant != variant:
        raise ConfigError(
            f"--init-from {reference!r} is from a teacher {run.config.variant} run, not a teacher {variant} run"
        )
    if path is not None:
        return path, None
    source = resolve_teacher(reference)
    if source.actor_kwargs["variant"] != variant:
        raise ConfigError(f"--init-from {reference!r} is a {source.actor_kwargs['variant']} teacher, not {variant}")
    return None, source.policy


def new_teacher_config(
    variant: str, options: StageOptions, init_from: str | None, critic_warmup: int | None, init_noise_std: float | None
) -> tuple[TeacherRunConfig, Path | None, TeacherPolicy | None]:
    """(run config, checkpoint to start from, teacher policy to start from) of a new teacher run."""
    env_config, stage = new_stage_configs("teacher", options)
    checkpoint = policy = None
    if init_from is not None:
        checkpoint, policy = initial_teacher_state(init_from, variant)
    if policy is None and (critic_warmup is not None or init_noise_std is not None):
        raise ConfigError("--critic-warmup and --init-noise-std apply to --init-from a teacher policy only")
    warmup = None
    if policy is not None:
        noise_std = DEFAULT_FINETUNE_NOISE_STD if init_noise_std is None else init_noise_std
        warmup = DEFAULT_CRITIC_WARMUP_ITERATIONS if critic_warmup is None else critic_warmup
        if not noise_std > 0.0 or warmup < 0:
            raise ConfigError("--init-noise-std must be positive and --critic-warmup at least 0")
        stage = replace(stage, ppo=replace(stage.ppo, init_noise_std=noise_std))
    config = TeacherRunConfig(
        variant=variant,
        env=env_config,
        teacher=stage,
        init_from=(str(checkpoint.resolve()) if checkpoint is not None else init_from),
        critic_warmup_iterations=warmup,
    )
    return config, checkpoint, policy


def train_teacher(
    options: StageOptions,
    variant: str = "paloco",
    init_from: str | None = None,
    critic_warmup: int | None = None,
    init_noise_std: float | None = None,
) -> int:
    if options.resume is None:
        config, checkpoint, initial_policy = new_teacher_config(
            variant, options, init_from, critic_warmup, init_noise_std
        )
        run = new_run_folder("teacher", variant, options, config)
    else:
        if init_from is not None or critic_warmup is not None or init_noise_std is not None:
            raise ConfigError("--init-from starts a new run; a resumed run continues from its own checkpoint")
        run, checkpoint = resumed_run("teacher", options)
        config, initial_policy = run.config, None
        if checkpoint is None:
            # A fine-tune stopped before its first checkpoint starts again from what it started from.
            checkpoint, initial_policy = initial_teacher_state(config.init_from, config.variant)

    env = make_stage_env(config.env, options, TEACHER_OBSERVATION_GROUPS)
    runner = TrainingRunner(
        env, rsl_rl_teacher_config(config.variant, config.teacher), run.path, device=stage_device(options)
    )
    runner.actor_frozen_iterations = int(config.critic_warmup_iterations or 0)
    if initial_policy is not None:
        try:
            actor = runner.alg.actor
            # A teacher of S_t alone fine-tuned under a preset that observes A_t starts with zero weights on A_t.
            encoder_state = with_state_input(
                initial_policy.encoder.state_dict(), config.variant, actor.encoder_sizes.state_input
            )
            actor.encoder.load_state_dict(encoder_state)
            actor.mlp.load_state_dict(initial_policy.actor.state_dict())
        except (RuntimeError, ValueError) as error:
            raise ConfigError(
                f"--init-from {config.init_from!r} does not fit this preset's teacher networks ({error}); "
                "use the preset it was trained with"
            ) from None
    return run_stage(run, runner, checkpoint, options, f"teacher {config.variant}", options.resume is not None)
