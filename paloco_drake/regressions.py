"""The behaviour regression of a deployable policy in Drake, judged over the whole window.

The policy walks 10 s at 1 m/s and takes the 16.6 N s kick at t = 4 s (the ``kick`` scenario). A run passes only if
the robot never falls (tilt and height against the local ground), never crouches (trunk above ``CROUCH_HEIGHT``),
walks within ``SPEED_TOLERANCE`` of the command over the whole walk and over its last second, sheds the kick's
lateral velocity, and keeps its yaw rate small.

The shipped policies are held to it by ``tests/test_drake_regressions.py`` (which also shows that it fails for a
policy that stands still, one that collapses in the last second, and one that turns), and a candidate policy file
by ``python -m training.evaluation.ship_check``.
"""

from __future__ import annotations

import numpy as np
import torch

from paloco_drake.evaluation import SimulationLog, build_evaluation_diagram, run_scenario
from paloco_drake.scenarios import KICK_IMPULSE, KICK_TIME, make_scenario

DURATION = 11.0
"""s: 1 s standing, 10 s walking."""
WALK_START = 1.0
"""s."""
SPEED_TOLERANCE = 0.15
"""m/s."""
CROUCH_HEIGHT = 0.25
"""m above the terrain; the shipped policies walk at 0.32-0.38 m."""
MAX_YAW_RATE = 0.1
"""rad/s, mean over the walk."""
MAX_SETTLED_LATERAL_SPEED = 0.2
"""m/s, mean trunk-frame lateral velocity over the last 2 s."""


def kick_regression_failures(log: SimulationLog) -> list[str]:
    """What is wrong with a run of the kick scenario (empty: it passes)."""
    failures = []
    if log.time[-1] < DURATION - 0.01:
        failures.append(f"the run ended at {log.time[-1]:.2f} s")
    if log.fell:
        failures.append(f"fell at {log.time[np.argmax(log.fallen)]:.2f} s")
    standing_up = log.time > 0.5
    lowest = log.trunk_height_above_ground[standing_up].min()
    if lowest < CROUCH_HEIGHT:
        failures.append(f"crouched to {lowest:.3f} m")
    walking = log.time >= WALK_START + 1.0
    last_second = log.time >= log.time[-1] - 1.0
    for name, window in (("the walk", walking), ("the last second", last_second)):
        speed = log.v_WB_B[window, 0].mean()
        if abs(speed - 1.0) > SPEED_TOLERANCE:
            failures.append(f"walked at {speed:.3f} m/s over {name}")
    yaw_rate = log.w_WB_B[walking, 2].mean()
    if abs(yaw_rate) > MAX_YAW_RATE:
        failures.append(f"turned at {yaw_rate:.3f} rad/s")
    settled = log.time >= log.time[-1] - 2.0
    lateral = log.v_WB_B[settled, 1].mean()
    if abs(lateral) > MAX_SETTLED_LATERAL_SPEED:
        failures.append(f"still moving sideways at {lateral:.3f} m/s")
    hit = (log.time >= KICK_TIME) & (log.time < KICK_TIME + 0.1)
    if not np.allclose(np.linalg.norm(log.force_W[hit], axis=1), KICK_IMPULSE / 0.1, rtol=1e-9):
        failures.append("the kick was not applied")
    return failures


def kick_run(policy: str | torch.nn.Module) -> SimulationLog:
    """The kick scenario for ``DURATION`` s with ``policy`` (a shipped name, a policy file or a module)."""
    scenario = make_scenario("kick", duration=DURATION)
    return run_scenario(build_evaluation_diagram(scenario, policy, log_period=0.02), scenario)
