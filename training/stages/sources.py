"""Where a stage's inputs come from: the teacher of a student run, the student (and teacher critic) of a residual run.

A reference is either a run folder (config.yaml and checkpoint_*.pt, newest checkpoint used), one checkpoint
file of a teacher run (that checkpoint) or a policy:
a shipped name or a policy file. A run folder gives more than a policy file: the teacher's critic and its
curriculum state, which the residual stage starts from.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from paloco_drake.policies import PolicyLoadError, load_policy, read_policy_payload
from paloco_drake.policy.student import StudentPolicy
from paloco_drake.policy.teacher import ENCODERS, TeacherPolicy
from paloco_drake.typed_yaml import ConfigError
from training.stages.run_folder import RunFolder, is_run_checkpoint, open_run, student_policy, teacher_actor


@dataclass
class TeacherSource:
    policy: TeacherPolicy
    """The deterministic teacher (encoder and pi^T)."""
    actor_kwargs: dict[str, Any]
    """TeacherActorModel keyword arguments that rebuild it (variant, hidden_dims, activation, encoder_sizes)."""
    reference: str
    """What it was loaded from (a resolved run folder, a name or a file), recorded in the student run."""
    run_dir: Path | None = None
    checkpoint: dict[str, Any] | None = None
    """The teacher run's checkpoint (critic, curricula), when loaded from a run folder or a checkpoint file."""


@dataclass
class StudentSource:
    policy: StudentPolicy
    reference: str
    run_dir: Path | None = None
    teacher_reference: str | None = None
    """The teacher its run was distilled from, if known (a run folder gives the residual its critic)."""


def teacher_run_reference(reference: str | Path) -> tuple[RunFolder, Path | None] | None:
    """(teacher run, checkpoint file) when reference is a teacher run folder (checkpoint None: the newest) or
    one of its checkpoint files (``RUN/checkpoint_<iteration>.pt``); None when it is neither (a policy)."""
    path = Path(reference)
    if path.is_dir():
        return open_run(path, "teacher"), None
    if is_run_checkpoint(path):
        return open_run(path.parent, "teacher"), path
    return None


def teacher_actor_kwargs(policy_kwargs: dict[str, Any]) -> dict[str, Any]:
    """TeacherActorModel keyword arguments from TeacherPolicy keyword arguments (a policy file's kwargs)."""
    return {
        "variant": policy_kwargs["variant"],
        "hidden_dims": list(policy_kwargs.get("actor_hidden", (512, 256, 128))),
        "activation": policy_kwargs.get("activation", "elu"),
        "encoder_sizes": dict(policy_kwargs.get("encoder_sizes") or {}),
    }


def resolve_teacher(reference: str) -> TeacherSource:
    """The teacher of a student run, from a teacher run folder or a teacher policy (name or file)."""
    if not reference:
        raise ConfigError("no teacher given: pass --teacher RUN_DIR_OR_POLICY (or set student.teacher_policy)")
    run = teacher_run_reference(reference)
    if run is not None:
        teacher_run, checkpoint = run
        _, payload = teacher_run.checkpoint(checkpoint)
        teacher_run.print_notes()
        actor = teacher_actor(teacher_run, payload)
        return TeacherSource(
            policy=actor.to_teacher_policy(teacher_run.config.env.action_clip),
            actor_kwargs=teacher_actor_kwargs(actor.teacher_policy_kwargs()),
            reference=str(Path(reference).resolve()),
            run_dir=teacher_run.path.resolve(),
            checkpoint=payload,
        )
    policy = load_policy(reference)
    if not isinstance(policy, TeacherPolicy):
        raise PolicyLoadError(f"{reference!r} is a {type(policy).__name__}, not a teacher policy")
    kwargs = read_policy_payload(reference)["kwargs"]
    return TeacherSource(policy=policy, actor_kwargs=teacher_actor_kwargs(kwargs), reference=reference)


def teacher_critic(
    teacher_run: RunFolder, checkpoint: Path | None = None
) -> tuple[dict[str, torch.Tensor], tuple[int, ...], bool, dict | None]:
    """(critic weights, critic hidden layers, exclude_force, env curriculum state) of a teacher run's
    checkpoint (default: the newest readable)."""
    _, payload = teacher_run.checkpoint(checkpoint)
    teacher_run.print_notes()
    return (
        payload["algorithm"]["critic_state_dict"],
        tuple(teacher_run.config.teacher.networks.critic_hidden),
        not ENCODERS[teacher_run.config.variant].reads_force,
        payload.get("env_curriculum"),
    )


def resolve_student(reference: str) -> StudentSource:
    """The student of a residual run, from a student run folder or a student policy (name or file)."""
    if not reference:
        raise ConfigError("no student given: pass --student RUN_DIR_OR_POLICY (or set residual.student_policy)")
    path = Path(reference)
    if path.is_dir():
        student_run = open_run(path, "student", "--student")
        _, payload = student_run.checkpoint()
        student_run.print_notes()
        return StudentSource(
            policy=student_policy(student_run, payload),
            reference=str(path.resolve()),
            run_dir=path.resolve(),
            teacher_reference=student_run.config.teacher,
        )
    policy = load_policy(reference)
    if type(policy) is not StudentPolicy:
        raise PolicyLoadError(f"{reference!r} is a {type(policy).__name__}, not a student policy")
    return StudentSource(policy=policy, reference=reference)
