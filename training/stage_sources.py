"""Where a stage's inputs come from: the teacher of a student run, the student (and teacher critic) of a residual run.

A reference is either a run folder (config.yaml and checkpoint_*.pt, newest checkpoint used), one checkpoint
file of a teacher run (that checkpoint) or a policy:
a shipped name or a policy file. A run folder gives more than a policy file: the teacher's critic and its
curriculum state, which the residual stage starts from.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import torch
import yaml

from paloco_drake.policies import SHIPPED_POLICIES, PolicyLoadError, load_policy
from paloco_drake.policy.student import ResidualPolicy, StudentPolicy
from paloco_drake.policy.teacher import TeacherPolicy
from training.checkpoints import CheckpointError, latest_checkpoint, load_checkpoint
from training.config import ConfigError, config_from_dict
from training.stage_config import ResidualStageConfig, TeacherStageConfig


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


def _run_config(run_dir: Path, stage: str) -> dict[str, Any]:
    config_file = run_dir / "config.yaml"
    if not config_file.is_file():
        raise ConfigError(f"{str(run_dir)!r} has no config.yaml; give the folder of a training run or a policy")
    saved = yaml.safe_load(config_file.read_text())
    if saved.get("stage") != stage:
        raise ConfigError(f"{str(run_dir)!r} is a {saved.get('stage')!r} run, not a {stage} run")
    return saved


def teacher_run_reference(reference: str | Path) -> tuple[Path, Path | None] | None:
    """(run folder, checkpoint file) when reference is a teacher run folder (checkpoint None: the newest) or
    one of its checkpoint files (``RUN/checkpoint_<iteration>.pt``); None when it is neither (a policy)."""
    path = Path(reference)
    if path.is_dir():
        return path, None
    stem = path.stem
    if path.is_file() and stem.startswith("checkpoint_") and stem.removeprefix("checkpoint_").isdigit():
        if (path.parent / "config.yaml").is_file():
            return path.parent, path
    return None


def _policy_file_payload(name_or_path: str) -> dict[str, Any]:
    """The raw dict of a policy file (kwargs beside the weights), for a shipped name or a path."""
    if name_or_path in SHIPPED_POLICIES and SHIPPED_POLICIES[name_or_path] is not None:
        path = Path(str(resources.files("paloco_drake.policies").joinpath(SHIPPED_POLICIES[name_or_path])))
    else:
        path = Path(name_or_path)
    return torch.load(path, map_location="cpu", weights_only=True)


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
    from training.export import teacher_actor_from_checkpoint

    if not reference:
        raise ConfigError("no teacher given: pass --teacher RUN_DIR_OR_POLICY (or set student.teacher_policy)")
    run = teacher_run_reference(reference)
    if run is not None:
        run_dir, checkpoint = run
        actor, payload = teacher_actor_from_checkpoint(run_dir, checkpoint)
        return TeacherSource(
            policy=actor.to_teacher_policy(),
            actor_kwargs=teacher_actor_kwargs(actor.teacher_policy_kwargs()),
            reference=str(Path(reference).resolve()),
            run_dir=run_dir.resolve(),
            checkpoint=payload,
        )
    policy = load_policy(reference)
    if not isinstance(policy, TeacherPolicy):
        raise PolicyLoadError(f"{reference!r} is a {type(policy).__name__}, not a teacher policy")
    kwargs = _policy_file_payload(reference)["kwargs"]
    return TeacherSource(policy=policy, actor_kwargs=teacher_actor_kwargs(kwargs), reference=reference)


def teacher_critic(
    teacher_run_dir: Path, checkpoint: Path | None = None
) -> tuple[dict[str, torch.Tensor], tuple[int, ...], bool, dict | None]:
    """(critic weights, critic hidden layers, exclude_force, env curriculum state) of a teacher run's
    checkpoint (default: the newest)."""
    saved = _run_config(teacher_run_dir, "teacher")
    stage = config_from_dict(TeacherStageConfig, saved["teacher"], "teacher")
    checkpoint = checkpoint if checkpoint is not None else latest_checkpoint(teacher_run_dir)
    if checkpoint is None:
        raise CheckpointError(f"{str(teacher_run_dir)!r} holds no checkpoint yet")
    payload = load_checkpoint(checkpoint)
    return (
        payload["algorithm"]["critic_state_dict"],
        tuple(stage.networks.critic_hidden),
        saved["variant"] == "robust",
        payload.get("env_curriculum"),
    )


def student_from_checkpoint(run_dir: Path, checkpoint: Path | None = None) -> tuple[StudentPolicy, dict[str, Any]]:
    """The deployable student of a student run's checkpoint (default: the newest), and the checkpoint."""
    saved = _run_config(run_dir, "student")
    checkpoint = checkpoint if checkpoint is not None else latest_checkpoint(run_dir)
    if checkpoint is None:
        raise CheckpointError(f"{str(run_dir)!r} holds no checkpoint yet")
    payload = load_checkpoint(checkpoint)
    policy = StudentPolicy(**saved["student_policy_kwargs"])
    # StudentActorModel names pi^S "mlp" (rsl_rl's), StudentPolicy names it "actor"; E^H is the same module.
    weights = {
        (f"actor.{name.removeprefix('mlp.')}" if name.startswith("mlp.") else name): tensor
        for name, tensor in payload["algorithm"]["student_state_dict"].items()
    }
    policy.load_state_dict(weights)
    return policy.eval(), payload


def residual_from_checkpoint(run_dir: Path, checkpoint: Path | None = None) -> tuple[ResidualPolicy, dict[str, Any]]:
    """The deployable PA-LOCO policy (frozen student + R) of a residual run's checkpoint (default: the newest)."""
    saved = _run_config(run_dir, "residual")
    stage = config_from_dict(ResidualStageConfig, saved["residual"], "residual")
    checkpoint = checkpoint if checkpoint is not None else latest_checkpoint(run_dir)
    if checkpoint is None:
        raise CheckpointError(f"{str(run_dir)!r} holds no checkpoint yet")
    payload = load_checkpoint(checkpoint)
    policy = ResidualPolicy(saved["student_policy_kwargs"], stage.residual_hidden)
    # ResidualActorModel names R "mlp" (rsl_rl's), ResidualPolicy "residual"; its std is not part of the policy.
    weights = {
        (f"residual.{name.removeprefix('mlp.')}" if name.startswith("mlp.") else name): tensor
        for name, tensor in payload["algorithm"]["actor_state_dict"].items()
        if name.startswith(("mlp.", "student."))
    }
    policy.load_state_dict(weights)
    return policy.eval(), payload


def resolve_student(reference: str) -> StudentSource:
    """The student of a residual run, from a student run folder or a student policy (name or file)."""
    if not reference:
        raise ConfigError("no student given: pass --student RUN_DIR_OR_POLICY (or set residual.student_policy)")
    path = Path(reference)
    if path.is_dir():
        policy, _ = student_from_checkpoint(path)
        saved = _run_config(path, "student")
        return StudentSource(
            policy=policy, reference=str(path.resolve()), run_dir=path.resolve(), teacher_reference=saved["teacher"]
        )
    policy = load_policy(reference)
    if type(policy) is not StudentPolicy:
        raise PolicyLoadError(f"{reference!r} is a {type(policy).__name__}, not a student policy")
    return StudentSource(policy=policy, reference=reference)
