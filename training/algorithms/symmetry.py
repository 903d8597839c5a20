"""Left-right mirror augmentation of PPO mini-batches, for rsl_rl's Symmetry extension.

rsl_rl's PPO (``symmetry_cfg``) appends to each mini-batch its mirrored observations and actions (Mittal et al.,
ICRA 2024); this module supplies the mirror of the env's observation groups, from paloco_drake.symmetry. A
policy trained so walks the same on both sides of its body: without it the cpu teachers turned under a zero
yaw-rate command (-0.03 rad/s) and loaded their front feet unequally (duty factors 0.35 right, 0.48 left).
Augmentation alone hardly moves a policy that is far from symmetric (a mirrored sample's PPO ratio is then near 0);
rsl_rl's mirror loss (PpoConfig.mirror_loss_coefficient) does
(experiments/shipped_policies_fine_tune_chain/generation5.md).
"""

from __future__ import annotations

from functools import lru_cache

import torch
from tensordict import TensorDict

from paloco_drake import privileged, symmetry
from paloco_drake.observation import OBSERVATION_SIZE
from training.env.observations import CRITIC_PARTS


@lru_cache(maxsize=4)
def _critic_mirror(critic_size: int) -> symmetry.SignedPermutation:
    state_size = (
        critic_size - OBSERVATION_SIZE - privileged.FORCE_OBSERVATION_SIZE - privileged.TERRAIN_OBSERVATION_SIZE
    )
    parts = {
        "policy": symmetry.OBSERVATION,
        "force": symmetry.FORCE,
        "state": symmetry.state_mirror(state_size),
        "terrain": symmetry.TERRAIN,
    }
    return symmetry.concatenate([parts[name] for name in CRITIC_PARTS])


def mirror_group(name: str, values: torch.Tensor) -> torch.Tensor:
    """The mirror of one observation group of the env (training.env.observations.OBSERVATION_GROUPS)."""
    if name in ("policy", "history"):  # history: (..., 50, 45)
        return symmetry.OBSERVATION(values)
    if name == "force":
        return symmetry.FORCE(values)
    if name == "terrain":
        return symmetry.TERRAIN(values)
    if name == "state":
        return symmetry.state_mirror(values.shape[-1])(values)
    if name == "critic":
        return _critic_mirror(values.shape[-1])(values)
    raise KeyError(f"no mirror for the observation group {name!r}")


def mirror_observations(observations: TensorDict) -> TensorDict:
    """Every group of a batch of observations, mirrored."""
    return TensorDict(
        {name: mirror_group(name, values) for name, values in observations.items()},
        batch_size=observations.batch_size,
        device=observations.device,
    )


def mirror_augmentation(
    env=None, obs: TensorDict | None = None, actions: torch.Tensor | None = None
) -> tuple[TensorDict | None, torch.Tensor | None]:
    """rsl_rl's data_augmentation_func: (obs; mirrored obs) and (actions; mirrored actions) along the batch, or
    None for an argument that is None."""
    augmented_obs = None if obs is None else torch.cat([obs, mirror_observations(obs)], dim=0)
    augmented_actions = None if actions is None else torch.cat([actions, symmetry.ACTION(actions)], dim=0)
    return augmented_obs, augmented_actions
