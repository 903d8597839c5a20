"""A constant force on the trunk over a time window: what a scenario asks and ForceDisturbance applies.

Below both the system that applies it (``systems/force_disturbance.py``) and the scenarios that name it
(``scenarios.py`` re-exports it), so that a LeafSystem depends on nothing that composes it.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["FORCE_FRAMES", "ForceWindow"]

FORCE_FRAMES = ("world", "body", "heading")
"""How a window's force is expressed: the world frame; the trunk frame (turns and tilts with the trunk); or the
trunk's heading frame (x, y the trunk's axes projected on the horizontal, z world up)."""


@dataclass(frozen=True)
class ForceWindow:
    """A constant force on the trunk for start <= t < start + duration.

    An impulse of J N s over a short duration d is ForceWindow.from_impulse(J, d, ...),
    i.e. a force of J / d N.
    """

    start: float
    """s."""
    duration: float
    """s."""
    force: tuple[float, float, float]
    """N, expressed in `frame`."""
    frame: str = "world"
    """One of FORCE_FRAMES: 'world', 'body' (the trunk frame) or 'heading' (horizontal trunk axes)."""

    def __post_init__(self) -> None:
        if self.frame not in FORCE_FRAMES:
            raise ValueError(f"force frame must be one of {FORCE_FRAMES}, got {self.frame!r}")
        if not self.duration > 0.0:
            raise ValueError(f"a force window needs a positive duration, got {self.duration}")

    @staticmethod
    def from_impulse(start: float, duration: float, impulse: tuple[float, float, float], frame: str = "world"):
        """A pulse of the given impulse (N s) spread evenly over `duration` (s)."""
        return ForceWindow(start, duration, tuple(float(j) / duration for j in impulse), frame)

    def active(self, time: float) -> bool:
        return self.start <= time < self.start + self.duration
