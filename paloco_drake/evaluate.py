"""``python -m paloco_drake.evaluate``: the Drake evaluation protocol, figures comparable with ``training.evaluate``.

Every trial is one closed-loop Drake run: the Go1 stands for 1 s, then walks at the command (default
1 m/s forward). Protocols:

- ``walk``: no disturbance; trials start walking at different times within 1 s (gait phase only: the
  Drake simulation has no noise, so trials differ in timing alone).
- ``lateral_impulse --impulse NS``: the impact protocol of ``training.evaluate``: after 3 s of walking,
  at a time uniform in [0, 1) s later per trial (hits at every gait phase), a 0.1 s pulse of NS / 0.1 N
  along the trunk's horizontal +y axis (from the robot's right, pushing it left).
- ``pendulum --pendulum-mass KG``: the physical pendulum of ``paloco_drake.pendulum`` strikes the trunk's
  right side; its release is timed so that the bob reaches the bottom of its swing at the trial's hit time
  (drawn as for the impulse). The delivered impulse is measured from the contact forces.
- ``constant_force --force FX FY FZ --force-window T0 T1``: a constant force (N, world frame) for
  T0 <= t - s < T1 of walking time, where each trial's shift s is uniform in [0, 1) s.

Figures, as ``paloco_drake.metrics.impact_trial_metrics`` defines them (the same functions as
``training.evaluate``): success (no fall within 5 s after the hit; for ``walk``, none in the whole run),
LO (m, largest lateral excursion along the push direction, fixed at the hit), RT (s), HO (m, trunk
height above the terrain under it: a fall is judged against the local ground, as in ``simulate``).
``mean_forward_velocity`` (m/s, v_WB_B x) and ``mean_yaw_rate`` (rad/s) are taken over the upright
samples from 1 s after walking starts to the end. Samples are at the policy rate (20 ms), as in training.
Same seed, same numbers.

Terrains: ``flat``; ``slope`` (``--slope-degrees``, default 5, negative downhill; the whole ground tilted along
the walk); ``stairs`` (10 steps of ``--step-height`` m, default 0.05, 0.30 m treads from x = 2.5 m, then a
platform, all 4 m wide), where a trial also reports ``reached_top`` (upright at the end, the trunk 0.5 m past
the last step and over the platform, not beside it) and the summary ``reached_top_rate``. ``--hold-heading``
steers the yaw-rate command back to the start heading (legged_gym's heading command,
``paloco_drake.systems.heading_hold``; the command's wz must be 0), as an operator would: under an open-loop
command a yaw bias or a turn taken on a step carries the robot off the stairs' side. ``--joint-damping NMS`` gives
the thigh and calf joints viscous damping (the abduction joints half), as ``training.evaluate --joint-damping``
does in MuJoCo; Drake has no dry joint friction.
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import sys
import time
from dataclasses import dataclass

import numpy as np

from paloco_drake.cli import (
    MAX_JOINT_DAMPING,
    OneLineErrorParser,
    add_go1_model_arguments,
    go1_model_from_arguments,
    policy_problem,
)
from paloco_drake.metrics import LATERAL_OFFSET_PARTS, wilson_interval

PROTOCOLS = ("walk", "lateral_impulse", "pendulum", "constant_force")
TERRAINS = ("flat", "slope", "stairs")
SLOPE_DEGREES = 5.0
"""degrees; the ``slope`` terrain's default incline, uphill towards +x (``--slope-degrees``, negative: downhill)."""
MAX_SLOPE_DEGREES = 30.0
STAIR_STEP_HEIGHT = 0.05
"""m; the ``stairs`` terrain's default step height (``--step-height``)."""
STAIR_TREAD = 0.30
"""m; tread depth of every step."""
STAIR_COUNT = 10
STAIR_START_X = 2.5
"""m; the first step's front edge, reached about 1.5 s into the walk (before the earliest hit). The stairs end
in a 30 m platform at the top."""
STAIR_WIDTH = 4.0
"""m; the steps and the top platform, centred on y = 0."""
MAX_STEP_HEIGHT = 0.25
REACHED_TOP_MARGIN = 0.5
"""m; a stairs trial reached the top if its trunk ends this far beyond the last step's back edge, upright."""


