"""External forces on the trunk: scheduled impulses, constant forces over windows and seeded random pushes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue, Value
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce_
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import BasicVector, Context, InputPort, LeafSystem, OutputPort

from paloco_drake.rotations import express_in_body, express_in_world
from paloco_drake.scene import Go1StateIndexing, decode_state

FRAMES = ("world", "body")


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
    """'world' or 'body' (the trunk frame, which turns with the robot)."""

    def __post_init__(self) -> None:
        if self.frame not in FRAMES:
            raise ValueError(f"force frame must be one of {FRAMES}, got {self.frame!r}")
        if self.duration <= 0.0:
            raise ValueError(f"a force window needs a positive duration, got {self.duration}")

    @staticmethod
    def from_impulse(start: float, duration: float, impulse: tuple[float, float, float], frame: str = "world"):
        """A pulse of the given impulse (N s) spread evenly over `duration` (s)."""
        return ForceWindow(start, duration, tuple(float(j) / duration for j in impulse), frame)

    def active(self, time: float) -> bool:
        return self.start <= time < self.start + self.duration


@dataclass(frozen=True)
class RandomPushes:
    """Horizontal pushes in the world frame at random times, from a seeded generator.

    The gap between pushes is uniform in `interval`, the magnitude uniform in `force`,
    the direction uniform on the horizontal circle; each push lasts `duration`.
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


class ForceDisturbance(LeafSystem):
    """Applies the sum of its force windows and random pushes at the trunk's centre of mass.

    The force depends on time only (and the trunk orientation for body-frame entries), so
    a discrete plant samples it at each of its steps, as MuJoCo's ``xfrc_applied`` is.

    .. pydrake_system::
        name: ForceDisturbance
        input_ports:
        - plant_state          # the plant's [q, v], for the trunk orientation
        output_ports:
        - spatial_forces       # List[ExternallyAppliedSpatialForce], on the trunk at its COM
        - force_W              # N, the applied force expressed in the world frame
        - force_B              # N, the same force expressed in the trunk frame (what F_t records)
    """

    def __init__(
        self,
        trunk_body_index: BodyIndex,
        p_BoBcm_B: np.ndarray,
        indexing: Go1StateIndexing,
        windows: tuple[ForceWindow, ...] = (),
        random_pushes: RandomPushes | None = None,
    ):
        super().__init__()
        self.set_name("force_disturbance")
        self._trunk_body_index = trunk_body_index
        self._p_BoBcm_B = np.asarray(p_BoBcm_B, dtype=float)
        self._indexing = indexing
        self._windows = tuple(windows)
        self._random_pushes = random_pushes
        self._random_windows: list[ForceWindow] = []
        self._rng = np.random.default_rng(random_pushes.seed) if random_pushes is not None else None
        self._next_push_start = random_pushes.start if random_pushes is not None else np.inf

        self._plant_state = self.DeclareVectorInputPort("plant_state", indexing.state_size)
        self._spatial_forces = self.DeclareAbstractOutputPort(
            "spatial_forces",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce_[float]()]),
            self._calc_spatial_forces,
        )
        self._force_W = self.DeclareVectorOutputPort("force_W", 3, self._calc_force_W)
        self._force_B = self.DeclareVectorOutputPort("force_B", 3, self._calc_force_B)

    def get_plant_state_input_port(self) -> InputPort:
        return self._plant_state

    def get_spatial_forces_output_port(self) -> OutputPort:
        return self._spatial_forces

    def get_force_W_output_port(self) -> OutputPort:
        return self._force_W

    def get_force_B_output_port(self) -> OutputPort:
        return self._force_B

    def random_windows_until(self, time: float) -> list[ForceWindow]:
        """The random pushes that start before `time`; drawn lazily, the same for the same seed."""
        pushes = self._random_pushes
        while pushes is not None and self._next_push_start <= time:
            angle = self._rng.uniform(-np.pi, np.pi)
            magnitude = self._rng.uniform(*pushes.force)
            force = (magnitude * np.cos(angle), magnitude * np.sin(angle), 0.0)
            self._random_windows.append(ForceWindow(self._next_push_start, pushes.duration, force, "world"))
            self._next_push_start += pushes.duration + self._rng.uniform(*pushes.interval)
        return [window for window in self._random_windows if window.start <= time]

    def force_W_at(self, time: float, quaternion_WB: np.ndarray) -> np.ndarray:
        """The total force (N, world frame) at `time` for a trunk at orientation q_WB."""
        force_W = np.zeros(3)
        for window in (*self._windows, *self.random_windows_until(time)):
            if window.active(time):
                force = np.asarray(window.force, dtype=float)
                force_W += express_in_world(quaternion_WB, force) if window.frame == "body" else force
        return force_W

    def _quaternion_WB(self, context: Context) -> np.ndarray:
        return decode_state(self._plant_state.Eval(context), self._indexing).quaternion_WB

    def _calc_force_W(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self.force_W_at(context.get_time(), self._quaternion_WB(context)))

    def _calc_force_B(self, context: Context, output: BasicVector) -> None:
        quaternion_WB = self._quaternion_WB(context)
        output.SetFromVector(express_in_body(quaternion_WB, self.force_W_at(context.get_time(), quaternion_WB)))

    def _calc_spatial_forces(self, context: Context, output: Value) -> None:
        applied = ExternallyAppliedSpatialForce_[float]()
        applied.body_index = self._trunk_body_index
        applied.p_BoBq_B = self._p_BoBcm_B
        applied.F_Bq_W = SpatialForce(np.zeros(3), self.force_W_at(context.get_time(), self._quaternion_WB(context)))
        output.set_value([applied])
