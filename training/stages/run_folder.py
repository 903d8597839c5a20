"""A training run's folder: its typed config.yaml, its checkpoints, and the policy a checkpoint holds.

A run folder holds ``config.yaml`` (``stage:`` and the stage's run config below, the full config the run was
made from), TensorBoard event files, ``train.log``, atomic checkpoints ``checkpoint_<iteration>.pt`` and, at the
end, ``policy.pt``. Every entry point reads and writes run folders through this module: ``RunFolder.create``
for a new run, ``open_run`` for an existing one (checked to be of the expected stage), ``RunFolder.checkpoint``
for a checkpoint (the newest readable by default) and ``policy_from_checkpoint`` for the deterministic policy
of a checkpoint, which is also how a finished run writes its ``policy.pt``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import torch
import yaml
from tensordict import TensorDict

from paloco_drake import privileged
from paloco_drake.models.go1 import constants
from paloco_drake.observation import OBSERVATION_SIZE
from paloco_drake.policy.student import ResidualPolicy, StudentPolicy
from paloco_drake.typed_yaml import ConfigError, from_plain, to_plain
from training.env.config import EnvConfig
from training.modules.teacher import TeacherActorModel
from training.stages.checkpoints import CheckpointError, load_checkpoint
from training.stages.config import (
    ResidualStageConfig,
    StudentStageConfig,
    TeacherStageConfig,
    check_teacher_variant,
    rsl_rl_teacher_config,
)

CONFIG_FILE = "config.yaml"
POLICY_FILE = "policy.pt"
CHECKPOINT_PREFIX = "checkpoint_"


@dataclass(frozen=True)
class TeacherRunConfig:
    """config.yaml of a teacher run."""

    variant: str
    """One of paloco_drake.policy.teacher.TEACHER_VARIANTS."""
    env: EnvConfig
    teacher: TeacherStageConfig
    init_from: str | None = None
    """The checkpoint file or teacher policy a fine-tune started from (``teacher --init-from``)."""
    critic_warmup_iterations: int | None = None
    """With init_from a policy: iterations that trained only the new critic."""
    target_iterations: int | None = None
    """The iteration count the run trains to (a resume without --iterations continues to it)."""

    @property
    def stage_config(self) -> TeacherStageConfig:
        """The stage's own section (iterations, checkpoint interval, algorithm)."""
        return self.teacher

    def __post_init__(self) -> None:
        check_teacher_variant(self.variant)


@dataclass(frozen=True)
class StudentRunConfig:
    """config.yaml of a student (distillation) run."""

    variant: str
    teacher: str
    """The teacher reference it was distilled from (a run folder or checkpoint, resolved, or a policy)."""
    teacher_actor_kwargs: dict[str, Any]
    """training.modules.teacher.TeacherActorModel keyword arguments of that teacher."""
    student_policy_kwargs: dict[str, Any]
    """paloco_drake.policy.student.StudentPolicy keyword arguments."""
    env: EnvConfig
    student: StudentStageConfig
    target_iterations: int | None = None

    @property
    def stage_config(self) -> StudentStageConfig:
        """The stage's own section (iterations, checkpoint interval, algorithm)."""
        return self.student

    def __post_init__(self) -> None:
        check_teacher_variant(self.variant)


@dataclass(frozen=True)
class ResidualRunConfig:
    """config.yaml of a residual run."""

    student: str
    """The frozen student's reference (a student run folder, resolved, or a policy)."""
    student_policy_kwargs: dict[str, Any]
    critic_hidden: tuple[int, ...]
    critic_exclude_force: bool
    """Whether the critic leaves F_t out (a Robust teacher's critic)."""
    env: EnvConfig
    residual: ResidualStageConfig
    critic_from: str | None = None
    """The teacher run or checkpoint whose critic (and curricula) started the stage."""
    target_iterations: int | None = None

    @property
    def stage_config(self) -> ResidualStageConfig:
        """The stage's own section (iterations, checkpoint interval, algorithm)."""
        return self.residual


RUN_CONFIGS: dict[str, type] = {"teacher": TeacherRunConfig, "student": StudentRunConfig, "residual": ResidualRunConfig}
"""Stage name -> the type of its run folder's config.yaml."""
STAGES = tuple(RUN_CONFIGS)


def checkpoint_iteration(path: Path) -> int | None:
    """The iteration of a ``checkpoint_<iteration>.pt`` file name, None for any other name."""
    stem = path.stem
    if path.suffix != ".pt" or not stem.startswith(CHECKPOINT_PREFIX):
        return None
    digits = stem.removeprefix(CHECKPOINT_PREFIX)
    return int(digits) if digits.isdigit() else None


def checkpoint_files(run_dir: str | Path) -> list[Path]:
    """The checkpoint_<iteration>.pt files of a folder, newest first."""
    found = [(checkpoint_iteration(path), path) for path in Path(run_dir).glob(f"{CHECKPOINT_PREFIX}*.pt")]
    return [path for iteration, path in sorted((item for item in found if item[0] is not None), reverse=True)]


