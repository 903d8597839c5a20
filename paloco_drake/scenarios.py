"""Closed-loop evaluation scenarios: what the robot is asked to do and what pushes it."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from paloco_drake.scene import TerrainConfig
from paloco_drake.systems.force_disturbance import ForceWindow, RandomPushes

Command = tuple[float, float, float]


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
    terrain: TerrainConfig = field(default_factory=TerrainConfig)
    initial_trunk_height: float | None = None
    """m; None starts the robot standing on the ground at the default pose."""
    initial_joint_positions: tuple[float, ...] | None = None
    """rad, joint order; None starts at the pose where the PD holding q_default carries the weight."""

    def __post_init__(self) -> None:
        if not self.duration > 0.0:
            raise ValueError(f"scenario {self.name!r}: the duration must be positive, got {self.duration}")


KICK_IMPULSE = 16.6
"""N s; the lateral impulse of the kick scenario (a 0.1 s pulse of 166 N): the smaller of the impact
protocol's two hits, a lateral velocity jump of about 1.3 m/s of the 12.7 kg Go1."""
KICK_TIME = 4.0
"""s: 3 s into the walk, when the gait has settled."""
KICK_DURATION = 0.1
"""s."""


def stand(duration: float = 5.0, command: Command | None = None) -> Scenario:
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


SCENARIOS: dict[str, Callable[..., Scenario]] = {
    "stand": stand,
    "walk": walk,
    "kick": kick,
    "random_pushes": random_pushes,
}
DEFAULT_SCENARIO = "kick"


def make_scenario(name: str, duration: float | None = None, command: Command | None = None) -> Scenario:
    """The named scenario, with its default duration unless one is given."""
    if name not in SCENARIOS:
        raise KeyError(f"unknown scenario {name!r}; choose one of {', '.join(SCENARIOS)}")
    factory = SCENARIOS[name]
    return factory(command=command) if duration is None else factory(duration=float(duration), command=command)


def lateral_kick_window(impulse: float, start: float, duration: float = KICK_DURATION) -> ForceWindow:
    """A pulse of `impulse` N s along the trunk's +y (from its right, pushing it left)."""
    return ForceWindow.from_impulse(start, duration, (0.0, float(impulse), 0.0), frame="body")


__all__ = ["Scenario", "SCENARIOS", "DEFAULT_SCENARIO", "make_scenario", "lateral_kick_window"]
