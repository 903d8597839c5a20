"""Policy files from training runs, and TorchScript / ONNX exports of policies.

``python -m training.export --run RUN [--checkpoint FILE] --out policy.pt``
    writes the deterministic policy of a run's checkpoint (default: its newest) as a torch-only
    paloco_drake policy file (loaded with weights_only=True).
``python -m training.export --policy NAME_OR_PATH --out DIR``
    writes DIR/<name>.torchscript.pt and DIR/<name>.onnx of a policy, encoders included. A history policy
    (student, residual) takes ``observation_history`` (B, 50, 45: the last 50 o_t, oldest first, the command
    inside o_t) and returns ``action`` (B, 12), the action of ``paloco_drake.action.joint_targets_from_action``
    (q* = q_default + s 0.25 a; a residual's is the equivalent a_s + 0.4 a_r). A teacher takes
    ``observation``, ``force``, ``terrain``, ``state``. The batch size is free in both files.
"""

from __future__ import annotations

import sys
from pathlib import Path

import yaml

from paloco_drake.cli import OneLineErrorParser


def teacher_actor_from_checkpoint(run_dir: Path, checkpoint: Path | None = None):
    """The TeacherActorModel of a teacher run, with the weights of a checkpoint (default: the newest)."""
    import torch
    from tensordict import TensorDict

    from paloco_drake import privileged
    from paloco_drake.observation import OBSERVATION_SIZE
    from training.checkpoints import CheckpointError, latest_checkpoint, load_checkpoint
    from training.config import ConfigError, config_from_dict
    from training.stage_config import TeacherStageConfig, rsl_rl_teacher_config
    from training.teacher_models import TeacherActorModel

    config_file = run_dir / "config.yaml"
    if not config_file.is_file():
        raise ConfigError(f"{str(run_dir)!r} has no config.yaml; give the folder of a training run")
    saved = yaml.safe_load(config_file.read_text())
    if saved.get("stage") != "teacher":
        raise ConfigError(f"{str(run_dir)!r} is a {saved.get('stage')!r} run, not a teacher run")
    stage = config_from_dict(TeacherStageConfig, saved["teacher"], "teacher")
    checkpoint = checkpoint if checkpoint is not None else latest_checkpoint(run_dir)
    if checkpoint is None:
        raise CheckpointError(f"{str(run_dir)!r} holds no checkpoint yet")
    payload = load_checkpoint(checkpoint)
    actor_cfg = dict(rsl_rl_teacher_config(saved["variant"], stage)["actor"])
    actor_cfg.pop("class_name")
    sizes = {
        "policy": OBSERVATION_SIZE,
        "force": privileged.FORCE_OBSERVATION_SIZE,
        "terrain": privileged.TERRAIN_OBSERVATION_SIZE,
        "state": privileged.STATE_OBSERVATION_SIZE,
    }
    obs = TensorDict({name: torch.zeros(1, size) for name, size in sizes.items()}, batch_size=[1])
    actor = TeacherActorModel(obs, {"actor": list(sizes)}, "actor", 12, **actor_cfg)
    actor.load_state_dict(payload["algorithm"]["actor_state_dict"])
    return actor.eval(), payload


def policy_from_checkpoint(run_dir: Path, checkpoint: Path | None = None):
    """(policy module, architecture, policy kwargs, checkpoint payload) of any stage's run at a checkpoint
    (default: the newest): the deterministic TeacherPolicy, StudentPolicy or ResidualPolicy."""
    from training.config import ConfigError
    from training.stage_sources import residual_from_checkpoint, student_from_checkpoint

    config_file = run_dir / "config.yaml"
    if not config_file.is_file():
        raise ConfigError(f"{str(run_dir)!r} has no config.yaml; give the folder of a training run")
    stage = yaml.safe_load(config_file.read_text()).get("stage")
    if stage == "teacher":
        actor, payload = teacher_actor_from_checkpoint(run_dir, checkpoint)
        return actor.to_teacher_policy(), "teacher", actor.teacher_policy_kwargs(), payload
    if stage == "student":
        policy, payload = student_from_checkpoint(run_dir, checkpoint)
    elif stage == "residual":
        policy, payload = residual_from_checkpoint(run_dir, checkpoint)
    else:
        raise ConfigError(f"{str(run_dir)!r} is a {stage!r} run; expected a teacher, student or residual run")
    return policy, stage, policy.policy_kwargs(), payload


