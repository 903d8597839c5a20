"""Figures of a closed-loop run."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from paloco_drake.evaluation import SimulationLog  # noqa: E402
from paloco_drake.models.go1 import constants  # noqa: E402


def plot_simulation_log(log: SimulationLog, path: str | Path, title: str = "") -> None:
    """Trunk velocity against the command, trunk height, applied force and the foot contact pattern."""
    figure, axes = plt.subplots(4, 1, figsize=(10, 11), sharex=True)
    t = log.time

    ax = axes[0]
    ax.plot(t, log.v_WB_B[:, 0], label="v_x (trunk frame)", color="tab:blue")
    ax.plot(t, log.v_WB_B[:, 1], label="v_y (trunk frame)", color="tab:orange")
    ax.plot(t, log.w_WB_B[:, 2], label="w_z", color="tab:green")
    ax.plot(t, log.command[:, 0], "--", color="tab:blue", label="command v_x")
    ax.plot(t, log.command[:, 1], "--", color="tab:orange", label="command v_y")
    ax.plot(t, log.command[:, 2], "--", color="tab:green", label="command w_z")
    ax.set_ylabel("velocity (m/s, rad/s)")
    ax.legend(loc="upper right", ncol=3, fontsize=8)
    ax.grid(True, alpha=0.3)

    ax = axes[1]
    ax.plot(t, log.trunk_height, color="black", label="trunk height")
    ax.axhline(constants.NOMINAL_TRUNK_HEIGHT, linestyle=":", color="gray", label="nominal")
    ax.set_ylabel("height (m)")
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(True, alpha=0.3)

    ax = axes[2]
    for k, (axis, color) in enumerate(zip("xyz", ("tab:red", "tab:purple", "tab:brown"))):
        ax.plot(t, log.force_W[:, k], color=color, label=f"F_{axis} (world)")
    ax.set_ylabel("applied force (N)")
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(True, alpha=0.3)

    ax = axes[3]
    dt = np.median(np.diff(t)) if len(t) > 1 else 0.0
    for k in range(constants.NUM_LEGS):
        in_contact = log.foot_contact[:, k] > 0.5
        ax.broken_barh(_runs(t, in_contact, dt), (k - 0.4, 0.8), color="tab:gray")
    ax.set_yticks(range(constants.NUM_LEGS), constants.LEG_NAMES)
    ax.set_ylim(-0.6, constants.NUM_LEGS - 0.4)
    ax.set_ylabel("foot in contact")
    ax.set_xlabel("time (s)")
    ax.grid(True, axis="x", alpha=0.3)

    if title:
        figure.suptitle(title)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def _runs(t: np.ndarray, flags: np.ndarray, dt: float) -> list[tuple[float, float]]:
    """(start, width) of each run of True in flags."""
    runs, start = [], None
    for time, flag in zip(t, flags):
        if flag and start is None:
            start = time
        elif not flag and start is not None:
            runs.append((start, time - start))
            start = None
    if start is not None:
        runs.append((start, t[-1] - start + dt))
    return runs
