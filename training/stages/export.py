"""TorchScript and ONNX files of a policy, encoders included (``python -m training.export --policy``).

A history policy (student, residual) takes ``observation_history`` (B, 50, 45: the last 50 o_t, oldest first,
the command inside o_t) and returns ``action`` (B, 12), the action of
``paloco_drake.action.joint_targets_from_action``, clipped to the policy's ``action_clip``. A teacher takes
``observation``, ``force``, ``terrain``, ``state``. The batch size is free in both files.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import torch

from paloco_drake import privileged
from paloco_drake.observation import HISTORY_LENGTH, OBSERVATION_SIZE
from paloco_drake.policies import load_policy
from paloco_drake.policy.teacher import TeacherPolicy


def export_inputs(policy) -> tuple[tuple, list[str]]:
    """Example inputs (batch 2) and their names for a policy module."""
    generator = torch.Generator().manual_seed(0)
    if isinstance(policy, TeacherPolicy):
        sizes = {
            "observation": OBSERVATION_SIZE,
            "force": privileged.FORCE_OBSERVATION_SIZE,
            "terrain": privileged.TERRAIN_OBSERVATION_SIZE,
            "state": policy.state_size,
        }
        return tuple(torch.randn(2, size, generator=generator) for size in sizes.values()), list(sizes)
    length = int(getattr(policy, "history_length", HISTORY_LENGTH))
    return (torch.randn(2, length, OBSERVATION_SIZE, generator=generator),), ["observation_history"]


def export_policy(name_or_path: str, out_dir: Path) -> tuple[Path, Path]:
    """Writes out_dir/<name>.torchscript.pt and out_dir/<name>.onnx; returns their paths. Both are written under
    temporary names first: an export that fails leaves neither a partial file nor a temporary one."""
    policy = load_policy(name_or_path).eval()
    name = Path(name_or_path).stem if name_or_path.endswith(".pt") else name_or_path
    if name == "policy":  # a run's policy.pt: name the files after the run folder
        name = Path(name_or_path).resolve().parent.name
    out_dir.mkdir(parents=True, exist_ok=True)
    inputs, input_names = export_inputs(policy)
    torchscript_path, onnx_path = out_dir / f"{name}.torchscript.pt", out_dir / f"{name}.onnx"
    temporary = {path: path.with_name(f".{path.name}.tmp") for path in (torchscript_path, onnx_path)}
    try:
        _write_exports(policy, inputs, input_names, temporary[torchscript_path], temporary[onnx_path])
        for path, written in temporary.items():
            written.replace(path)
    finally:
        for written in temporary.values():
            written.unlink(missing_ok=True)
    return torchscript_path, onnx_path


def _write_exports(policy, inputs: tuple, input_names: list[str], torchscript_path: Path, onnx_path: Path) -> None:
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
