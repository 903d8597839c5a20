"""Closed-loop evaluation scenarios: what the robot is asked to do and what pushes it.

A scenario is a frozen dataclass made in code (``make_scenario``, the factories in
``SCENARIOS``) or loaded from YAML (``load_scenario``; unknown keys and wrong types are
one-line errors that name the field), e.g.::

    name: push_on_slope
    description: walk down a 0.1 rad slope and take a push from the right
    duration: 6.0
    command_schedule: [[0.0, 0.0, 0.0, 0.0], [1.0, 1.0, 0.0, 0.0]]
    force_windows:
      - {start: 3.0, duration: 0.1, force: [0.0, 166.0, 0.0], frame: body}
    terrain: {ground_pitch: -0.1}
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from paloco_drake.force_window import FORCE_FRAMES, ForceWindow
from paloco_drake.observation import TRAINED_COMMAND_LIMITS
from paloco_drake.pendulum import PendulumConfig
from paloco_drake.terrain import SceneTerrain
from paloco_drake.typed_yaml import from_plain, load_yaml

Command = tuple[float, float, float]


def check_command(command: Command) -> Command:
    """The command as floats, or a ValueError naming the entry that is not finite or outside the trained range
    (paloco_drake.observation.TRAINED_COMMAND_LIMITS)."""
    values = tuple(float(value) for value in command)
    for name, value, limit, unit in zip(("vx", "vy", "wz"), values, TRAINED_COMMAND_LIMITS, ("m/s", "m/s", "rad/s")):
        if not np.isfinite(value) or abs(value) > limit:
            raise ValueError(f"command {name} = {value} is outside the trained range [-{limit}, {limit}] {unit}")
    return values


@dataclass(frozen=True)
class RandomPushes:
    """Horizontal pushes in the world frame at random times, from a seeded generator.

    The gap between pushes is uniform in `interval`, the magnitude uniform in `force`,
    the direction uniform on the horizontal circle; each push lasts `duration`. The draws
    are made up front (``windows_until``), so a run's pushes depend on the seed alone.
    """

    seed: int = 0
    interval: tuple[float, float] = (2.0, 4.0)
    """s; gap between the end of one push and the start of the next."""
    force: tuple[float, float] = (20.0, 60.0)
    """N; push magnitude range."""
    duration: float = 0.1
    """s."""
    start: float = 1.0
    """s; no push before this time."""

    def windows_until(self, end: float) -> tuple[ForceWindow, ...]:
        """The pushes that start before `end` (s), the same for the same seed."""
        rng = np.random.default_rng(self.seed)
        windows = []
        next_start = self.start
        while next_start < end:
            angle = rng.uniform(-np.pi, np.pi)
            magnitude = rng.uniform(*self.force)
            force = (float(magnitude * np.cos(angle)), float(magnitude * np.sin(angle)), 0.0)
            windows.append(ForceWindow(next_start, self.duration, force, "world"))
            next_start += self.duration + rng.uniform(*self.interval)
        return tuple(windows)


@dataclass(frozen=True)
class PendulumStrike:
    """A physical pendulum released so that its bob reaches the bottom of its swing at the trunk's right at hit_time."""

    hit_time: float = 4.0
    """s; when the bob reaches the bottom of its swing (it is released a quarter period before)."""
    pendulum: PendulumConfig = field(default_factory=PendulumConfig)

    def __post_init__(self) -> None:
        if not self.hit_time - self.pendulum.quarter_period > 1.0:
            raise ValueError(
                f"the pendulum is released {self.pendulum.quarter_period:.2f} s before the hit, and the robot needs "
                f"1 s of walking to aim at: hit_time must be after {1.0 + self.pendulum.quarter_period:.2f} s, "
                f"got {self.hit_time}"
            )

    @property
    def release_time(self) -> float:
        return self.hit_time - self.pendulum.quarter_period


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    duration: float
    """s."""
    command_schedule: tuple[tuple[float, float, float, float], ...] = ((0.0, 0.0, 0.0, 0.0),)
    """(t s, vx m/s, vy m/s, wz rad/s): each command holds until the next."""
    force_windows: tuple[ForceWindow, ...] = ()
    random_pushes: RandomPushes | None = None
    terrain: SceneTerrain = field(default_factory=SceneTerrain)
    initial_trunk_height: float | None = None
    """m; None starts the robot standing on the ground at the default pose."""
    initial_joint_positions: tuple[float, ...] | None = None
    """rad, joint order; None starts at the pose where the PD holding q_default carries the weight."""
    pendulum: PendulumStrike | None = None
    """A physical pendulum in the plant, released to strike the trunk (paloco_drake.pendulum)."""
    joint_damping: float = 0.0
    """N m s/rad; viscous damping of every thigh and calf joint, the abduction joints at
    constants.ABDUCTION_DAMPING_FACTOR of it (the training env's joint_damping draw, set at its value). Set in
    the plant's context when a run starts (paloco_drake.scene.set_joint_damping). Drake's MultibodyPlant has
    no dry (Coulomb) joint friction, so a Drake scenario has none: the friction cases are measured in MuJoCo
    (``training.evaluate --joint-friction``)."""
    heading_hold_gain: float | None = None
    """1/s; None: the schedule's commands go to the policy as they are. A gain: the policy's yaw-rate command
    steers the trunk's heading back to its start (zero), wz = clip(gain wrap(0 - yaw), +-1 rad/s), legged_gym's
    heading command (paloco_drake.systems.heading_hold); the schedule's wz must then be zero."""

    def __post_init__(self) -> None:
        if not (self.duration > 0.0 and np.isfinite(self.duration)):
            raise ValueError(f"scenario {self.name!r}: the duration must be positive and finite, got {self.duration}")
        if not (np.isfinite(self.joint_damping) and self.joint_damping >= 0.0):
            raise ValueError(f"scenario {self.name!r}: joint_damping must be >= 0 and finite, got {self.joint_damping}")
        if self.heading_hold_gain is not None:
            gain = self.heading_hold_gain
            if not (np.isfinite(gain) and gain > 0.0):
                raise ValueError(f"scenario {self.name!r}: heading_hold_gain must be positive and finite, got {gain}")
            if any(row[3] != 0.0 for row in self.command_schedule):
                raise ValueError(f"scenario {self.name!r}: heading_hold_gain steers wz; the schedule's wz must be 0")

    @property
    def all_force_windows(self) -> tuple[ForceWindow, ...]:
        """The scheduled windows and the random pushes drawn for the whole run."""
        pushes = self.random_pushes.windows_until(self.duration) if self.random_pushes is not None else ()
        return (*self.force_windows, *pushes)


