"""``python -m training.evaluation.ship_check --policy FILE --name NAME [--suite DIR]``: may this policy file ship as
NAME? It runs the regressions that hold the shipped policies (``tests/test_shipped_policies.py``,
``tests/test_drake_regressions.py``) on the file, and for ``paloco`` also reads the targets it was resolved against
from its suite's files in DIR (``training.evaluation.suite --name paloco --out DIR``: damped joints, Drake's 5 cm
stairs with the heading held).

The checks, each passed or failed with what is wrong:
- ``walk``: 16 worlds, 6 s at 1 m/s in MuJoCo (no fall, speed, trunk height, yaw rate, drift, duty factors);
- ``damped_walk``: the same on joints at damping 2 + friction 0.2;
- ``hits``: 16 lateral 16.6 N s hits in MuJoCo (success rate >= 0.8; the shipped `paloco`'s regression, run for
  every deployable policy);
- ``drake_kick``: Drake's kick scenario (walks 10 s at 1 m/s, a 16.6 N s kick at 4 s);
- ``suite`` (paloco): survival >= 95 %, >= 0.85 m/s and >= 90 % of the flat speed on damped joints; 9 of 10 up
  Drake's 5 cm stairs with the heading held.

Exit status 0 when every check passes, 1 when one fails, 2 on bad input (before any run: a policy that cannot ship
as NAME, suite files that are missing, of another policy or malformed). The controlled replication ships a line's
seed only if this passes (``experiments/controlled_replication/README.md``).
"""

from __future__ import annotations

import sys
from pathlib import Path

from paloco_drake.cli import OneLineErrorParser

DEPLOYABLE_NAMES = ("robust", "sefa", "mefa", "paloco")
"""paloco_drake.policies.DEPLOYABLE_POLICIES, without importing torch to parse the arguments (tested equal)."""


def _arguments(argv):
    parser = OneLineErrorParser(prog="python -m training.evaluation.ship_check", description=__doc__.splitlines()[0])
    parser.add_argument("--policy", required=True, help="a deployable policy file (.pt) or a shipped policy's name")
    parser.add_argument("--name", required=True, choices=DEPLOYABLE_NAMES, help="the name it would ship as")
    parser.add_argument("--suite", type=Path, help="the folder of its suite's files (needed for paloco)")
    parser.add_argument("--json", action="store_true", help="print one JSON line instead of a line per check")
    arguments = parser.parse_args(argv)
    from training.evaluation.regressions import SUITE_CRITERIA_POLICIES

    if arguments.name in SUITE_CRITERIA_POLICIES and arguments.suite is None:
        parser.error(f"--name {arguments.name} needs --suite DIR (its targets are read from the suite's files)")
    if arguments.suite is not None and not arguments.suite.is_dir():
        parser.error(f"--suite {str(arguments.suite)!r} is not a folder")
    return arguments


def ship_checks(policy, suite: dict[str, dict] | None) -> dict[str, list[str]]:
    """Each check's failures (an empty list: passed), in the order of the module's docstring. A run whose policy
    gives a non-finite action fails its check with that message."""
    from paloco_drake.regressions import kick_regression_failures, kick_run
    from training.evaluation import regressions
    from training.evaluation.protocols import NonFiniteError

    runs = {
        "walk": lambda: regressions.walking_failures(regressions.walk(policy)),
        "damped_walk": lambda: regressions.damped_walking_failures(regressions.walk_on_damped_joints(policy)),
        "hits": lambda: regressions.hit_failures(regressions.hits(policy)),
        "drake_kick": lambda: kick_regression_failures(kick_run(policy)),
    }
    checks = {}
    for check, run in runs.items():
        try:
            checks[check] = run()
        except NonFiniteError as error:
            checks[check] = [str(error)]
    if suite is not None:
        checks["suite"] = regressions.suite_failures(suite)
    return checks


def kind_problem(policy, name: str) -> str | None:
    """Why `policy` cannot ship as `name` (None: it can): paloco is a residual policy, the others are students."""
    from paloco_drake.policy.student import ResidualPolicy, StudentPolicy
    from paloco_drake.policy.teacher import TeacherPolicy

    if isinstance(policy, TeacherPolicy):
        return "a teacher (it reads privileged inputs)"
    wanted = ResidualPolicy if name == "paloco" else StudentPolicy
    if type(policy) is not wanted:
        article = "a residual policy (a student with R)" if name == "paloco" else "a student"
        return f"{name} is {article}, and this is a {type(policy).__name__}"
    return None


def main(argv: list[str] | None = None) -> int:
    arguments = _arguments(argv)
    import torch

    from paloco_drake.policies import PolicyLoadError, load_policy
    from training.evaluation.protocols import json_line
    from training.evaluation.regressions import SUITE_CRITERIA_POLICIES, SuiteFilesError, read_suite_files

    try:
        policy = load_policy(arguments.policy)
        suite = None
        if arguments.name in SUITE_CRITERIA_POLICIES:
            suite = read_suite_files(arguments.suite, arguments.name, arguments.policy)
    except (PolicyLoadError, SuiteFilesError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    problem = kind_problem(policy, arguments.name)
    if problem is not None:
        print(f"error: {arguments.policy!r} cannot ship as {arguments.name}: {problem}", file=sys.stderr)
        return 2
    torch.set_num_threads(1)  # a policy call on this 2-core machine is much slower with two threads beside training
    checks = ship_checks(policy, suite)
    passed = all(not failures for failures in checks.values())
    if arguments.json:
        print(json_line({"policy": arguments.policy, "name": arguments.name, "passed": passed, "checks": checks}))
    else:
        for check, failures in checks.items():
            print(f"{check:>12}: {'passed' if not failures else 'FAILED: ' + '; '.join(failures)}")
        print(f"{arguments.policy} {'may' if passed else 'may not'} ship as {arguments.name}")
    return 0 if passed else 1


if __name__ == "__main__":
    sys.exit(main())