def stairs_terrain(step_height: float = STAIR_STEP_HEIGHT):
    from paloco_drake.scene import SceneTerrain, TerrainBox, stairs

    steps = stairs(step_height, STAIR_TREAD, STAIR_COUNT, start_x=STAIR_START_X, width=STAIR_WIDTH)
    top = STAIR_COUNT * step_height
    platform_start = STAIR_START_X + STAIR_COUNT * STAIR_TREAD
    platform = TerrainBox("platform", (30.0, STAIR_WIDTH, top), (platform_start + 15.0, 0.0, top / 2.0))
    return SceneTerrain(boxes=(*steps, platform))


def stairs_end_x() -> float:
    """m; the back edge of the last step, where the top platform starts."""
    return STAIR_START_X + STAIR_COUNT * STAIR_TREAD


def reached_stairs_top(fell: bool, p_WB_final: np.ndarray) -> bool:
    """Whether a stairs trial ended upright on the top platform: the trunk REACHED_TOP_MARGIN past the last step
    and within the platform's width (a robot that walked off the side and along the ground beside it has not)."""
    x, y = float(p_WB_final[0]), float(p_WB_final[1])
    return (not fell) and x > stairs_end_x() + REACHED_TOP_MARGIN and abs(y) < 0.5 * STAIR_WIDTH


STAND_S = 1.0
"""s of standing before the command starts."""
SETTLE_S = 3.0
"""s of walking before the earliest hit (training.evaluate's IMPACT_SETTLE_S)."""
HIT_SPREAD_S = 1.0
"""s over which the hit times are spread (uniformly) after the settling period."""
PULSE_S = 0.1
"""s; the impulse protocol's pulse."""
OUTCOME_S = 5.0
"""s after the hit within which a fall counts as a failure."""
SAMPLE_PERIOD = 0.02
"""s; the log period (the policy rate, training.evaluate's dt)."""
VELOCITY_FROM_S = 1.0
"""s after walking starts from which mean_forward_velocity and mean_yaw_rate are taken."""
MAX_IMPULSE = 100.0
"""N s; larger lateral impulses are refused (the paper's largest is 35 N s)."""
MAX_FORCE = 500.0
"""N; larger constant-force components are refused."""
MAX_TRIALS = 1000
MAX_JOBS = 256


