"""Shared pieces of the command-line entry points: the one-line error parser, argument checks, the policy check.

The entry points (simulate, evaluate, bench, analysis.paper) share what they check through this module, never
by importing one another.

Every number a user gives is checked before any work is done: ``finite_float`` refuses NaN and infinities where
argparse reads the value, and ``check_range`` / ``check_command`` refuse a value outside its stated range with a
one-line error that names the argument, the value and the range.
"""

from __future__ import annotations

import argparse
import math
import tempfile
from collections.abc import Sequence
from pathlib import Path

from paloco_drake.observation import TRAINED_COMMAND_LIMITS

SEED_LIMIT = 2**32
"""Seeds are in [0, 2^32): what numpy's and torch's generators both take."""
MAX_JOINT_DAMPING = 10.0
"""N m s/rad; the most joint damping an evaluation takes, in MuJoCo and in Drake (published Go1 models: 1 to 2)."""


class OneLineErrorParser(argparse.ArgumentParser):
    """Reports a bad argument as one line on stderr with exit status 2 (argparse adds the usage otherwise)."""

    def error(self, message: str) -> None:
        self.exit(2, f"error: {message} (see --help)\n")


def finite_float(text: str) -> float:
    """argparse type: a finite number (NaN and infinities are refused)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def check_range(
    parser: argparse.ArgumentParser,
    name: str,
    value: float | int | None,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
) -> None:
    """parser.error unless low <= value <= high (low < value with low_open); None (not given) passes."""
    if value is None:
        return
    below = low is not None and (value <= low if low_open else value < low)
    above = high is not None and value > high
    if below or above:
        left = "(" if low_open else "["
        low_text = "-inf" if low is None else f"{low:g}"
        high_text = "inf" if high is None else f"{high:g}"
        parser.error(f"{name} must be in {left}{low_text}, {high_text}], got {value:g}")


def check_seed(parser: argparse.ArgumentParser, name: str, seed: int | None) -> None:
    if seed is not None and not 0 <= seed < SEED_LIMIT:
        parser.error(f"{name} must be in [0, 2^32), got {seed}")


def check_command(parser: argparse.ArgumentParser, command: Sequence[float] | None, name: str = "--command") -> None:
    """parser.error unless each of (vx, vy, wz) is within TRAINED_COMMAND_LIMITS."""
    if command is None:
        return
    for label, value, limit in zip(("VX", "VY", "WZ"), command, TRAINED_COMMAND_LIMITS, strict=True):
        if abs(value) > limit:
            parser.error(
                f"{name} {label} must be in [-{limit:g}, {limit:g}] (the trained command range), got {value:g}"
            )


def output_folder_problem(path: Path) -> str | None:
    """Why output files cannot be written in folder `path` (None: they can), found by writing a temporary file
    in it or, when it does not exist yet, in its nearest existing parent where it would be made (an access check
    alone would pass for root on a read-only file system). Leaves nothing behind."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        return f"{str(path)!r} is a file, not a folder"
    existing = path
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        return f"cannot create the output folder {str(path)!r}: {str(existing)!r} is a file"
    try:
        with tempfile.NamedTemporaryFile(dir=existing, prefix=".write_check_"):
            pass
    except OSError as error:
        return f"cannot write to the output folder {str(path)!r}: {error.strerror}"
    return None


def output_file_problem(path: Path) -> str | None:
    """Why a file cannot be written at path (None: it can)."""
    path = Path(path)
    if path.is_dir():
        return f"{str(path)!r} is a folder; give the file's path"
    return output_folder_problem(path.parent)


