"""The paper's experiments, regenerated from the shipped policies: ``python -m analysis.paper [NAME ...]``.

Each experiment (``EXPERIMENTS``) writes its figures (PNG beside a CSV of their numbers) and tables (Markdown
and CSV) to the output folder and a section of ``RESULTS.md`` (``sections/NAME.md``); ``RESULTS.md`` is
put together from the sections present, in order. ``--quick`` runs every experiment at reduced sizes
(``common.QUICK``) for CI. Finished cells are cached under ``OUT/cache`` per code version, so a stopped run
resumes where it stopped.
"""

from analysis.paper.pipeline import EXPERIMENTS, run_experiments

__all__ = ["EXPERIMENTS", "run_experiments"]