def newest_checkpoint(run_dir: str | Path) -> Path | None:
    """The newest checkpoint_<iteration>.pt of a folder by name (readable or not), if any."""
    files = checkpoint_files(run_dir)
    return files[0] if files else None


def is_run_checkpoint(path: str | Path) -> bool:
    """Whether path names a checkpoint file inside a run folder (a config.yaml beside it)."""
    path = Path(path)
    return path.is_file() and checkpoint_iteration(path) is not None and (path.parent / CONFIG_FILE).is_file()


@dataclass
class RunFolder:
    """A run folder and its typed config. Made by ``RunFolder.create`` (a new run) or ``open_run``."""

    path: Path
    stage: str
    config: Any
    """TeacherRunConfig, StudentRunConfig or ResidualRunConfig."""
    notes: list[str] = field(default_factory=list)
    """What a checkpoint look-up had to skip (an unreadable newest checkpoint), for the caller to print."""

    @classmethod
    def create(cls, path: str | Path, config: TeacherRunConfig | StudentRunConfig | ResidualRunConfig) -> RunFolder:
        """A new run in path (made if missing); refused if path already holds a run's config or checkpoints."""
        path = Path(path)
        stage = next(name for name, kind in RUN_CONFIGS.items() if isinstance(config, kind))
        if (path / CONFIG_FILE).is_file() or checkpoint_files(path):
            raise ConfigError(f"{str(path)!r} already holds a run; use --resume {path} to continue it")
        if path.exists() and not path.is_dir():
            raise ConfigError(f"run folder {str(path)!r} is a file")
        try:
            path.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise ConfigError(f"cannot make the run folder {str(path)!r} ({error.strerror})") from None
        if not os.access(path, os.W_OK):
            raise ConfigError(f"run folder {str(path)!r} is not writable")
        run = cls(path=path, stage=stage, config=config)
        run.write_config()
        return run

    def write_config(self) -> None:
        """Writes config.yaml atomically (a crash never leaves a half-written one)."""
        document = {"stage": self.stage, **to_plain(self.config)}
        temporary = self.path / f".{CONFIG_FILE}.tmp"
        temporary.write_text(yaml.safe_dump(document, sort_keys=False))
        os.replace(temporary, self.path / CONFIG_FILE)

    def set_target_iterations(self, target: int) -> None:
        if self.config.target_iterations != target:
            self.config = replace(self.config, target_iterations=int(target))
            self.write_config()

    @property
    def target_iterations(self) -> int:
        """The iteration count this run trains to (runs from before the target was saved: the preset's)."""
        target = self.config.target_iterations
        return int(target) if target is not None else self.config.stage_config.iterations

    def print_notes(self) -> None:
        for note in self.notes:
            print(note)
        self.notes.clear()

    def checkpoint(self, checkpoint: str | Path | None = None) -> tuple[Path, dict[str, Any]]:
        """(file, payload) of a checkpoint of this run: the given one, or the newest readable one.

        An unreadable newest checkpoint (e.g. truncated by a full disk) is skipped for the one before it, and
        ``notes`` says which; a given checkpoint must itself be readable and belong to a run of this stage.
        """
        if checkpoint is not None:
            checkpoint = Path(checkpoint)
            parent_config = checkpoint.parent / CONFIG_FILE
            if checkpoint.parent.resolve() != self.path.resolve() and parent_config.is_file():
                other = open_run(checkpoint.parent)
                if other.stage != self.stage:
                    raise ConfigError(
                        f"checkpoint {str(checkpoint)!r} is from a {other.stage} run, not from the {self.stage} "
                        f"run {str(self.path)!r}"
                    )
            return checkpoint, load_checkpoint(checkpoint)
        files = checkpoint_files(self.path)
        if not files:
            raise CheckpointError(f"{str(self.path)!r} holds no checkpoint yet")
        skipped: list[str] = []
        for path in files:
            try:
                payload = load_checkpoint(path)
            except CheckpointError:
                skipped.append(path.name)
                continue
            if skipped:
                self.notes.append(f"note: {', '.join(skipped)} in {self.path} unreadable; using {path.name}")
            return path, payload
        raise CheckpointError(f"no readable checkpoint in {str(self.path)!r} ({', '.join(skipped)} unreadable)")


