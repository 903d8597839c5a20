"""Training curves of runs from their TensorBoard event files: ``python -m analysis.training_curves RUN [RUN ...]``.

Writes, per run, <out>/<run name>_curves.png (mean reward, linear-velocity tracking, episode length,
terrain level and force curriculum Fmax against iteration) and the numbers beside it as a CSV.
"""

from __future__ import annotations

import argparse
import csv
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


def read_scalars(run_dir: Path) -> dict[str, list[tuple[int, float]]]:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    accumulator = EventAccumulator(str(run_dir), size_guidance={"scalars": 0})
    accumulator.Reload()
    tags = set(accumulator.Tags().get("scalars", []))
    return {tag: [(event.step, event.value) for event in accumulator.Scalars(tag)] for tag in tags}


def plot_run(run_dir: Path, out_dir: Path) -> Path:
    scalars = read_scalars(run_dir)
    if not scalars:
        raise ValueError(f"{str(run_dir)!r} holds no TensorBoard scalars")
    out_dir.mkdir(parents=True, exist_ok=True)
    figure, axes = plt.subplots(len(CURVES), 1, figsize=(8, 2.2 * len(CURVES)), sharex=True)
    for ax, (tag, label) in zip(axes, CURVES):
        points = scalars.get(tag, [])
        if points:
            ax.plot([step for step, _ in points], [value for _, value in points])
        ax.set_ylabel(label, fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("PPO iteration")
    figure.suptitle(run_dir.name)
    figure.tight_layout()
    png = out_dir / f"{run_dir.name}_curves.png"
    figure.savefig(png, dpi=100)
    plt.close(figure)
    with (out_dir / f"{run_dir.name}_curves.csv").open("w", newline="") as file:
        writer = csv.writer(file)
        writer.writerow(["tag", "iteration", "value"])
        for tag, _ in CURVES:
            for step, value in scalars.get(tag, []):
                writer.writerow([tag, step, value])
    return png


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m analysis.training_curves", description=__doc__.splitlines()[0])
    parser.add_argument("runs", type=Path, nargs="+")
    parser.add_argument("--out", type=Path, default=None, help="folder for the figures (default: each run's)")
    arguments = parser.parse_args(argv)
    for run in arguments.runs:
        try:
            print(plot_run(run, arguments.out or run))
        except ValueError as error:
            print(f"error: {error}", file=sys.stderr)
            return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
