"""Policy files from training runs, and TorchScript / ONNX exports of policies.

``python -m training.export --run RUN [--checkpoint FILE] --out policy.pt``
    writes the deterministic policy of a run's checkpoint (default: its newest) as a torch-only
    paloco_drake policy file (loaded with weights_only=True).
``python -m training.export --policy NAME_OR_PATH --out DIR``
    writes DIR/<name>.torchscript.pt and DIR/<name>.onnx of a policy, encoders included.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import yaml


class _OneLineErrorParser(argparse.ArgumentParser):
    def error(self, message: str) -> None:
        self.exit(2, f"error: {message} (see --help)\n")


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


def main(argv: list[str] | None = None) -> int:
    parser = _OneLineErrorParser(prog="python -m training.export", description=__doc__.splitlines()[0])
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
            actor, payload = teacher_actor_from_checkpoint(arguments.run, arguments.checkpoint)
            save_policy(actor.to_teacher_policy(), "teacher", actor.teacher_policy_kwargs(), arguments.out)
            print(f"wrote {arguments.out} (iteration {payload['completed_iterations']})")
            return 0
        raise PolicyLoadError("TorchScript / ONNX export of deployable policies arrives with the student stage")
    except (ConfigError, CheckpointError, PolicyLoadError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
