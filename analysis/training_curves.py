"""Training curves of runs from their TensorBoard event files: ``python -m analysis.training_curves RUN [RUN ...]``.

Writes, per run, <out>/<run name>_curves.png (mean reward, linear-velocity tracking, episode length,
terrain level and force curriculum Fmax against iteration; for a student run also the action and latent
imitation losses) and the numbers beside it as a CSV. A run started with ``--init-from`` another run's
checkpoint is drawn with that run's history before it (and that run's own source's, as far back as the folders are
there), with a dashed line where each fine-tune began.

The scalars come from the run's TensorBoard event files, or where it has none (a run folder carried in git keeps
only its config, newest checkpoint and ``train.log``) from the report rsl_rl prints each iteration into
``train.log`` (LOG_NAMES: the printed name of each curve's tag). An iteration printed twice (a run resumed from a
checkpoint older than its last printed iteration) takes the later value, as the resumed run's events do.
"""

from __future__ import annotations

import argparse
import csv
import re
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

CURVES = (
    ("Train/mean_reward", "mean episode reward"),
    ("episode/tracking_lin_vel", "episode velocity tracking (0..1)"),
    ("Train/mean_episode_length", "mean episode length (steps)"),
    ("curriculum/terrain_level", "mean terrain level"),
    ("curriculum/max_force_xy", "force curriculum Fmax (N)"),
)
STUDENT_CURVES = (
    ("Loss/behavior", "action MSE (student vs teacher)"),
    ("Loss/latent", "latent MSE (student vs teacher)"),
)


LOG_NAMES = {
    "Train/mean_reward": "Mean reward",
    "episode/tracking_lin_vel": "episode/tracking_lin_vel",
    "Train/mean_episode_length": "Mean episode length",
    "curriculum/terrain_level": "curriculum/terrain_level",
    "curriculum/max_force_xy": "curriculum/max_force_xy",
    "Loss/behavior": "Mean behavior loss",
    "Loss/latent": "Mean latent loss",
}
"""Each curve's tag -> its name in rsl_rl's printed report (``<name>: <value>`` lines under ``Learning iteration``)."""
ITERATION_LINE = re.compile(r"Learning iteration (\d+)/\d+")
VALUE_LINE = re.compile(r"^\s*(.+?):\s+(\S+)\s*$")


def read_log_scalars(train_log: Path) -> dict[str, list[tuple[int, float]]]:
    """The curves' tags from rsl_rl's printed report in `train_log`, by iteration (the later of a repeated one)."""
    tags = {name: tag for tag, name in LOG_NAMES.items()}
    values: dict[str, dict[int, float]] = {}
    iteration = None
    for line in train_log.read_text(errors="replace").splitlines():
        match = ITERATION_LINE.search(line)
        if match:
            iteration = int(match.group(1))
            continue
        match = VALUE_LINE.match(line)
        if iteration is None or match is None or match.group(1) not in tags:
            continue
        try:
            value = float(match.group(2))
        except ValueError:
            continue
        values.setdefault(tags[match.group(1)], {})[iteration] = value
    return {tag: sorted(points.items()) for tag, points in values.items()}


def read_scalars(run_dir: Path, from_log: bool = False) -> dict[str, list[tuple[int, float]]]:
    """The run's TensorBoard scalars, or with `from_log` or without event files the curves' tags from its
    train.log."""
    has_events = any(run_dir.glob("events.out.tfevents.*"))
    if from_log and not (run_dir / "train.log").is_file():
        raise ValueError(f"{str(run_dir)!r} holds no train.log to read (--from-log)")
    if (from_log or not has_events) and (run_dir / "train.log").is_file():
        return read_log_scalars(run_dir / "train.log")
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    accumulator = EventAccumulator(str(run_dir), size_guidance={"scalars": 0})
    accumulator.Reload()
    tags = set(accumulator.Tags().get("scalars", []))
    return {tag: [(event.step, event.value) for event in accumulator.Scalars(tag)] for tag in tags}


