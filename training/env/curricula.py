"""The training curricula of one env: terrain levels per world, the force curriculum's Fmax, the actuator range and
reward shaping scales, and the switch from flat pre-training to the terrain tiles.

Both curricula decide on every episode that ended since their last check, not on one step's few: episodes are
recorded as they end (``end_episodes``, which also promotes and demotes each world's terrain level), and every
``perturbation.curriculum_interval`` seconds the mean tracking of the recorded episodes raises Fmax and the scales
and may end flat pre-training (``decide``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from paloco_drake.arrays import copy, device, namespace
from training.env.config import EnvConfig, ScaleCurriculumConfig
from training.env.perturbation import next_max_force
from training.env.terrain import update_terrain_levels


@dataclass(frozen=True)
class CurriculumDecision:
    """What a curriculum check found."""

    mean_tracking: float
    """Mean episode tracking (exp kernel of the velocity error) over the episodes of the interval."""
    start_terrain: bool
    """Whether flat pre-training ends now (the env then moves every world onto the tiles)."""


def next_scale(scale: float, mean_tracking: float, config: ScaleCurriculumConfig) -> float:
    """A scale curriculum's step: +step when mean tracking passes the threshold, capped at 1 (and landing on 1
    exactly: five steps of 0.2 summed in floating point are 0.9999999999999999)."""
    if mean_tracking <= config.tracking_threshold:
        return scale
    grown = scale + config.step
    return 1.0 if grown > 1.0 - 1e-9 else grown


class Curricula:
    """Terrain levels and columns per world, Fmax and the terrain stage of a batch of worlds."""

    def __init__(self, config: EnvConfig, rng: np.random.Generator, num_worlds: int):
        """rng: a numpy Generator, or paloco_drake.arrays.TorchRandom (the levels are then tensors on its
        device, and the interval's tracking sum a tensor there, read on the host only at a check)."""
        self._config = config
        self._rng = rng
        self.terrain_levels = rng.integers(0, config.terrain.max_initial_level + 1, size=num_worlds)
        xp = namespace(self.terrain_levels)
        self.terrain_columns = xp.arange(num_worlds, device=device(self.terrain_levels)) % config.terrain.num_columns
        self.max_force_xy = config.perturbation.max_force_xy_start
        self.terrain_active = config.terrain.mode == "curriculum"
        self.check_interval_steps = max(
            int(round(config.perturbation.curriculum_interval / config.policy_time_step)), 1
        )
        self.steps_since_check = 0
        self._interval_tracking_sum = 0.0
        self._interval_episodes = 0
        self.demotion_hold_steps = 0
        """Policy steps left during which no world's terrain level goes down (hold_terrain_levels)."""
        self.actuator_range_scale = config.domain_randomization.actuators.range_curriculum.start
        """Scale of the joint and motor ranges (training.env.randomization.randomize_actuators' range_scale)."""
        self.shaping_scale = config.rewards.shaping_curriculum.start
        """Multiplies the weights of rewards.shaping_terms."""

    @property
    def scales_complete(self) -> bool:
        """Whether the actuator range and shaping scales have reached 1 (the full randomization and rewards)."""
        return self.actuator_range_scale >= 1.0 and self.shaping_scale >= 1.0

    @property
    def in_flat_pretraining(self) -> bool:
        return self._config.terrain.mode == "flat_then_curriculum" and not self.terrain_active

    @property
    def force_curriculum_running(self) -> bool:
        """Whether a check may raise Fmax (perturbation.hold_until_terrain holds it in flat pre-training)."""
        return not (self._config.perturbation.hold_until_terrain and self.in_flat_pretraining)

    def end_episodes(
        self,
        ids: np.ndarray,
        timed_out: np.ndarray,
        terminated: np.ndarray,
        episode_tracking: np.ndarray,
        pushed: np.ndarray | None = None,
    ) -> None:
        """Records the episodes of worlds ids that just ended (flags, tracking and pushed, whether the episode's
        constant force acted at the end, are per ended world)."""
        xp = namespace(episode_tracking)
        # A float on the numpy path; a tensor on a device, so that no step waits for it.
        tracking_sum = xp.sum(episode_tracking, dtype=xp.float64)
        self._interval_tracking_sum += float(tracking_sum) if xp is np else tracking_sum
        self._interval_episodes += int(ids.shape[0])
        if self.terrain_active:
            levels = self.terrain_levels[ids]
            new_levels = update_terrain_levels(
                levels, timed_out, terminated, episode_tracking, self._config.terrain, self._rng, pushed
            )
            self.terrain_levels[ids] = xp.maximum(new_levels, levels) if self.demotion_hold_steps > 0 else new_levels

    def hold_terrain_levels(self) -> None:
        """Starts terrain.warm_start_hold: a later stage that took the teacher's levels keeps them while its
        policy finds its feet (no demotions; promotions go on)."""
        self.demotion_hold_steps = int(round(self._config.terrain.warm_start_hold / self._config.policy_time_step))

    def tick(self) -> None:
        """One policy step has passed."""
        self.steps_since_check += 1
        self.demotion_hold_steps = max(self.demotion_hold_steps - 1, 0)

    @property
    def check_due(self) -> bool:
        return self.steps_since_check >= self.check_interval_steps and self._interval_episodes > 0

    def decide(self) -> CurriculumDecision:
        """The check: Fmax steps up on good tracking; flat pre-training ends once tracking passes its threshold.
        Call when check_due; the interval's record starts afresh."""
        self.steps_since_check = 0
        mean_tracking = float(self._interval_tracking_sum) / self._interval_episodes
        self._interval_tracking_sum, self._interval_episodes = 0.0, 0
        if self.force_curriculum_running:
            self.max_force_xy = next_max_force(self.max_force_xy, mean_tracking, self._config.perturbation)
        # Flat pre-training waiting for the scales ends one check after they fill, not at the check that fills them:
        # the last widening of the ranges and the tiles then arrive apart.
        scales_were_complete = self.scales_complete
        self.actuator_range_scale = next_scale(
            self.actuator_range_scale, mean_tracking, self._config.domain_randomization.actuators.range_curriculum
        )
        self.shaping_scale = next_scale(self.shaping_scale, mean_tracking, self._config.rewards.shaping_curriculum)
        terrain = self._config.terrain
        start_terrain = (
            self.in_flat_pretraining
            and mean_tracking >= terrain.flat_tracking_threshold
            and (scales_were_complete or not terrain.flat_until_curricula_complete)
        )
        return CurriculumDecision(mean_tracking=mean_tracking, start_terrain=start_terrain)

    def log(self) -> dict[str, float]:
        return {
            "curriculum/max_force_xy": self.max_force_xy,
            "curriculum/terrain_level": self._mean_level() if self.terrain_active else 0.0,
            "curriculum/terrain_active": float(self.terrain_active),
            "curriculum/actuator_range_scale": float(self.actuator_range_scale),
            "curriculum/shaping_scale": float(self.shaping_scale),
        }

    def _mean_level(self):
        """The mean terrain level: a float on the numpy path, a tensor on a device (rsl_rl's logger takes both)."""
        levels = self.terrain_levels
        return float(levels.mean()) if isinstance(levels, np.ndarray) else levels.float().mean()

    def state_dict(self) -> dict:
        """Plain values and tensors (a checkpoint's ``env_curriculum``, beside the env's random state)."""
        return {
            "max_force_xy": float(self.max_force_xy),
            "terrain_active": bool(self.terrain_active),
            "terrain_levels": torch.as_tensor(copy(self.terrain_levels)).cpu(),
            "steps_since_curriculum_check": int(self.steps_since_check),
            "interval_tracking_sum": float(self._interval_tracking_sum),
            "interval_episodes": int(self._interval_episodes),
            "demotion_hold_steps": int(self.demotion_hold_steps),
            "actuator_range_scale": float(self.actuator_range_scale),
            "shaping_scale": float(self.shaping_scale),
        }

    def load_state_dict(self, state: dict) -> None:
        """Continues from state_dict(), except the terrain stage, which the env switches (it rebuilds the batch)."""
        self.max_force_xy = float(state["max_force_xy"])
        levels = state["terrain_levels"].numpy().astype(np.int64)
        if isinstance(self.terrain_levels, np.ndarray):
            self.terrain_levels = levels.astype(self.terrain_levels.dtype)
        else:
            self.terrain_levels = torch.as_tensor(levels, device=self.terrain_levels.device)
        self.steps_since_check = int(state["steps_since_curriculum_check"])
        self._interval_tracking_sum = float(state["interval_tracking_sum"])
        self._interval_episodes = int(state["interval_episodes"])
        self.demotion_hold_steps = int(state.get("demotion_hold_steps", 0))  # absent in older checkpoints
        # Checkpoints from before the scale curricula trained under the full ranges and weights.
        self.actuator_range_scale = float(state.get("actuator_range_scale", 1.0))
        self.shaping_scale = float(state.get("shaping_scale", 1.0))