def policy_problem(policy) -> str | None:
    """Why the Drake Diagram cannot run `policy` (None if it can).

    Students (``student``), PA-LOCO (``residual``), teachers (``teacher``: their privileged systems are built
    from the plant) and other history policies all run; a module of unknown kind must take H_t.
    """
    import torch

    from paloco_drake.policies import non_finite_weights
    from paloco_drake.policy.student import ResidualPolicy, StudentPolicy
    from paloco_drake.policy.teacher import TeacherPolicy

    if isinstance(policy, torch.nn.Module):
        bad = non_finite_weights(policy.state_dict())
        if bad:
            return f"its weights are not finite ({bad[0]} holds NaN or inf)"
    if isinstance(policy, (TeacherPolicy, StudentPolicy, ResidualPolicy)):
        return None
    forward = getattr(policy, "forward", None)
    if forward is None:
        return "not a torch module"
    import inspect

    parameters = [
        parameter
        for parameter in inspect.signature(forward).parameters.values()
        if parameter.default is inspect.Parameter.empty
        and parameter.kind in (parameter.POSITIONAL_ONLY, parameter.POSITIONAL_OR_KEYWORD)
    ]
    if len(parameters) != 1:
        return (
            f"its forward() takes {len(parameters)} arguments; the Drake controller gives a history policy one "
            "(H_t), and builds teachers (F_t, T_t, S_t) and students from their policy files"
        )
    return None


def add_go1_model_arguments(parser: argparse.ArgumentParser) -> None:
    """--go1-model PATH and its options (paloco_drake.go1_model)."""
    parser.add_argument(
        "--go1-model",
        type=Path,
        default=None,
        metavar="PATH",
        help="a Go1 model file (URDF, SDF or MJCF) instead of the project's go1.xml: joints found by the Go1's names "
        "(FR/FL/RR/RL and hip/thigh/calf), feet as the calves' distal spheres; the PD, observation and actions stay "
        "the project's",
    )
    parser.add_argument(
        "--go1-foot",
        action="append",
        default=[],
        metavar="LEG=GEOMETRY",
        help="name a leg's foot sphere (collision geometry) in --go1-model, e.g. FR=FR_foot (repeat per leg)",
    )
    parser.add_argument(
        "--go1-package",
        action="append",
        default=[],
        metavar="NAME=FOLDER",
        help="the folder of a URDF's package://NAME mesh paths (repeat per package)",
    )
    parser.add_argument(
        "--go1-missing-meshes",
        choices=("refuse", "drop"),
        default="refuse",
        help="a mesh file of --go1-model that is missing: an error (refuse, default) or its geometries left out",
    )
    parser.add_argument(
        "--go1-joint-damping",
        choices=("file", "zero"),
        default="file",
        help="keep --go1-model's joint damping (file, default) or set it to zero",
    )


def go1_model_from_arguments(arguments: argparse.Namespace):
    """The Go1ModelFile the arguments name (None: the project's go1.xml), loaded once as a check; raises
    paloco_drake.go1_model.Go1ModelError with a one-line reason."""
    from paloco_drake.go1_model import Go1ModelError, Go1ModelFile, check_go1_model

    given = arguments.go1_foot or arguments.go1_package or arguments.go1_missing_meshes != "refuse"
    if arguments.go1_model is None:
        if given or arguments.go1_joint_damping != "file":
            raise Go1ModelError(
                "--go1-foot, --go1-package, --go1-missing-meshes and --go1-joint-damping need --go1-model"
            )
        return None

    def pairs(values: list[str], flag: str) -> tuple[tuple[str, str], ...]:
        result = []
        for value in values:
            key, separator, item = value.partition("=")
            if not separator or not key or not item:
                raise Go1ModelError(f"{flag} takes NAME=VALUE, got {value!r}")
            result.append((key, item))
        return tuple(result)

    model_file = Go1ModelFile(
        arguments.go1_model,
        feet=pairs(arguments.go1_foot, "--go1-foot"),
        package_paths=pairs(arguments.go1_package, "--go1-package"),
        missing_meshes=arguments.go1_missing_meshes,
        joint_damping=arguments.go1_joint_damping,
    )
    check_go1_model(model_file)
    return model_file
