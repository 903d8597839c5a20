"""The student stage: latent distillation of a teacher into E^H(H_t) and pi^S (``python -m training.train student``).

The student rolls out; E^H and pi^S (warm-started from pi^T) imitate the teacher's latent and action on its
trajectories (training.algorithms.distillation). The teacher comes from a teacher run folder (newest
checkpoint), one checkpoint file of a teacher run (that checkpoint's weights and curricula) or a teacher policy.
"""

from __future__ import annotations

from paloco_drake import privileged
from paloco_drake.typed_yaml import ConfigError
from training.stages.config import rsl_rl_student_config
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
from training.stages.run_folder import StudentRunConfig
from training.stages.runner import TrainingRunner
from training.stages.sources import TeacherSource, resolve_teacher

STUDENT_OBSERVATION_GROUPS = ("policy", "history", "force", "terrain", "state")
"""The teacher reads the privileged groups, the student H_t; no critic in distillation."""


def new_student_config(
    options: StageOptions, teacher_reference: str | None, variant: str | None
) -> tuple[StudentRunConfig, TeacherSource]:
    env_config, stage = new_stage_configs("student", options)
    teacher = resolve_teacher(teacher_reference or stage.teacher_policy)
    teacher_variant = teacher.actor_kwargs["variant"]
    if variant is not None and variant != teacher_variant:
        raise ConfigError(f"--variant {variant} but the teacher {teacher.reference!r} is {teacher_variant!r}")
    env_config = with_observed_actuators(
        env_config,
        teacher.policy.state_size == privileged.STATE_WITH_ACTUATORS_SIZE,
        f"the teacher reads a state group of {teacher.policy.state_size} values",
    )
    student_kwargs = {
        "latent_dim": int(teacher.policy.encoder.latent_dim),
        "history_hidden": list(stage.history_hidden),
        "actor_hidden": list(teacher.actor_kwargs["hidden_dims"]),
        "activation": teacher.actor_kwargs["activation"],
    }
    config = StudentRunConfig(
        variant=teacher_variant,
        teacher=teacher.reference,
        teacher_actor_kwargs=teacher.actor_kwargs,
        student_policy_kwargs=student_kwargs,
        env=env_config,
        student=stage,
    )
    return config, teacher


def train_student(options: StageOptions, teacher_reference: str | None = None, variant: str | None = None) -> int:
    teacher = checkpoint = None
    if options.resume is None:
        config, teacher = new_student_config(options, teacher_reference, variant)
        run = new_run_folder("student", config.variant, options, config)
    else:
        if teacher_reference is not None:
            raise ConfigError("--teacher is for a new run; a resumed run keeps its own teacher")
        run, checkpoint = resumed_run("student", options)
        config = run.config

    env = make_stage_env(config.env, options, STUDENT_OBSERVATION_GROUPS)
    latent_dim = int(config.student_policy_kwargs["latent_dim"])
    runner = TrainingRunner(
        env,
        rsl_rl_student_config(config.student, config.teacher_actor_kwargs, latent_dim),
        run.path,
        device=stage_device(options),
    )
    if teacher is not None:
        # A new run: the teacher's weights into the labelling model, pi^T into pi^S (the paper's warm start).
        runner.alg.teacher.encoder.load_state_dict(teacher.policy.encoder.state_dict())
        runner.alg.teacher.mlp.load_state_dict(teacher.policy.actor.state_dict())
        runner.alg.student.warm_start_from(runner.alg.teacher)
        if teacher.checkpoint is not None and "env_curriculum" in teacher.checkpoint:
            continue_curricula(env, teacher.checkpoint["env_curriculum"])
    runner.alg.teacher_loaded = True  # on resume the checkpoint carries the teacher's weights
    return run_stage(run, runner, checkpoint, options, f"student {config.variant}", options.resume is not None)
