"""``python -m training.evaluation.suite --policy NAME --out DIR``: every evaluation a shipped policy's README quotes,
one JSON file per case, ``DIR/<name>_eval_<case>.json``.

The cases are the command lines of ``training.evaluate`` (MuJoCo) and ``paloco_drake.evaluate`` (Drake) listed in
CASES, each run in this process with one torch thread (a policy call on the 2-core machine is ~40x slower with two
threads while another job runs). A case whose file exists is skipped, so an interrupted suite continues where it
stopped; ``--force`` runs it again. Drake cases need a deployable (history) policy and are skipped for teachers.
"""

from __future__ import annotations

import contextlib
import importlib
import io
import json
import os
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from paloco_drake.cli import OneLineErrorParser, output_folder_problem

FLAT = ["--command", "1", "0", "0", "--num-envs", "128", "--duration", "20", "--settle", "3"]
IMPACT = ["--command", "1", "0", "0", "--trials", "50"]
MUJOCO_STAIRS = ["--command", "1", "0", "0", "--num-envs", "32", "--duration", "10", "--settle", "1", "--stairs"]
STAIRS = ["--protocol", "walk", "--terrain", "stairs", "--trials", "10"]
SLOPE = ["--protocol", "walk", "--terrain", "slope", "--trials", "10"]


@dataclass(frozen=True)
class Case:
    name: str
    simulator: str
    """'mujoco' (training.evaluate) or 'drake' (paloco_drake.evaluate)."""
    arguments: tuple[str, ...]
    program: str | None = None
    """The module whose ``main`` runs the case; None: the simulator's evaluation (training.evaluate or
    paloco_drake.evaluate)."""


CASES: tuple[Case, ...] = (
    Case("flat", "mujoco", (*FLAT,)),
    Case("impact_16_6", "mujoco", (*IMPACT, "--lateral-impulse", "16.6")),
    Case("impact_25_5", "mujoco", (*IMPACT, "--lateral-impulse", "25.5")),
    Case("impact_35", "mujoco", (*IMPACT, "--lateral-impulse", "35")),
    # A real Go1's joints: published models carry 1-2 N m s/rad and 0.2 N m of friction loss.
    Case("flat_damping_2_friction_0_2", "mujoco", (*FLAT, "--joint-damping", "2", "--joint-friction", "0.2")),
    Case("flat_actuators_low", "mujoco", (*FLAT, "--actuators", "low")),
    Case("flat_actuators_high", "mujoco", (*FLAT, "--actuators", "high")),
    Case("flat_actuators_weak", "mujoco", (*FLAT, "--actuators", "weak")),
    # The same step heights in the training simulator (a stairs pit of 8 steps at the preset's map resolution): a
    # policy that climbs here and not in Drake meets a riser it never trained on (the map's are ramps one sample wide).
    Case("mujoco_stairs_3cm", "mujoco", (*MUJOCO_STAIRS, "0.03")),
    Case("mujoco_stairs_5cm", "mujoco", (*MUJOCO_STAIRS, "0.05")),
    Case("mujoco_stairs_8cm", "mujoco", (*MUJOCO_STAIRS, "0.08")),
    Case("drake_stairs_3cm", "drake", (*STAIRS, "--step-height", "0.03")),
    Case("drake_stairs_5cm", "drake", (*STAIRS, "--step-height", "0.05")),
    Case("drake_stairs_8cm", "drake", (*STAIRS, "--step-height", "0.08")),
    # The same stairs with the heading held (legged_gym's heading command): open loop, a yaw bias or a turn taken on
    # a step walks the robot off the 4 m wide stairs' side, which the cases above count as a miss.
    Case("drake_stairs_3cm_heading", "drake", (*STAIRS, "--step-height", "0.03", "--hold-heading")),
    Case("drake_stairs_5cm_heading", "drake", (*STAIRS, "--step-height", "0.05", "--hold-heading")),
    Case("drake_stairs_8cm_heading", "drake", (*STAIRS, "--step-height", "0.08", "--hold-heading")),
    Case("drake_slope_up_20", "drake", (*SLOPE, "--slope-degrees", "20")),
    Case("drake_slope_down_20", "drake", (*SLOPE, "--slope-degrees", "-20")),
    # The joystick's range: 16 commands over vx, vy and wz in [-1, 1], each held in 4 worlds for 10 s.
    Case("command_range", "mujoco", (), program="training.evaluation.command_range"),
)
CASE_NAMES = tuple(case.name for case in CASES)


