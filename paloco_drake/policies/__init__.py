"""Shipped policies and the policy file format.

A policy file is a ``torch.save`` of a plain dict, loaded with ``weights_only=True`` so
that a downloaded file can never run code:

    {"format": "paloco_drake.policy", "version": 1, "architecture": NAME,
     "kwargs": {...plain values...}, "state_dict": {...tensors...}}

NAME is a key of ``ARCHITECTURES``. Names in ``SHIPPED_POLICIES`` resolve to a file in
this folder, or to a module built in code (``default_pose``). The kwargs of a teacher, student or
residual file carry ``action_clip``, the clip of the env it was trained in: the module clips its
action there, and so do the Drake systems that run it (a file without one was trained at
``paloco_drake.action.DEFAULT_ACTION_CLIP``).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

import torch

from paloco_drake.policy import DefaultPosePolicy
from paloco_drake.policy.student import ResidualPolicy, StudentPolicy
from paloco_drake.policy.teacher import TeacherPolicy

POLICY_FILE_FORMAT = "paloco_drake.policy"
POLICY_FILE_VERSION = 1

ARCHITECTURES: dict[str, type[torch.nn.Module]] = {
    "default_pose": DefaultPosePolicy,
    "teacher": TeacherPolicy,
    "student": StudentPolicy,
    "residual": ResidualPolicy,
}
"""``student`` and ``residual`` files store ``policy_kwargs()`` of the module (plain values; a residual's
``student`` entry is the student's kwargs)."""

DEPLOYABLE_POLICIES = ("robust", "sefa", "mefa", "paloco")
"""The four policies of the paper's comparison, run from the proprioceptive history H_t alone: students of
the Robust, SEFA and PA-LOCO teachers (architecture ``student``), and PA-LOCO = MEFA + residual
(architecture ``residual``)."""

SHIPPED_POLICIES: dict[str, str | None] = {
    # name: file in this package, or None for a policy built in code. README.md beside the files says
    # how each was made (command, config, training figures).
    "default_pose": None,
    "paloco": "paloco.pt",
    "mefa": "mefa.pt",
    "sefa": "sefa.pt",
    "robust": "robust.pt",
    "paloco_teacher": "paloco_teacher.pt",
    "sefa_teacher": "sefa_teacher.pt",
    "robust_teacher": "robust_teacher.pt",
}
DEFAULT_POLICY = "paloco"


class PolicyLoadError(ValueError):
    """A policy name or file that cannot be loaded; the message says why and what to do."""


def non_finite_weights(state_dict: dict[str, torch.Tensor]) -> list[str]:
    """Names of the tensors of a state dict that hold a NaN or an infinity."""
    return [
        name
        for name, tensor in state_dict.items()
        if isinstance(tensor, torch.Tensor) and tensor.is_floating_point() and not tensor.isfinite().all()
    ]


def save_policy(module: torch.nn.Module, architecture: str, kwargs: dict[str, Any], path: str | Path) -> None:
    """Writes `module` as a policy file (atomically: a partial file never replaces a good one, and none is left
    behind on an error). Weights with a NaN or an infinity are refused."""
    if architecture not in ARCHITECTURES:
        raise PolicyLoadError(f"unknown architecture {architecture!r}; known: {sorted(ARCHITECTURES)}")
    bad = non_finite_weights(module.state_dict())
    if bad:
        raise PolicyLoadError(f"not writing {str(path)!r}: weights {', '.join(bad[:3])} hold NaN or infinite values")
    path = Path(path)
    if path.is_dir():
        raise PolicyLoadError(f"{str(path)!r} is a folder; give the policy file's path, e.g. {path / 'policy.pt'}")
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {
        "format": POLICY_FILE_FORMAT,
        "version": POLICY_FILE_VERSION,
        "architecture": architecture,
        "kwargs": dict(kwargs),
        "state_dict": {name: tensor.detach().to(torch.float32).cpu() for name, tensor in module.state_dict().items()},
    }
    temporary = path.with_name(path.name + ".tmp")
    try:
        torch.save(payload, temporary)
        temporary.replace(path)
    finally:
        temporary.unlink(missing_ok=True)


def shipped_policy_path(name: str) -> Path | None:
    """The file of a shipped policy name (None for one built in code); PolicyLoadError for an unknown name."""
    if name not in SHIPPED_POLICIES:
        raise PolicyLoadError(f"no shipped policy named {name!r}; shipped: {', '.join(SHIPPED_POLICIES)}")
    file_name = SHIPPED_POLICIES[name]
    return None if file_name is None else Path(str(resources.files(__name__).joinpath(file_name)))


def read_policy_payload(name_or_path: str | Path) -> dict[str, Any]:
    """The checked payload of a policy file (format, version, architecture, kwargs, state_dict), given by a
    shipped name or a path, without building the module."""
    if str(name_or_path) in SHIPPED_POLICIES:
        path = shipped_policy_path(str(name_or_path))
        if path is None:
            raise PolicyLoadError(f"{name_or_path!r} is built in code and has no policy file")
    else:
        path = Path(name_or_path)
    if not path.is_file():
        raise PolicyLoadError(
            f"policy file {str(path)!r} not found; give a shipped policy name ({', '.join(SHIPPED_POLICIES)}) "
            "or the path of a policy .pt file"
        )
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as error:  # noqa: BLE001 - any unpickling failure means "not a policy file"
        raise PolicyLoadError(
            f"{str(path)!r} is not a loadable policy file ({type(error).__name__}: {error})"
        ) from None
    if not isinstance(payload, dict) or payload.get("format") != POLICY_FILE_FORMAT:
        raise PolicyLoadError(f"{str(path)!r} is not a paloco_drake policy file (no format {POLICY_FILE_FORMAT!r})")
    if payload.get("version") != POLICY_FILE_VERSION:
        raise PolicyLoadError(
            f"{str(path)!r} has policy file version {payload.get('version')}, expected {POLICY_FILE_VERSION}"
        )
    if payload.get("architecture") not in ARCHITECTURES:
        raise PolicyLoadError(
            f"{str(path)!r} names architecture {payload.get('architecture')!r}; known: {sorted(ARCHITECTURES)}"
        )
    return payload


def load_policy_file(path: str | Path) -> torch.nn.Module:
    """Builds the module stored in a policy file."""
    payload = read_policy_payload(Path(path))
    architecture = payload["architecture"]
    bad = non_finite_weights(payload.get("state_dict", {}))
    if bad:
        raise PolicyLoadError(f"{str(path)!r}: weights {', '.join(bad[:3])} hold NaN or infinite values")
    kwargs = payload.get("kwargs", {})
    try:
        module = ARCHITECTURES[architecture](**kwargs)
    except (TypeError, ValueError, KeyError) as error:
        raise PolicyLoadError(
            f"{str(path)!r}: its kwargs do not build architecture {architecture!r} ({type(error).__name__}: {error})"
        ) from None
    try:
        module.load_state_dict(payload["state_dict"])
    except (KeyError, RuntimeError) as error:
        raise PolicyLoadError(
            f"{str(path)!r}: its weights do not fit architecture {architecture!r} ({error})"
        ) from None
    return module.eval()


def load_policy(name_or_path: str) -> torch.nn.Module:
    """A shipped policy by name, or a policy file by path."""
    if name_or_path in SHIPPED_POLICIES:
        path = shipped_policy_path(name_or_path)
        return ARCHITECTURES[name_or_path]().eval() if path is None else load_policy_file(path)
    return load_policy_file(name_or_path)