@dataclass(frozen=True)
class Protocol:
    """One evaluation protocol with its parameters (checked on construction)."""

    name: str
    impulse: float | None = None
    pendulum_mass: float | None = None
    force: tuple[float, float, float] | None = None
    force_window: tuple[float, float] | None = None
    terrain: str = "flat"
    command: tuple[float, float, float] = (1.0, 0.0, 0.0)
    step_height: float | None = None
    """m; stairs only (None: STAIR_STEP_HEIGHT)."""
    slope_degrees: float | None = None
    """degrees; slope only, uphill towards +x when positive (None: SLOPE_DEGREES)."""
    joint_damping: float = 0.0
    """N m s/rad on the thigh and calf joints, abduction at constants.ABDUCTION_DAMPING_FACTOR of it (Scenario)."""
    hold_heading: bool = False
    """Steer wz back to the start heading (Scenario.heading_hold_gain, legged_gym's gain); the command's wz is 0."""
    go1_model: object = None
    """A paloco_drake.go1_model.Go1ModelFile to load instead of the project's go1.xml (None)."""

    def __post_init__(self) -> None:
        from paloco_drake.pendulum import PendulumConfig
        from paloco_drake.scenarios import check_command

        needs = {"lateral_impulse": "impulse", "pendulum": "pendulum_mass", "constant_force": "force"}
        if self.name not in PROTOCOLS:
            raise ValueError(f"unknown protocol {self.name!r}; choose one of {', '.join(PROTOCOLS)}")
        options = {"impulse": self.impulse, "pendulum_mass": self.pendulum_mass, "force": self.force}
        flags = {"impulse": "--impulse", "pendulum_mass": "--pendulum-mass", "force": "--force"}
        for option, value in options.items():
            if value is not None and needs.get(self.name) != option:
                raise ValueError(f"the {self.name} protocol takes no {flags[option]}")
        if self.name in needs and options[needs[self.name]] is None:
            raise ValueError(f"the {self.name} protocol needs {flags[needs[self.name]]}")
        if (self.force_window is not None) != (self.name == "constant_force"):
            raise ValueError("--force-window goes with the constant_force protocol, which needs it")
        if self.terrain not in TERRAINS:
            raise ValueError(f"unknown terrain {self.terrain!r}; choose one of {', '.join(TERRAINS)}")
        check_command(self.command)
        if self.hold_heading and self.command[2] != 0.0:
            raise ValueError("--hold-heading steers the yaw rate itself: give --command VX VY 0")
        if self.step_height is not None:
            if self.terrain != "stairs":
                raise ValueError("--step-height goes with --terrain stairs")
            if not (math.isfinite(self.step_height) and 0.0 < self.step_height <= MAX_STEP_HEIGHT):
                raise ValueError(f"--step-height {self.step_height} m is outside (0, {MAX_STEP_HEIGHT}]")
        if self.slope_degrees is not None:
            if self.terrain != "slope":
                raise ValueError("--slope-degrees goes with --terrain slope")
            if not (math.isfinite(self.slope_degrees) and abs(self.slope_degrees) <= MAX_SLOPE_DEGREES):
                raise ValueError(
                    f"--slope-degrees {self.slope_degrees} is outside [-{MAX_SLOPE_DEGREES}, {MAX_SLOPE_DEGREES}]"
                )
        if not (math.isfinite(self.joint_damping) and 0.0 <= self.joint_damping <= MAX_JOINT_DAMPING):
            raise ValueError(f"--joint-damping {self.joint_damping} N m s/rad is outside [0, {MAX_JOINT_DAMPING}]")
        if self.impulse is not None and not (math.isfinite(self.impulse) and 0.0 <= self.impulse <= MAX_IMPULSE):
            raise ValueError(f"--impulse {self.impulse} N s is outside [0, {MAX_IMPULSE}]")
        if self.pendulum_mass is not None:
            PendulumConfig(bob_mass=self.pendulum_mass)  # raises with the reason
        if self.force is not None and not all(math.isfinite(f) and abs(f) <= MAX_FORCE for f in self.force):
            raise ValueError(f"--force {list(self.force)} N: each component must be finite and within +-{MAX_FORCE}")
        if self.force_window is not None:
            start, end = self.force_window
            if not (math.isfinite(start) and math.isfinite(end) and 0.0 <= start < end <= 60.0):
                raise ValueError(f"--force-window {start} {end}: need 0 <= T0 < T1 <= 60 s of walking time")


def hit_times(protocol: Protocol, trials: int, seed: int) -> np.ndarray:
    """s; per trial, the time of the hit (or of the walk's start shift, for walk and constant_force)."""
    rng = np.random.default_rng(seed)
    shifts = rng.uniform(0.0, HIT_SPREAD_S, trials)
    if protocol.name in ("lateral_impulse", "pendulum"):
        return STAND_S + SETTLE_S + shifts
    return shifts


def trial_scenario(protocol: Protocol, hit_time: float):
    """The Scenario of one trial."""
    from paloco_drake.pendulum import PendulumConfig
    from paloco_drake.scenarios import ForceWindow, PendulumStrike, Scenario
    from paloco_drake.scene import SceneTerrain
    from paloco_drake.systems.heading_hold import HEADING_HOLD_GAIN

    if protocol.terrain == "stairs":
        terrain = stairs_terrain(protocol.step_height if protocol.step_height is not None else STAIR_STEP_HEIGHT)
    elif protocol.terrain == "slope":
        degrees = protocol.slope_degrees if protocol.slope_degrees is not None else SLOPE_DEGREES
        terrain = SceneTerrain(ground_pitch=math.radians(degrees))
    else:
        terrain = SceneTerrain()
    vx, vy, wz = protocol.command
    name, windows, pendulum = protocol.name, (), None
    if protocol.name == "walk":
        start = STAND_S + hit_time
        duration = start + 2.0 * OUTCOME_S
        schedule = ((0.0, 0.0, 0.0, 0.0), (start, vx, vy, wz))
    else:
        schedule = ((0.0, 0.0, 0.0, 0.0), (STAND_S, vx, vy, wz))
        if protocol.name == "constant_force":
            start, end = (STAND_S + hit_time + t for t in protocol.force_window)
            windows = (ForceWindow(start, end - start, tuple(float(f) for f in protocol.force), "world"),)
            duration = end + OUTCOME_S
        else:
            duration = hit_time + OUTCOME_S + 0.1
            if protocol.name == "lateral_impulse":
                windows = (ForceWindow.from_impulse(hit_time, PULSE_S, (0.0, protocol.impulse, 0.0), "heading"),)
            else:
                pendulum = PendulumStrike(hit_time, PendulumConfig(bob_mass=protocol.pendulum_mass))
    return Scenario(
        name,
        f"{name} trial",
        duration,
        command_schedule=schedule,
        force_windows=windows,
        terrain=terrain,
        pendulum=pendulum,
        joint_damping=protocol.joint_damping,
        heading_hold_gain=HEADING_HOLD_GAIN if protocol.hold_heading else None,
    )