def read_case_figures(path: Path) -> dict:
    """The figures of one suite case's file (``<name>_eval_<case>.json``); a ValueError naming the file if it is not
    a JSON object."""
    try:
        figures = json.loads(Path(path).read_text())
    except ValueError as error:
        raise ValueError(f"{path}: not a suite case's figures ({type(error).__name__}: {error})") from None
    if not isinstance(figures, dict):
        raise ValueError(f"{path}: not a suite case's figures (a {type(figures).__name__}, not an object)")
    return figures


def run_case(case: Case, policy: str) -> str:
    """The case's one JSON line (raises RuntimeError with the evaluation's own one-line error)."""
    program = case.program or {"mujoco": "training.evaluate", "drake": "paloco_drake.evaluate"}[case.simulator]
    main = importlib.import_module(program).main
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        try:
            code = main(["--policy", policy, *case.arguments, "--json"])
        except SystemExit as exit_:  # the argument parsers' one-line errors
            code = exit_.code
    if code != 0:
        lines = [line for line in stderr.getvalue().splitlines() if "error:" in line]
        raise RuntimeError(lines[-1] if lines else f"exit {code}")
    return stdout.getvalue().strip().splitlines()[-1]


def _write_atomically(path: Path, text: str) -> None:
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    with os.fdopen(handle, "w") as file:
        file.write(text)
    os.replace(temporary, path)


def main(argv: list[str] | None = None) -> int:
    parser = OneLineErrorParser(prog="python -m training.evaluation.suite", description=__doc__.splitlines()[0])
    parser.add_argument("--policy", required=True, help="a shipped policy name or a policy .pt file")
    parser.add_argument("--name", default=None, help="file name prefix (default: the policy's name)")
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument("--cases", nargs="+", choices=CASE_NAMES, default=list(CASE_NAMES), metavar="CASE")
    parser.add_argument("--force", action="store_true", help="run cases whose file exists again")
    arguments = parser.parse_args(argv)
    problem = output_folder_problem(arguments.out)
    if problem is not None:
        parser.error(f"--out {arguments.out}: {problem}")

    import torch

    from paloco_drake.policies import PolicyLoadError, load_policy
    from paloco_drake.policy.teacher import TeacherPolicy

    try:
        policy = load_policy(arguments.policy)
    except PolicyLoadError as error:
        parser.error(str(error))
    torch.set_num_threads(1)
    name = arguments.name or Path(arguments.policy).stem
    arguments.out.mkdir(parents=True, exist_ok=True)
    selected = [case for case in CASES if case.name in arguments.cases]
    for case in selected:
        path = arguments.out / f"{name}_eval_{case.name}.json"
        if case.simulator == "drake" and isinstance(policy, TeacherPolicy):
            print(f"{case.name}: skipped (a teacher; the Drake cases are for deployable policies)", file=sys.stderr)
            continue
        if path.exists() and not arguments.force:
            print(f"{case.name}: {path} exists, skipped", file=sys.stderr)
            continue
        start = time.perf_counter()
        try:
            line = run_case(case, arguments.policy)
        except RuntimeError as error:
            print(f"{case.name}: {error}", file=sys.stderr)
            return 2
        _write_atomically(path, line + "\n")
        print(f"{case.name}: {path} ({time.perf_counter() - start:.0f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