def open_run(path: str | Path, stage: str | None = None, role: str = "") -> RunFolder:
    """The run folder at path, of the given stage if one is named; a one-line ConfigError otherwise.

    role: how the caller names the argument in errors (e.g. ``--resume``).
    """
    path = Path(path)
    where = f"{role} {str(path)!r}" if role else repr(str(path))
    expected = f"a {stage} run" if stage else "a training run"
    config_file = path / CONFIG_FILE
    if not path.is_dir():
        raise ConfigError(f"{where}: no such folder; give the folder of {expected}")
    if not config_file.is_file():
        raise ConfigError(f"{where}: no {CONFIG_FILE} there; give the folder of {expected}")
    try:
        document = yaml.safe_load(config_file.read_text())
    except yaml.YAMLError as error:
        raise ConfigError(f"{where}: {CONFIG_FILE} is not valid YAML ({error})") from None
    if not isinstance(document, dict) or document.get("stage") not in RUN_CONFIGS:
        found = document.get("stage") if isinstance(document, dict) else None
        raise ConfigError(f"{where}: {CONFIG_FILE} names stage {found!r}, not one of {', '.join(STAGES)}")
    found = document.pop("stage")
    if stage is not None and found != stage:
        raise ConfigError(f"{where} is a {found!r} run, not {expected}")
    try:
        config = from_plain(RUN_CONFIGS[found], document)
    except ConfigError as error:
        raise ConfigError(f"{config_file}: {error}") from None
    return RunFolder(path=path, stage=found, config=config)


# Policies of checkpoints ---------------------------------------------------------------------------------------


def state_group_size(env_config) -> int:
    """The size of the state group an env of env_config returns: S_t, with A_t when the joints are observed."""
    observed = env_config.domain_randomization.actuators.observed
    return privileged.STATE_WITH_ACTUATORS_SIZE if observed else privileged.STATE_OBSERVATION_SIZE


def teacher_actor(run: RunFolder, payload: dict[str, Any]) -> TeacherActorModel:
    """The TeacherActorModel of a teacher run with a checkpoint's weights."""
    actor_cfg = dict(rsl_rl_teacher_config(run.config.variant, run.config.teacher)["actor"])
    actor_cfg.pop("class_name")
    sizes = {
        "policy": OBSERVATION_SIZE,
        "force": privileged.FORCE_OBSERVATION_SIZE,
        "terrain": privileged.TERRAIN_OBSERVATION_SIZE,
        "state": state_group_size(run.config.env),
    }
    observations = TensorDict({name: torch.zeros(1, size) for name, size in sizes.items()}, batch_size=[1])
    actor = TeacherActorModel(observations, {"actor": list(sizes)}, "actor", constants.NUM_JOINTS, **actor_cfg)
    actor.load_state_dict(payload["algorithm"]["actor_state_dict"])
    return actor.eval()


def student_policy(run: RunFolder, payload: dict[str, Any]) -> StudentPolicy:
    """The deployable StudentPolicy of a student run's checkpoint."""
    # A policy file carries the clip of the env it was trained in, so that Drake clips as that env did.
    policy = StudentPolicy(**{**run.config.student_policy_kwargs, "action_clip": run.config.env.action_clip})
    # StudentActorModel names pi^S "mlp" (rsl_rl's), StudentPolicy names it "actor"; E^H is the same module.
    weights = {
        (f"actor.{name.removeprefix('mlp.')}" if name.startswith("mlp.") else name): tensor
        for name, tensor in payload["algorithm"]["student_state_dict"].items()
    }
    policy.load_state_dict(weights)
    return policy.eval()


def residual_policy(run: RunFolder, payload: dict[str, Any]) -> ResidualPolicy:
    """The deployable PA-LOCO policy (frozen student + R) of a residual run's checkpoint."""
    # The frozen student was trained at its own run's clip, but inside PA-LOCO it runs in the residual's env; its
    # kwargs carry that env's clip, so that a probe of the student alone (evaluate --teacher) clips as the env did.
    clip = run.config.env.action_clip
    policy = ResidualPolicy(
        {**run.config.student_policy_kwargs, "action_clip": clip}, run.config.residual.residual_hidden, action_clip=clip
    )
    # ResidualActorModel names R "mlp" (rsl_rl's), ResidualPolicy "residual"; its std is not part of the policy.
    weights = {
        (f"residual.{name.removeprefix('mlp.')}" if name.startswith("mlp.") else name): tensor
        for name, tensor in payload["algorithm"]["actor_state_dict"].items()
        if name.startswith(("mlp.", "student."))
    }
    policy.load_state_dict(weights)
    return policy.eval()


def policy_from_checkpoint(
    run: RunFolder, checkpoint: str | Path | None = None
) -> tuple[torch.nn.Module, str, dict[str, Any], dict[str, Any]]:
    """(policy module, architecture, policy kwargs, checkpoint payload) of a run's checkpoint (default: the newest
    readable): the deterministic TeacherPolicy, StudentPolicy or ResidualPolicy, as a policy file stores it."""
    _, payload = run.checkpoint(checkpoint)
    if run.stage == "teacher":
        actor = teacher_actor(run, payload)
        action_clip = run.config.env.action_clip
        return actor.to_teacher_policy(action_clip), "teacher", actor.teacher_policy_kwargs(action_clip), payload
    policy = student_policy(run, payload) if run.stage == "student" else residual_policy(run, payload)
    return policy, run.stage, policy.policy_kwargs(), payload