def hit_figures(log, hit_time: float, pulse: float) -> tuple[dict, np.ndarray]:
    """(figures, push direction) of a hit at `hit_time` (s, on the log's clock) lasting `pulse` (s): success,
    lateral_offset (m), recovery_time (s), height_offset (m), and LO's parts lateral_slide (m) and heading_change
    (rad) as paloco_drake.metrics defines them, with LO along
    the trunk's horizontal +y at the hit, fixed in the world from then on (as training.evaluate); the push
    direction as a (2,) world-frame unit vector."""
    from paloco_drake.metrics import RecoveryTolerances, impact_trial_metrics
    from paloco_drake.rotations import yaw_from_quaternion

    hit_index = int(round(hit_time / SAMPLE_PERIOD))
    yaw = float(yaw_from_quaternion(log.quaternion_WB[hit_index]))
    push_direction_W = np.array([-np.sin(yaw), np.cos(yaw)])
    lateral_position = log.p_WB[:, :2] @ push_direction_W
    figures = impact_trial_metrics(
        lateral_position[:, None],
        log.v_WB_B[:, 1][:, None],
        log.trunk_height_above_ground[:, None],
        log.fallen[:, None],
        np.array([hit_index]),
        SAMPLE_PERIOD,
        pulse_duration=pulse,
        outcome_window=OUTCOME_S,
        tolerances=RecoveryTolerances(),
        # The push is along the trunk's +y at the hit (its left), so the yaw itself turns + toward it.
        heading=np.asarray(yaw_from_quaternion(log.quaternion_WB), dtype=float)[:, None],
    )
    return {name: (bool(v[0]) if name == "success" else float(v[0])) for name, v in figures.items()}, push_direction_W


