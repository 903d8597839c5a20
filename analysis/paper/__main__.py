"""``python -m analysis.paper [--out DIR] [--quick] [NAME ...]``: the paper's tables and figures (analysis.paper)."""

from __future__ import annotations

import sys
from pathlib import Path

from paloco_drake.cli import OneLineErrorParser
from paloco_drake.parallel import TrialFailed


def main(argv: list[str] | None = None) -> int:
    from analysis.paper.pipeline import EXPERIMENTS

    parser = OneLineErrorParser(prog="python -m analysis.paper", description=__doc__.splitlines()[0])
    parser.add_argument(
        "experiments", nargs="*", metavar="NAME", help=f"any of {', '.join(EXPERIMENTS)} (default: all)"
    )
    parser.add_argument("--out", default="docs/results", help="output folder (default docs/results)")
    parser.add_argument("--quick", action="store_true", help="reduced sizes (few trials, short runs), for CI")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")
    parser.add_argument("--no-cache", action="store_true", help="recompute cells even if OUT/cache has them")
    parser.add_argument(
        "--jobs",
        type=int,
        default=None,
        metavar="N",
        help="Drake trials run in N worker processes (default: the cores this process may use); the figures do not "
        "depend on N",
    )
    arguments = parser.parse_args(argv)
    unknown = [name for name in arguments.experiments if name not in EXPERIMENTS]
    if unknown:
        parser.error(f"unknown experiment {unknown[0]!r}; choose from {', '.join(EXPERIMENTS)}")
    if arguments.jobs is not None and arguments.jobs < 1:
        parser.error(f"--jobs must be at least 1, got {arguments.jobs}")
    out = Path(arguments.out)
    if out.exists() and not out.is_dir():
        parser.error(f"--out {str(out)!r} exists and is not a folder")
    from analysis.paper.pipeline import run_experiments

    names = arguments.experiments or list(EXPERIMENTS)
    if "seeds" in names and not arguments.quick:
        from analysis.paper.seeds import SEED_EVALUATIONS, SeedFiguresError, read_seed_figures

        if SEED_EVALUATIONS.is_dir():  # refused before any experiment runs
            try:
                read_seed_figures(SEED_EVALUATIONS)
            except SeedFiguresError as error:
                parser.error(str(error))
    try:
        sections = run_experiments(
            names,
            out,
            quick=arguments.quick,
            progress=not arguments.no_progress,
            use_cache=not arguments.no_cache,
            jobs=arguments.jobs,
        )
    except TrialFailed as error:
        print(f"error: {str(error).splitlines()[0]}", file=sys.stderr)
        return 1
    for section in sections:
        print(f"{section.name}: {section.verdict} ({section.wall_s:.0f} s)")
    print(f"wrote {out / 'RESULTS.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
