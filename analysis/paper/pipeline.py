"""Runs experiments and assembles RESULTS.md."""

from __future__ import annotations

import datetime
import time
from pathlib import Path

from analysis.paper.common import FULL, QUICK, Run, Section, markdown_table


def _experiments():
    from analysis.paper.kick import kick
    from analysis.paper.latents import heatmap, tsne
    from analysis.paper.outdoor import outdoor
    from analysis.paper.residual import residual
    from analysis.paper.seeds import seeds
    from analysis.paper.sweep import sweep
    from analysis.paper.table5 import table5

    return {
        "table5": table5,
        "sweep": sweep,
        "kick": kick,
        "tsne": tsne,
        "heatmap": heatmap,
        "outdoor": outdoor,
        "residual": residual,
        "seeds": seeds,
    }


EXPERIMENTS = ("table5", "sweep", "kick", "tsne", "heatmap", "outdoor", "residual", "seeds")
"""In RESULTS.md's order; 'residual' compares MEFA and PA-LOCO on the others' results, so it runs after them;
'seeds' reads per-seed evaluations of its own (analysis.paper.seeds)."""


def run_experiments(
    names: list[str],
    out: Path,
    quick: bool = False,
    progress: bool = True,
    use_cache: bool = True,
    jobs: int | None = 1,
) -> list[Section]:
    """Runs the named experiments (in EXPERIMENTS order) into `out` and rewrites out/RESULTS.md; the Drake trials
    of table5, sweep and outdoor run in `jobs` worker processes (None: one per available core)."""
    run = Run(
        out=Path(out), sizes=QUICK if quick else FULL, quick=quick, progress=progress, use_cache=use_cache, jobs=jobs
    )
    run.out.mkdir(parents=True, exist_ok=True)
    functions = _experiments()
    sections = []
    try:
        for name in [n for n in EXPERIMENTS if n in names]:
            start = time.perf_counter()
            section = functions[name](run)
            section.wall_s = time.perf_counter() - start
            (run.out / "sections").mkdir(exist_ok=True)
            (run.out / "sections" / f"{name}.md").write_text(section.markdown(run))
            sections.append(section)
    finally:
        run.close()
    write_results(run)
    return sections


def write_results(run: Run) -> None:
    parts, verdicts = [], []
    for name in EXPERIMENTS:
        path = run.out / "sections" / f"{name}.md"
        text = path.read_text() if path.is_file() else f"## {name}\n\n_Not run into this folder yet._\n"
        parts.append(text)
        title = text.splitlines()[0].removeprefix("## ")
        verdict = text.split("**Verdict: ", 1)[1].split("**", 1)[0] if "**Verdict: " in text else "not run"
        verdicts.append([title, verdict])
    header = (
        "# PA-LOCO's experiments, regenerated\n\n"
        "Every table and figure here is made by `python -m analysis.paper --out docs/results` from the policies "
        "shipped in `paloco_drake/policies/` (`--quick`: reduced sizes, for CI); each section says which command, "
        "code version and mode made it, and how long it took. Drake runs the Go1 closed loop as "
        "`paloco_drake.evaluate` does (discrete SAP plant at 200 Hz, policy at 50 Hz); the MuJoCo numbers come "
        "from `training.evaluate`'s impact protocol. Intervals are 95 %: Wilson for rates, percentile bootstrap "
        "for means. The paper's numbers are from a real Go1 with policies trained for 6000 iterations a stage on a "
        "GPU; these policies were trained on a 2-core CPU (see `paloco_drake/policies/README.md`).\n\n"
        f"_Assembled {datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%d %H:%M UTC')}._\n\n"
    )
    summary = markdown_table(["experiment", "verdict"], verdicts)
    (run.out / "RESULTS.md").write_text(header + "## Verdicts\n\n" + summary + "\n\n" + "\n".join(parts))