KICK_IMPULSE = 16.6
"""N s; the lateral impulse of the kick scenario (a 0.1 s pulse of 166 N): the smaller of the impact
protocol's two hits, a lateral velocity jump of about 1.3 m/s of the 12.7 kg Go1."""
KICK_TIME = 4.0
"""s: 3 s into the walk, when the gait has settled."""
KICK_DURATION = 0.1
"""s."""


def stand(duration: float = 5.0) -> Scenario:
    return Scenario("stand", "stand still with a zero command", duration)


def walk(duration: float = 10.0, command: Command | None = None) -> Scenario:
    vx, vy, wz = command if command is not None else (1.0, 0.0, 0.0)
    return Scenario(
        "walk",
        f"stand for 1 s, then walk with the command (vx {vx} m/s, vy {vy} m/s, wz {wz} rad/s)",
        duration,
        command_schedule=((0.0, 0.0, 0.0, 0.0), (1.0, vx, vy, wz)),
    )


def kick(duration: float = 8.0, command: Command | None = None) -> Scenario:
    vx, vy, wz = command if command is not None else (1.0, 0.0, 0.0)
    return Scenario(
        "kick",
        f"stand for 1 s, walk with the command (vx {vx} m/s, vy {vy} m/s, wz {wz} rad/s), and take a "
        f"{KICK_IMPULSE} N s lateral kick from the robot's right (pushing it left) at t = {KICK_TIME} s",
        duration,
        command_schedule=((0.0, 0.0, 0.0, 0.0), (1.0, vx, vy, wz)),
        force_windows=(ForceWindow.from_impulse(KICK_TIME, KICK_DURATION, (0.0, KICK_IMPULSE, 0.0), frame="body"),),
    )


