"""The observation groups of the training env: noise on o_t, F_t and T_t, and the history H_t as a ring.

Layouts and scales come from paloco_drake.observation (o_t, H_t) and paloco_drake.privileged (F_t, T_t, S_t), the
definitions the Drake systems use too; this module only adds what training needs: noise draws and a history
buffer that returns H_t without copying it at every step.
"""

from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict

from paloco_drake import privileged
from paloco_drake.arrays import namespace, to_float32_tensor
from paloco_drake.observation import HISTORY_LENGTH, OBSERVATION_SIZE, add_observation_noise
from training.env.config import NoiseConfig

OBSERVATION_GROUPS = ("policy", "history", "force", "terrain", "state", "critic")
CRITIC_OBSERVATION_SIZE = (
    OBSERVATION_SIZE
    + privileged.FORCE_OBSERVATION_SIZE
    + privileged.STATE_OBSERVATION_SIZE
    + privileged.TERRAIN_OBSERVATION_SIZE
)
"""The critic group's size with S_t alone; with A_t observed it is privileged.ACTUATOR_OBSERVATION_SIZE more."""
CRITIC_PARTS = ("policy", "force", "state", "terrain")
"""The critic group is these groups' noise-free values laid end to end: o_t, F_t, S_t (with A_t if observed), T_t."""
HISTORY_BUFFER_FACTOR = 4
"""The history buffer holds this many histories' worth of slots, so that a returned H_t stays intact for
(factor - 3) * 50 further steps (rsl_rl copies observations one step later, after env.step)."""


def check_observation_groups(groups: tuple[str, ...]) -> None:
    unknown = sorted(set(groups) - set(OBSERVATION_GROUPS))
    if unknown:
        raise ValueError(f"unknown observation groups {unknown}; known: {OBSERVATION_GROUPS}")


class HistoryRing:
    """H_t of N worlds as paloco_drake.observation.push_history / initial_history define it, without copying H.

    Slots are written left to right; H_t is the window of the last HISTORY_LENGTH slots. When the buffer is
    full, the last HISTORY_LENGTH - 1 slots move to its front (one bulk copy every (factor - 1) * 50 + 1 steps).
    Windows returned earlier lie in slots that neither the move nor the next (factor - 3) * 50 writes touch.
    """

    def __init__(self, num_worlds: int, device: torch.device | str = "cpu"):
        self._buffer = torch.zeros(
            (num_worlds, HISTORY_BUFFER_FACTOR * HISTORY_LENGTH, OBSERVATION_SIZE), device=device
        )
        self._end = HISTORY_LENGTH

    def push(self, observation: torch.Tensor, reset_ids: np.ndarray) -> torch.Tensor:
        """Appends o_t (N, 45) and returns H_t (N, 50, 45), a view; worlds reset_ids start a fresh history."""
        buffer = self._buffer
        if self._end == buffer.shape[1]:
            buffer[:, : HISTORY_LENGTH - 1] = buffer[:, -(HISTORY_LENGTH - 1) :].clone()
            self._end = HISTORY_LENGTH - 1
        buffer[:, self._end] = observation
        self._end += 1
        start = self._end - HISTORY_LENGTH
        if reset_ids.shape[0]:
            # A fresh history holds the episode's first observation in every slot (initial_history).
            rows = torch.as_tensor(reset_ids)
            buffer[rows, start : self._end] = observation[rows, None].expand(-1, HISTORY_LENGTH, -1)
        return buffer[:, start : self._end]


class ObservationBuilder:
    """Builds the observation groups of a step from the noise-free quantities, with the config's noise."""

    def __init__(
        self,
        noise: NoiseConfig,
        rng: np.random.Generator,
        num_worlds: int,
        groups: tuple[str, ...],
        device: torch.device,
        history_device: torch.device | str = "cpu",
    ):
        """rng: a numpy Generator, or paloco_drake.arrays.TorchRandom for tensors; device: the TensorDict's;
        history_device: where H_t's ring lives (the device of the observations pushed into it)."""
        check_observation_groups(groups)
        self._noise = noise
        self._rng = rng
        self._groups = groups
        self._device = device
        self._num_worlds = num_worlds
        self.history = HistoryRing(num_worlds, history_device)

    def build(
        self,
        observation: np.ndarray,
        force_history_B: np.ndarray,
        trunk_height: np.ndarray,
        terrain_heights: np.ndarray,
        state: np.ndarray,
        reset_ids: np.ndarray,
    ) -> TensorDict:
        """The groups of the current state.

        observation: (N, 45) noise-free o_t; force_history_B: (N, 10, 3) N, trunk frame; trunk_height: (N,) m;
        terrain_heights: (N, 187) m at the T_t samples; state: (N, 28) S_t or (N, 40) S_t with A_t; reset_ids:
        worlds just reset.
        """
        xp = namespace(observation)
        noise_level = self._noise.noise_level
        noisy_observation = add_observation_noise(observation, self._rng, noise_level)
        policy = to_float32_tensor(noisy_observation)
        history = self.history.push(policy, reset_ids)

        force = privileged.force_observation(force_history_B)
        force_noise = noise_level * self._noise.force_noise * privileged.FORCE_SCALE
        noisy_force = force + self._rng.uniform(-force_noise, force_noise, size=tuple(force.shape))

        # float32 from here: T_t is the largest group, and its consumers are float32 networks.
        terrain = privileged.terrain_observation(xp.astype(trunk_height, xp.float32), terrain_heights)
        height_noise = noise_level * self._noise.height_noise * privileged.TERRAIN_SCALE
        # float32 draws: T_t's 187 values per world make this the largest noise draw of a step.
        noisy_terrain = terrain + (2.0 * self._rng.random(tuple(terrain.shape), dtype=np.float32) - 1.0) * float(
            height_noise
        )
        noise_free = {"policy": observation, "force": force, "state": state, "terrain": terrain}
        critic = xp.concat([xp.astype(noise_free[part], xp.float32, copy=False) for part in CRITIC_PARTS], axis=-1)
        groups = {
            "policy": policy,
            "history": history,
            "force": to_float32_tensor(noisy_force),
            "terrain": to_float32_tensor(noisy_terrain),
            "state": to_float32_tensor(state),
            "critic": to_float32_tensor(critic),
        }
        groups = {name: value for name, value in groups.items() if name in self._groups}
        return TensorDict(groups, batch_size=[self._num_worlds], device=self._device)