def export_inputs(policy) -> tuple[tuple, list[str]]:
    """Example inputs (batch 2) and their names for a policy module."""
    import torch

    from paloco_drake import privileged
    from paloco_drake.observation import HISTORY_LENGTH, OBSERVATION_SIZE
    from paloco_drake.policy.teacher import TeacherPolicy

    generator = torch.Generator().manual_seed(0)
    if isinstance(policy, TeacherPolicy):
        sizes = {
            "observation": OBSERVATION_SIZE,
            "force": privileged.FORCE_OBSERVATION_SIZE,
            "terrain": privileged.TERRAIN_OBSERVATION_SIZE,
            "state": privileged.STATE_OBSERVATION_SIZE,
        }
        return tuple(torch.randn(2, size, generator=generator) for size in sizes.values()), list(sizes)
    length = int(getattr(policy, "history_length", HISTORY_LENGTH))
    return (torch.randn(2, length, OBSERVATION_SIZE, generator=generator),), ["observation_history"]


def export_policy(name_or_path: str, out_dir: Path) -> tuple[Path, Path]:
    """Writes out_dir/<name>.torchscript.pt and out_dir/<name>.onnx; returns their paths."""
    import warnings

    import torch

    from paloco_drake.policies import load_policy

    policy = load_policy(name_or_path).eval()
    name = Path(name_or_path).stem if name_or_path.endswith(".pt") else name_or_path
    if name == "policy":  # a run's policy.pt: name the files after the run folder
        name = Path(name_or_path).resolve().parent.name
    out_dir.mkdir(parents=True, exist_ok=True)
    inputs, input_names = export_inputs(policy)
    torchscript_path, onnx_path = out_dir / f"{name}.torchscript.pt", out_dir / f"{name}.onnx"
    with torch.no_grad(), warnings.catch_warnings():
        # torch >= 2.10 marks TorchScript and the TorchScript-based ONNX exporter deprecated; both still work
        # and are what deployment runtimes (libtorch, onnxruntime) read today.
        warnings.simplefilter("ignore", DeprecationWarning)
        warnings.simplefilter("ignore", FutureWarning)
        # Scripted, not traced: the batch size stays free and no branch is frozen to the example's.
        torch.jit.script(policy).save(str(torchscript_path))
        torch.onnx.export(
            policy,
            inputs,
            str(onnx_path),
            input_names=input_names,
            output_names=["action"],
            dynamic_axes={name: {0: "batch"} for name in [*input_names, "action"]},
            opset_version=17,
            dynamo=False,
        )
    return torchscript_path, onnx_path


def main(argv: list[str] | None = None) -> int:
    parser = OneLineErrorParser(prog="python -m training.export", description=__doc__.splitlines()[0])
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--run", type=Path, help="a training run folder")
    source.add_argument("--policy", help="a shipped policy name or a policy file (for TorchScript / ONNX)")
    parser.add_argument("--checkpoint", type=Path, default=None, help="with --run: a checkpoint file")
    parser.add_argument("--out", type=Path, required=True)
    arguments = parser.parse_args(argv)

    from paloco_drake.policies import PolicyLoadError, save_policy
    from training.checkpoints import CheckpointError
    from training.config import ConfigError

    try:
        if arguments.run is not None:
            policy, architecture, kwargs, payload = policy_from_checkpoint(arguments.run, arguments.checkpoint)
            save_policy(policy, architecture, kwargs, arguments.out)
            print(f"wrote {arguments.out} (iteration {payload['completed_iterations']})")
            return 0
        torchscript_path, onnx_path = export_policy(arguments.policy, arguments.out)
        print(f"wrote {torchscript_path} and {onnx_path}")
        return 0
    except (ConfigError, CheckpointError, PolicyLoadError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
