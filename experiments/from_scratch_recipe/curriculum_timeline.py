"""The recipe run's milestones from its train.log: the iteration, the training time and the env steps at which each
curriculum scale, the tiles and Fmax first reach a value, and the episode figures there.

    python experiments/from_scratch_recipe/curriculum_timeline.py RUN/train.log
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

FIELDS = {
    "iteration": re.compile(r"Learning iteration (\d+)/"),
    "elapsed": re.compile(r"Time elapsed: (\d+):(\d+):(\d+)"),
    "steps": re.compile(r"Total steps: (\d+)"),
    "tracking": re.compile(r"episode/tracking_lin_vel: ([-\d.]+)"),
    "length": re.compile(r"Mean episode length: ([-\d.]+)"),
    "range_scale": re.compile(r"curriculum/actuator_range_scale: ([-\d.]+)"),
    "shaping_scale": re.compile(r"curriculum/shaping_scale: ([-\d.]+)"),
    "terrain_active": re.compile(r"curriculum/terrain_active: ([-\d.]+)"),
    "terrain_level": re.compile(r"curriculum/terrain_level: ([-\d.]+)"),
    "max_force": re.compile(r"curriculum/max_force_xy: ([-\d.]+)"),
}


def iterations(text: str) -> list[dict[str, float]]:
    records, current = [], {}
    for line in text.splitlines():
        for name, pattern in FIELDS.items():
            match = pattern.search(line)
            if not match:
                continue
            if name == "iteration":
                if current:
                    records.append(current)
                current = {"iteration": int(match.group(1))}
            elif name == "elapsed":
                hours, minutes, seconds = (int(group) for group in match.groups())
                current["minutes"] = hours * 60 + minutes + seconds / 60
            else:
                current[name] = float(match.group(1))
    if current:
        records.append(current)
    return records


def main() -> int:
    records = iterations(Path(sys.argv[1]).read_text())
    milestones = [("range_scale", v) for v in (0.2, 0.4, 0.6, 0.8, 1.0)] + [("terrain_active", 1.0)]
    milestones += [("max_force", v) for v in (20.0, 40.0, 60.0)]
    print("| milestone | iteration | training min | env steps | episode tracking | episode length |")
    print("|---|---|---|---|---|---|")
    for name, value in milestones:
        first = next((r for r in records if r.get(name, -1) >= value - 1e-9), None)
        if first is None:
            print(f"| {name} {value:g} | not reached (last iteration {records[-1]['iteration']}) | | | | |")
            continue
        print(
            f"| {name} {value:g} | {first['iteration']} | {first.get('minutes', float('nan')):.1f} | "
            f"{first.get('steps', 0):.0f} | {first.get('tracking', float('nan')):.3f} | {first.get('length', 0):.0f} |"
        )
    last = records[-1]
    print(
        f"last: iteration {last['iteration']}, {last.get('minutes', 0):.1f} min, "
        + ", ".join(
            f"{k} {last[k]:g}"
            for k in ("tracking", "range_scale", "shaping_scale", "terrain_level", "max_force")
            if k in last
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