def _init_from_run(run_dir: Path) -> tuple[Path, int] | None:
    """(source run folder, first iteration of this run) of a run made with --init-from a run's checkpoint; None for
    a new run, a fine-tune from a policy file, or a source whose folder or checkpoint is no longer there."""
    import yaml

    from training.stages.checkpoints import CheckpointError, load_checkpoint

    config_file = run_dir / "config.yaml"
    if not config_file.is_file():
        return None
    try:
        saved = yaml.safe_load(config_file.read_text())
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f" (line {mark.line + 1})" if mark is not None else ""
        raise ValueError(f"{str(config_file)!r} is not valid YAML{where}") from None
    if not isinstance(saved, dict):
        raise ValueError(f"{str(config_file)!r} holds no run config (a mapping of keys)")
    init_from = saved.get("init_from")
    # A fine-tune from a policy file records its critic warm-up; one from a run's checkpoint records None.
    if not init_from or saved.get("critic_warmup_iterations") is not None:
        return None
    source = Path(init_from).parent
    if not (source / "config.yaml").is_file():
        return None
    try:
        return source, int(load_checkpoint(Path(init_from))["completed_iterations"])
    except CheckpointError:
        return None


Scalars = dict[str, list[tuple[int, float]]]
"""TensorBoard tag -> (iteration, value) points."""


def run_scalars(
    run_dir: Path, seen: frozenset[Path] = frozenset(), from_log: bool = False
) -> tuple[Scalars, list[int]]:
    """The run's scalars joined with those of the runs it was fine-tuned from (--init-from a run's checkpoint, as far
    back as their folders are there), each before the next one's first iteration; and those first iterations."""
    scalars = read_scalars(run_dir, from_log)
    source = _init_from_run(run_dir)
    if source is None or source[0].resolve() in seen:
        return scalars, []
    source_dir, start = source
    earlier, starts = run_scalars(source_dir, seen | {run_dir.resolve()}, from_log)
    merged = {
        tag: [point for point in earlier.get(tag, []) if point[0] < start] + scalars.get(tag, [])
        for tag in set(earlier) | set(scalars)
    }
    return merged, [*starts, start]


def plot_run(run_dir: Path, out_dir: Path, name: str | None = None, from_log: bool = False) -> Path:
    """Writes <out_dir>/<name>_curves.png and .csv (name: the run folder's, by default); returns the PNG's path."""
    scalars, fine_tune_starts = run_scalars(run_dir, from_log=from_log)
    if not scalars:
        raise ValueError(f"{str(run_dir)!r} holds no TensorBoard scalars and no rsl_rl report in a train.log")
    name = name or run_dir.name
    out_dir.mkdir(parents=True, exist_ok=True)
    curves = CURVES + (STUDENT_CURVES if "Loss/latent" in scalars else ())
    figure, axes = plt.subplots(len(curves), 1, figsize=(8, 2.2 * len(curves)), sharex=True)
    for ax, (tag, label) in zip(axes, curves):
        points = scalars.get(tag, [])
        if points:
            ax.plot([step for step, _ in points], [value for _, value in points])
        for start in fine_tune_starts:
            ax.axvline(start, color="k", linestyle="--", linewidth=0.8)
        ax.set_ylabel(label, fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("iteration")
    starts = ", ".join(str(start) for start in fine_tune_starts)
    title = f"{name} (fine-tuned at iteration {starts})" if fine_tune_starts else name
    figure.suptitle(title)
    figure.tight_layout()
    png = out_dir / f"{name}_curves.png"
    figure.savefig(png, dpi=100)
    plt.close(figure)
    with (out_dir / f"{name}_curves.csv").open("w", newline="") as file:
        writer = csv.writer(file)
        writer.writerow(["tag", "iteration", "value"])
        for tag, _ in curves:
            for step, value in scalars.get(tag, []):
                writer.writerow([tag, step, value])
    return png


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m analysis.training_curves", description=__doc__.splitlines()[0])
    parser.add_argument("runs", type=Path, nargs="+")
    parser.add_argument("--out", type=Path, default=None, help="folder for the figures (default: each run's)")
    parser.add_argument(
        "--name-with-parent",
        action="store_true",
        help="name each figure <parent>_<run> (e.g. paloco_seed0_teacher for a pipeline line's stage folders)",
    )
    parser.add_argument(
        "--from-log", action="store_true", help="read each run's train.log even where it has event files"
    )
    arguments = parser.parse_args(argv)
    missing = [str(run) for run in arguments.runs if not run.is_dir()]
    if missing:
        print(f"error: not a run folder: {', '.join(missing)}", file=sys.stderr)
        return 2
    for run in arguments.runs:
        try:
            name = f"{run.resolve().parent.name}_{run.resolve().name}" if arguments.name_with_parent else None
            print(plot_run(run, arguments.out or run, name, arguments.from_log))
        except ValueError as error:
            print(f"error: {error}", file=sys.stderr)
            return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
