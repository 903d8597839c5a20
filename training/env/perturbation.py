"""External perturbations of training: the constant force window, its Fmax curriculum, and kicks.

The draws are of the kind rng draws (a numpy Generator, or paloco_drake.arrays.TorchRandom on a device)."""

from __future__ import annotations

import numpy as np

from paloco_drake.arrays import host_array, is_torch_array, namespace
from training.env.config import PerturbationConfig


def sample_episode_forces(rng: np.random.Generator, num_worlds: int, max_force_xy: float, force_z: float) -> np.ndarray:
    """N; (num_worlds, 3) world-frame forces, Fx and Fy uniform in +-max_force_xy, Fz uniform in +-force_z."""
    force_xy = rng.uniform(-max_force_xy, max_force_xy, size=(num_worlds, 2))
    force_z = rng.uniform(-force_z, force_z, size=num_worlds)
    return namespace(force_xy).concat([force_xy, force_z[:, None]], axis=-1)


def force_window_active(episode_steps: np.ndarray, max_episode_steps: int, window: tuple[float, float]) -> np.ndarray:
    """Whether the constant force acts during the policy step that starts at episode_steps (0-based)."""
    start, end = window[0] * max_episode_steps, window[1] * max_episode_steps
    return (episode_steps >= start) & (episode_steps < end)


def next_max_force(max_force_xy: float, mean_tracking: float, config: PerturbationConfig) -> float:
    """The force curriculum: +increment when mean tracking passes the threshold, capped at the limit."""
    if mean_tracking > config.tracking_threshold:
        return min(max_force_xy + config.max_force_xy_increment, config.max_force_xy_limit)
    return max_force_xy


def kick_due(episode_steps: np.ndarray, kick_interval_steps: int) -> np.ndarray:
    """Whether a world is kicked before the policy step that starts at episode_steps (every interval, not at 0)."""
    if kick_interval_steps <= 0:
        return namespace(episode_steps).zeros_like(episode_steps, dtype=bool)
    return (episode_steps > 0) & (episode_steps % kick_interval_steps == 0)


class KickClock:
    """When kicks are due: every interval_steps policy steps, on a clock of its own with a phase per world."""

    def __init__(self, interval_steps: int, phase: np.ndarray):
        self.interval_steps = int(interval_steps)
        self.phase = phase if is_torch_array(phase) else np.asarray(phase)
        self._phase_host = host_array(phase)
        """The phases on the host too: whether any world is due is then known without asking a device."""
        self.steps = 0
        """Policy steps since the env was made."""

    def due(self) -> np.ndarray:
        """(N,) whether each world is kicked before the coming policy step (an array of the phases' kind)."""
        return kick_due(self.steps + self.phase, self.interval_steps)

    def any_due(self) -> bool:
        """Whether any world is kicked before the coming policy step, from the host's copy of the phases."""
        return bool(kick_due(self.steps + self._phase_host, self.interval_steps).any())

    def advance(self) -> None:
        self.steps += 1


def sample_kicks(
    rng: np.random.Generator, num_worlds: int, max_angular_velocity: tuple[float, float, float]
) -> np.ndarray:
    """rad/s; (num_worlds, 3) trunk-frame angular velocity changes, uniform in +-max per axis."""
    draws = rng.uniform(-1.0, 1.0, size=(num_worlds, 3))
    # Axis by axis, so that the limits (plain numbers) never have to be copied to the draws' device.
    return namespace(draws).stack([draws[:, axis] * float(max_angular_velocity[axis]) for axis in range(3)], axis=-1)


def sample_linear_kicks(rng: np.random.Generator, num_worlds: int, max_velocity_xy: float) -> np.ndarray:
    """m/s; (num_worlds, 2) horizontal trunk velocity changes (world x, y), uniform in +-max per axis."""
    return rng.uniform(-1.0, 1.0, size=(num_worlds, 2)) * max_velocity_xy


def sample_force_pulses(
    rng: np.random.Generator, num_worlds: int, max_impulse_xy: float, duration_s: float
) -> np.ndarray:
    """N; (num_worlds, 3) world-frame horizontal pulse forces: impulse uniform in [0, max_impulse_xy] N s over
    duration_s, in a uniformly random horizontal direction (Fz = 0)."""
    impulse = rng.uniform(0.0, 1.0, size=num_worlds) * max_impulse_xy
    heading = rng.uniform(-np.pi, np.pi, size=num_worlds)
    xp = namespace(impulse)
    magnitude = impulse / duration_s
    return xp.stack([magnitude * xp.cos(heading), magnitude * xp.sin(heading), xp.zeros_like(magnitude)], axis=-1)