def run_trial(policy_module, protocol: Protocol, hit_time: float) -> dict:
    """One trial: the run, its log resampled at SAMPLE_PERIOD, and its figures."""
    from paloco_drake.evaluation import build_evaluation_diagram, needs_sampled_output_ports, run_scenario
    from paloco_drake.scene import PlantConfig

    scenario = trial_scenario(protocol, hit_time)
    plant_config = None
    if protocol.go1_model is not None:
        plant_config = PlantConfig(
            go1_model=protocol.go1_model, sampled_output_ports=needs_sampled_output_ports(policy_module)
        )
    evaluation = build_evaluation_diagram(scenario, policy_module, plant_config, log_period=SAMPLE_PERIOD)
    log = run_scenario(evaluation, scenario)
    if not (np.all(np.isfinite(log.p_WB)) and np.all(np.isfinite(log.quaternion_WB))):
        raise RuntimeError(f"the {protocol.name} trial at {hit_time:.3f} s produced a non-finite robot state")
    walk_start = STAND_S + (hit_time if protocol.name == "walk" else 0.0)
    fallen = log.fallen
    upright_walking = (log.time >= walk_start + VELOCITY_FROM_S) & ~fallen
    trial = {
        "hit_time": float(hit_time),
        "mean_forward_velocity": float(log.v_WB_B[upright_walking, 0].mean()) if upright_walking.any() else math.nan,
        "mean_yaw_rate": float(log.w_WB_B[upright_walking, 2].mean()) if upright_walking.any() else math.nan,
        "fell": bool(fallen.any()),
        "final_x": float(log.p_WB[-1, 0]),
    }
    if protocol.terrain == "stairs":
        trial["final_y"] = float(log.p_WB[-1, 1])
        trial["reached_top"] = reached_stairs_top(trial["fell"], log.p_WB[-1])
    if protocol.name == "walk":
        trial["success"] = not trial["fell"]
        return trial
    if protocol.name == "constant_force":
        hit, pulse = walk_start + protocol.force_window[0], protocol.force_window[1] - protocol.force_window[0]
    else:
        hit, pulse = hit_time, PULSE_S
    figures, push_direction_W = hit_figures(log, hit, pulse)
    trial.update(figures)
    if log.pendulum is not None:
        total, strike = log.pendulum.delivered_impulse_W, log.pendulum.first_strike_impulse_W
        trial["delivered_impulse"] = float(total[:2] @ push_direction_W)
        trial["delivered_impulse_W"] = [float(value) for value in total]
        trial["first_strike_impulse"] = float(strike[:2] @ push_direction_W)
        # Where the bob struck: a low-standing robot's thighs may be in its path before the trunk's side, and a
        # strike on a thigh from above also pushes the robot down (the protocol aims at the trunk).
        trial["first_strike_trunk_impulse"] = float(log.pendulum.first_strike_trunk_impulse_W[:2] @ push_direction_W)
        trial["first_strike_vertical_impulse"] = float(strike[2])
        trial["first_strike_on_trunk"] = bool(
            trial["first_strike_trunk_impulse"] >= 0.5 * trial["first_strike_impulse"]
        )
        trial["contact_start_time"] = log.pendulum.contact_start_time
    return trial


@functools.lru_cache(maxsize=4)
def cached_policy(policy: str):
    """A policy module loaded once per process for all the trials it runs (a worker's, or this process's)."""
    from paloco_drake.policies import load_policy

    return load_policy(policy)


def run_trial_of_policy(policy: str, protocol: Protocol, hit_time: float) -> dict:
    """run_trial with the policy given by name or path: what a worker process runs (paloco_drake.parallel)."""
    return run_trial(cached_policy(policy), protocol, hit_time)


