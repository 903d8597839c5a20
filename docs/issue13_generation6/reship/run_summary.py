"""``python docs/issue13_generation6/reship/run_summary.py RUN...``: the figures the policies README quotes for a
run folder's training, one line a run: iterations logged, their summed iteration time (collection and update, so
without start-up and the pauses between resumes), env steps, and the curricula's first and last values.

Reads the run's ``train.log`` (rsl_rl's iteration blocks, appended by every resume) and ``config.yaml``.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import yaml

_ITERATION = re.compile(r"Learning iteration (\d+)/(\d+)")
_FIGURE = re.compile(r"^\s*([A-Za-z_/ ]+?):\s+([-+0-9.eE]+)s?\s*$")


def summary(run: Path) -> str:
    for name in ("config.yaml", "train.log"):
        if not (run / name).is_file():
            raise SystemExit(f"{run}: not a run folder (no {name})")
    config = yaml.safe_load((run / "config.yaml").read_text())
    iterations: list[int] = []
    seconds = 0.0
    levels: list[float] = []
    forces: list[float] = []
    for line in (run / "train.log").read_text(errors="replace").splitlines():
        match = _ITERATION.search(line)
        if match:
            iterations.append(int(match.group(1)))
            continue
        match = _FIGURE.match(line)
        if not match:
            continue
        name, value = match.group(1).strip(), float(match.group(2))
        if name == "Iteration time":
            seconds += value
        elif name == "curriculum/terrain_level":
            levels.append(value)
        elif name == "curriculum/max_force_xy":
            forces.append(value)
    if not iterations:
        raise SystemExit(f"{run}: no iterations in train.log")
    env = config["env"]
    # The stage's own section: teacher.ppo / student / residual.ppo, whichever holds the rollout length.
    stage = config[config["stage"]]
    rollout = stage.get("num_steps_per_env") or stage["ppo"]["num_steps_per_env"]
    steps_per_iteration = env["num_envs"] * rollout
    logged = len(set(iterations))
    text = (
        f"{run}: iterations {min(iterations)}..{max(iterations)} ({logged} logged, target "
        f"{config.get('target_iterations')}), {seconds:.0f} s of iterations ({seconds / 60:.1f} min, "
        f"{seconds / logged:.1f} s each), {logged * steps_per_iteration / 1e6:.1f} M env steps"
    )
    if levels:
        text += f", terrain level {levels[0]:.2f} -> {levels[-1]:.2f} (max {max(levels):.2f})"
    if forces:
        text += f", Fmax {forces[0]:.0f} -> {forces[-1]:.0f} N"
    return text


if __name__ == "__main__":
    if len(sys.argv) < 2:
        raise SystemExit("usage: run_summary.py RUN...")
    for folder in sys.argv[1:]:
        try:
            print(summary(Path(folder)))
        except (KeyError, TypeError, AttributeError, yaml.YAMLError) as error:
            raise SystemExit(f"{folder}: config.yaml is not a run's config ({type(error).__name__}: {error})") from None