def random_pushes(duration: float = 20.0, command: Command | None = None) -> Scenario:
    vx, vy, wz = command if command is not None else (0.0, 0.0, 0.0)
    return Scenario(
        "random_pushes",
        "seeded random horizontal pushes of 20-60 N for 0.1 s every 2-4 s",
        duration,
        command_schedule=((0.0, vx, vy, wz),),
        random_pushes=RandomPushes(seed=0),
    )


PENDULUM_HIT_TIME = 4.0
"""s; the pendulum scenario's hit, 3 s into the walk like the kick."""


def pendulum(duration: float = 8.0, command: Command | None = None, bob_mass: float = 2.2) -> Scenario:
    vx, vy, wz = command if command is not None else (1.0, 0.0, 0.0)
    strike = PendulumStrike(PENDULUM_HIT_TIME, PendulumConfig(bob_mass=bob_mass))
    config = strike.pendulum
    return Scenario(
        "pendulum",
        f"stand for 1 s, walk with the command (vx {vx} m/s, vy {vy} m/s, wz {wz} rad/s); a {bob_mass} kg bob on a "
        f"{config.rod_length} m rod on a universal joint, released {config.release_offset} m to the right at "
        f"t = {strike.release_time:.2f} s, strikes the trunk's right side at {config.bottom_speed:.2f} m/s "
        f"near t = {PENDULUM_HIT_TIME} s",
        duration,
        command_schedule=((0.0, 0.0, 0.0, 0.0), (1.0, vx, vy, wz)),
        pendulum=strike,
    )


SCENARIOS: dict[str, Callable[..., Scenario]] = {
    "stand": stand,
    "walk": walk,
    "kick": kick,
    "random_pushes": random_pushes,
    "pendulum": pendulum,
}
SCENARIO_OPTIONS: dict[str, tuple[str, ...]] = {
    "stand": (),
    "walk": ("command",),
    "kick": ("command",),
    "random_pushes": ("command",),
    "pendulum": ("command", "bob_mass"),
}
"""The options each scenario factory uses (beyond duration): any other is an error, not silently dropped."""
DEFAULT_SCENARIO = "kick"


def make_scenario(name: str, duration: float | None = None, command: Command | None = None, **options) -> Scenario:
    """The named scenario, with its default duration unless one is given.

    An option that the scenario does not use (e.g. a command for ``stand``), a non-finite or
    out-of-range command, or a non-finite or non-positive duration is a ValueError.
    """
    if name not in SCENARIOS:
        raise KeyError(f"unknown scenario {name!r}; choose one of {', '.join(SCENARIOS)}")
    given = {key: value for key, value in {"command": command, **options}.items() if value is not None}
    unused = [key for key in given if key not in SCENARIO_OPTIONS[name]]
    if unused:
        raise ValueError(
            f"the {name} scenario takes no {unused[0]} (its options: {', '.join(SCENARIO_OPTIONS[name]) or 'none'})"
        )
    if "command" in given:
        given["command"] = check_command(given["command"])
    if duration is not None:
        given["duration"] = float(duration)
    return SCENARIOS[name](**given)


def lateral_kick_window(impulse: float, start: float, duration: float = KICK_DURATION) -> ForceWindow:
    """A pulse of `impulse` N s along the trunk's +y (from its right, pushing it left)."""
    return ForceWindow.from_impulse(start, duration, (0.0, float(impulse), 0.0), frame="body")


def scenario_from_dict(data: dict) -> Scenario:
    """A Scenario from plain values (what a YAML file holds); raises ConfigError naming a bad field."""
    return from_plain(Scenario, data, "scenario")


def load_scenario(path: str | Path) -> Scenario:
    """A Scenario from a YAML file; raises ConfigError naming a bad field."""
    return load_yaml(Scenario, path=path)


__all__ = [
    "DEFAULT_SCENARIO",
    "FORCE_FRAMES",
    "ForceWindow",
    "PendulumStrike",
    "RandomPushes",
    "SCENARIOS",
    "Scenario",
    "lateral_kick_window",
    "load_scenario",
    "make_scenario",
    "scenario_from_dict",
]