def evaluate(
    policy: str, protocol: Protocol, trials: int, seed: int, show_progress: bool = False, jobs: int | None = 1
) -> dict:
    """The protocol's figures over `trials` trials (module docstring), run in `jobs` processes (None: one per
    core); the per-trial figures do not depend on `jobs`."""
    from paloco_drake.metrics import impact_summary
    from paloco_drake.parallel import TrialPool, available_cores

    times = [float(hit_time) for hit_time in hit_times(protocol, trials, seed)]
    clock = time.perf_counter()
    finished = 0

    def report(k: int, trial: dict) -> None:
        nonlocal finished
        finished += 1
        if show_progress:
            elapsed = time.perf_counter() - clock
            print(
                f"\r{protocol.name}: trial {finished}/{trials}, {elapsed / finished:.1f} s a trial, "
                f"ETA {elapsed / finished * (trials - finished):.0f} s",
                end="" if finished < trials else "\n",
                file=sys.stderr,
                flush=True,
            )

    time_name = "hit" if protocol.name in ("lateral_impulse", "pendulum") else "walk shift"

    def describe(k: int) -> str:
        return f"trial {k + 1} of {trials} ({protocol.name}, {time_name} {times[k]:.3f} s)"

    with TrialPool(min(jobs if jobs is not None else available_cores(), trials)) as pool:
        per_trial = pool.map(run_trial_of_policy, [(policy, protocol, t) for t in times], describe, report)
    success = np.array([trial["success"] for trial in per_trial])
    if protocol.name == "walk":
        summary = {"success_rate": float(success.mean())}
        summary.update({"lateral_offset": math.nan, "recovery_time": math.nan, "height_offset": math.nan})
    else:
        arrays = {
            name: np.array([trial[name] for trial in per_trial])
            for name in ("success", "lateral_offset", "recovery_time", "height_offset", *LATERAL_OFFSET_PARTS)
        }
        summary = impact_summary(arrays)

    def mean(name: str) -> float:
        values = np.array([trial[name] for trial in per_trial], dtype=float)
        values = values[np.isfinite(values)]
        return float(values.mean()) if values.size else math.nan

    figures = {
        "policy": policy,
        "protocol": protocol.name,
        "trials": trials,
        "seed": seed,
        "terrain": protocol.terrain,
        "command": list(protocol.command),
        **summary,
        "success_rate_wilson_95": list(wilson_interval(int(success.sum()), trials)),
        "mean_forward_velocity": mean("mean_forward_velocity"),
        "mean_yaw_rate": mean("mean_yaw_rate"),
    }
    if protocol.terrain == "stairs":
        figures["step_height"] = protocol.step_height if protocol.step_height is not None else STAIR_STEP_HEIGHT
        figures["reached_top_rate"] = float(np.mean([trial["reached_top"] for trial in per_trial]))
    if protocol.terrain == "slope":
        figures["slope_degrees"] = protocol.slope_degrees if protocol.slope_degrees is not None else SLOPE_DEGREES
    if protocol.joint_damping:
        figures["joint_damping"] = protocol.joint_damping
    if protocol.hold_heading:
        figures["hold_heading"] = True
    if protocol.go1_model is not None:
        figures["go1_model"] = str(protocol.go1_model.path)
    if protocol.name == "lateral_impulse":
        figures["lateral_impulse"] = protocol.impulse
    if protocol.name == "constant_force":
        figures["force_W"], figures["force_window"] = list(protocol.force), list(protocol.force_window)
    if protocol.name == "pendulum":
        figures["pendulum_mass"] = protocol.pendulum_mass
        figures["delivered_impulse"] = mean("delivered_impulse")
        figures["first_strike_impulse"] = mean("first_strike_impulse")
        figures["first_strike_trunk_impulse"] = mean("first_strike_trunk_impulse")
        figures["first_strike_vertical_impulse"] = mean("first_strike_vertical_impulse")
        figures["first_strike_on_trunk_rate"] = float(np.mean([trial["first_strike_on_trunk"] for trial in per_trial]))
        figures.update(first_strike_on_trunk_figures(per_trial))
    figures["per_trial"] = per_trial
    return figures


IMPACT_FIGURE_NAMES = ("success_rate", "lateral_offset", "recovery_time", "height_offset")


def first_strike_on_trunk_figures(per_trial: list[dict]) -> dict[str, float]:
    """SR, LO, RT and HO (paloco_drake.metrics.impact_summary) over the pendulum trials whose bob struck the trunk
    first, as ``<figure>_first_strike_on_trunk``: the hit the protocol aims at, alike for every policy (a low
    robot's thigh, struck first and from above, takes another hit). NaN where no trial struck the trunk first."""
    from paloco_drake.metrics import impact_summary

    on_trunk = [trial for trial in per_trial if trial["first_strike_on_trunk"]]
    if not on_trunk:
        return {f"{name}_first_strike_on_trunk": math.nan for name in IMPACT_FIGURE_NAMES}
    columns = ("success", "lateral_offset", "recovery_time", "height_offset")
    summary = impact_summary({name: np.array([trial[name] for trial in on_trunk], dtype=float) for name in columns})
    return {f"{name}_first_strike_on_trunk": summary[name] for name in IMPACT_FIGURE_NAMES}


def json_line(figures: dict) -> str:
    """One line of strict JSON: an undefined figure (NaN) is null."""

    def strict(value):
        if isinstance(value, float) and not math.isfinite(value):
            return None
        if isinstance(value, dict):
            return {key: strict(item) for key, item in value.items()}
        if isinstance(value, (list, tuple)):
            return [strict(item) for item in value]
        return value

    return json.dumps(strict(figures), allow_nan=False)


