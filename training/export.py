"""Policy files from training runs, and TorchScript / ONNX exports of policies.

``python -m training.export --run RUN [--checkpoint FILE] --out policy.pt``
    writes the deterministic policy of a run's checkpoint (default: its newest) as a torch-only
    paloco_drake policy file (loaded with weights_only=True).
``python -m training.export --policy NAME_OR_PATH --out DIR``
    writes DIR/<name>.torchscript.pt and DIR/<name>.onnx of a policy, encoders included. A history policy
    (student, residual) takes ``observation_history`` (B, 50, 45: the last 50 o_t, oldest first, the command
    inside o_t) and returns ``action`` (B, 12), the action of ``paloco_drake.action.joint_targets_from_action``
    (q* = q_default + s 0.25 a; a residual's is the equivalent a_s + 0.4 a_r), clipped to the policy's
    ``action_clip``. A teacher takes
    ``observation``, ``force``, ``terrain``, ``state``. The batch size is free in both files.
"""

from __future__ import annotations

import sys
from pathlib import Path

from paloco_drake.cli import OneLineErrorParser, output_file_problem, output_folder_problem


def main(argv: list[str] | None = None) -> int:
    parser = OneLineErrorParser(prog="python -m training.export", description=__doc__.splitlines()[0])
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--run", type=Path, help="a training run folder")
    source.add_argument("--policy", help="a shipped policy name or a policy file (for TorchScript / ONNX)")
    parser.add_argument("--checkpoint", type=Path, default=None, help="with --run: a checkpoint file")
    parser.add_argument("--out", type=Path, required=True)
    arguments = parser.parse_args(argv)
    problem = output_file_problem(arguments.out) if arguments.run is not None else output_folder_problem(arguments.out)
    if problem is not None:
        parser.error(f"--out: {problem}")
    if arguments.checkpoint is not None and arguments.run is None:
        parser.error("--checkpoint goes with --run")

    from paloco_drake.policies import PolicyLoadError, save_policy
    from paloco_drake.typed_yaml import ConfigError
    from training.stages.checkpoints import CheckpointError
    from training.stages.export import export_policy
    from training.stages.run_folder import open_run, policy_from_checkpoint

    try:
        if arguments.run is not None:
            run = open_run(arguments.run, role="--run")
            policy, architecture, kwargs, payload = policy_from_checkpoint(run, arguments.checkpoint)
            run.print_notes()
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
