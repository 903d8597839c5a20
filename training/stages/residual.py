"""The residual stage: PPO on R(o_t, l_t) over a frozen student (``python -m training.train residual``).

The student comes from a student run folder or a student policy (name or file); the critic (and the curricula,
when the number of worlds matches) from the teacher run or checkpoint that the student run names, or the one
given. Without a teacher run the critic starts untrained.
"""

from __future__ import annotations

from pathlib import Path

from paloco_drake.typed_yaml import ConfigError
from training.stages.config import rsl_rl_residual_config
from training.stages.launch import (
    StageOptions,
    continue_curricula,
    make_stage_env,
    new_run_folder,
    new_stage_configs,
    resumed_run,
    run_stage,
    stage_device,
    with_observed_actuators,
)
from training.stages.run_folder import ResidualRunConfig
from training.stages.runner import TrainingRunner
from training.stages.sources import StudentSource, resolve_student, teacher_critic, teacher_run_reference

RESIDUAL_OBSERVATION_GROUPS = ("history", "critic")


def new_residual_config(
    options: StageOptions, student_reference: str | None, teacher_reference: str | None
) -> tuple[ResidualRunConfig, StudentSource, dict | None, dict | None]:
    """(run config, student, teacher critic weights or None, teacher curricula or None) of a new residual run."""
    env_config, stage = new_stage_configs("residual", options)
    student = resolve_student(student_reference or stage.student_policy)
    reference = teacher_reference if teacher_reference is not None else student.teacher_reference
    teacher_run = teacher_run_reference(reference) if reference else None
    if teacher_reference is not None and teacher_run is None:
        raise ConfigError(f"--teacher {teacher_reference!r} is not a teacher run folder or one of its checkpoint files")
    critic = curriculum = None
    critic_hidden, exclude_force = tuple(stage.critic_hidden), False
    if teacher_run is not None:
        critic, critic_hidden, exclude_force, curriculum = teacher_critic(*teacher_run)
        # The teacher's critic reads the critic group of the teacher's env: with A_t or without.
        env_config = with_observed_actuators(
            env_config,
            teacher_run[0].config.env.domain_randomization.actuators.observed,
            f"the critic is the teacher run {reference!r}'s",
        )
    else:
        print("note: no teacher run to take the critic from; the critic starts untrained")
    config = ResidualRunConfig(
        student=student.reference,
        student_policy_kwargs=student.policy.policy_kwargs(),
        critic_hidden=critic_hidden,
        critic_exclude_force=exclude_force,
        env=env_config,
        residual=stage,
        critic_from=str(Path(reference).resolve()) if teacher_run is not None else None,
    )
    return config, student, critic, curriculum


def train_residual(
    options: StageOptions, student_reference: str | None = None, teacher_reference: str | None = None
) -> int:
    student = critic = curriculum = checkpoint = None
    if options.resume is None:
        config, student, critic, curriculum = new_residual_config(options, student_reference, teacher_reference)
        run = new_run_folder("residual", "residual", options, config)
    else:
        if student_reference is not None or teacher_reference is not None:
            raise ConfigError("--student and --teacher are for a new run; a resumed run keeps its own")
        run, checkpoint = resumed_run("residual", options)
        config = run.config

    env = make_stage_env(config.env, options, RESIDUAL_OBSERVATION_GROUPS)
    train_cfg = rsl_rl_residual_config(
        config.residual, config.student_policy_kwargs, config.critic_hidden, config.critic_exclude_force
    )
    runner = TrainingRunner(env, train_cfg, run.path, device=stage_device(options))
    if student is not None:
        runner.alg.actor.load_student(student.policy)
        if critic is not None:
            runner.alg.critic.load_state_dict(critic)
        if curriculum is not None:
            continue_curricula(env, curriculum)
    return run_stage(run, runner, checkpoint, options, "residual", options.resume is not None)