def _arguments(argv: list[str] | None) -> argparse.Namespace:
    parser = OneLineErrorParser(prog="python -m paloco_drake.evaluate", description=__doc__.splitlines()[0])
    parser.add_argument("--policy", required=True, help="a shipped policy name or a policy .pt file")
    parser.add_argument("--protocol", required=True, choices=PROTOCOLS)
    parser.add_argument("--impulse", type=float, default=None, metavar="NS", help="N s (lateral_impulse)")
    parser.add_argument("--pendulum-mass", type=float, default=None, metavar="KG", help="kg (pendulum)")
    parser.add_argument("--force", type=float, nargs=3, default=None, metavar=("FX", "FY", "FZ"), help="N, world")
    parser.add_argument("--force-window", type=float, nargs=2, default=None, metavar=("T0", "T1"), help="s")
    parser.add_argument("--terrain", default="flat", choices=TERRAINS)
    parser.add_argument(
        "--step-height",
        type=float,
        default=None,
        metavar="M",
        help=f"m; stairs: {STAIR_COUNT} steps of this height, {STAIR_TREAD} m treads (default {STAIR_STEP_HEIGHT})",
    )
    parser.add_argument(
        "--slope-degrees",
        type=float,
        default=None,
        metavar="DEG",
        help=f"slope: incline along the walk, negative downhill (default {SLOPE_DEGREES})",
    )
    parser.add_argument(
        "--joint-damping",
        type=float,
        default=0.0,
        metavar="NMS",
        help="N m s/rad of viscous damping on every thigh and calf joint (abduction: half); Drake has no dry joint "
        "friction, so the friction cases are training.evaluate's (--joint-friction)",
    )
    parser.add_argument("--command", type=float, nargs=3, default=(1.0, 0.0, 0.0), metavar=("VX", "VY", "WZ"))
    parser.add_argument(
        "--hold-heading",
        action="store_true",
        help="steer the yaw rate back to the start heading (legged_gym's heading command; --command's WZ must be 0)",
    )
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument(
        "--jobs",
        type=int,
        default=None,
        metavar="N",
        help="trials run in N worker processes (default: the cores this process may use); the figures do not "
        "depend on N",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON line instead of a table")
    add_go1_model_arguments(parser)
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    arguments = _arguments(argv)

    def fail(message: str) -> int:
        print(f"error: {message}", file=sys.stderr)
        return 2

    if not 1 <= arguments.trials <= MAX_TRIALS:
        return fail(f"--trials must be between 1 and {MAX_TRIALS}, got {arguments.trials}")
    if arguments.jobs is not None and not 1 <= arguments.jobs <= MAX_JOBS:
        return fail(f"--jobs must be between 1 and {MAX_JOBS}, got {arguments.jobs}")
    if not 0 <= arguments.seed < 2**63:
        return fail(f"--seed must be a non-negative integer below 2**63, got {arguments.seed}")
    try:
        protocol = Protocol(
            arguments.protocol,
            impulse=arguments.impulse,
            pendulum_mass=arguments.pendulum_mass,
            force=tuple(arguments.force) if arguments.force is not None else None,
            force_window=tuple(arguments.force_window) if arguments.force_window is not None else None,
            terrain=arguments.terrain,
            command=tuple(arguments.command),
            step_height=arguments.step_height,
            slope_degrees=arguments.slope_degrees,
            joint_damping=arguments.joint_damping,
            hold_heading=arguments.hold_heading,
        )
    except ValueError as error:
        return fail(str(error).replace("takes no command", "takes no --command"))
    from dataclasses import replace

    from paloco_drake.go1_model import Go1ModelError

    try:
        protocol = replace(protocol, go1_model=go1_model_from_arguments(arguments))
    except Go1ModelError as error:
        return fail(f"--go1-model: {error}")
    from paloco_drake.policies import PolicyLoadError, load_policy

    try:
        problem = policy_problem(load_policy(arguments.policy))
    except PolicyLoadError as error:
        return fail(str(error))
    if problem is not None:
        return fail(f"policy {arguments.policy!r}: {problem}")
    try:
        figures = evaluate(
            arguments.policy, protocol, arguments.trials, arguments.seed, show_progress=True, jobs=arguments.jobs
        )
    except RuntimeError as error:
        return fail(str(error).splitlines()[0])
    if arguments.json:
        print(json_line(figures))
        return 0
    for name, value in figures.items():
        if name != "per_trial":
            print(f"{name:>24}: {value}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
