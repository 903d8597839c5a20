"""Privileged encoders of the three teachers (torch only).

Every encoder module maps the privileged groups (force F_t, terrain T_t, state S_t, with the
joints' and motors' A_t appended where ``EncoderSizes.state_input`` says so; sizes in
``paloco_drake.privileged``) to the latent l that the teacher's
base policy pi^T reads beside o_t, and that the student learns to predict:

- ``MultiEncoder`` (PA-LOCO / MEFA): E^T(T_t) -> l^T (16), E^S(S_t) -> l^S (3),
  E^F(F_t) -> l^F (3); each encoder sees only its own group. l = (l^T, l^S, l^F), 22.
- ``SingleEncoder`` (SEFA): one MLP on (T_t, S_t, F_t) -> 22.
- ``RobustEncoder`` (Robust): E^T and E^S only; F_t is never read. l = (l^T, l^S), 19.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import torch

from paloco_drake.action import DEFAULT_ACTION_CLIP, validated_action_clip
from paloco_drake.policy.networks import mlp
from paloco_drake.privileged import FORCE_OBSERVATION_SIZE as FORCE_SIZE
from paloco_drake.privileged import STATE_INPUT_SIZES
from paloco_drake.privileged import STATE_OBSERVATION_SIZE as STATE_SIZE
from paloco_drake.privileged import TERRAIN_OBSERVATION_SIZE as TERRAIN_SIZE
from paloco_drake.variants import TEACHER_VARIANTS


@dataclass(frozen=True)
class EncoderSizes:
    """Hidden layers and latent sizes (the paper's network table by default)."""

    terrain_hidden: tuple[int, ...] = (256, 128)
    terrain_latent: int = 16
    state_hidden: tuple[int, ...] = (64, 32)
    state_latent: int = 3
    force_hidden: tuple[int, ...] = (64, 32)
    force_latent: int = 3
    single_hidden: tuple[int, ...] = (256, 128)
    """SEFA's one encoder."""
    state_input: int = STATE_SIZE
    """The state group's size: S_t (28), or S_t followed by A_t (40) for a teacher that observes its joints and
    motors. Policy files written before A_t existed have no such key and read 28."""

    def __post_init__(self) -> None:
        if self.state_input not in STATE_INPUT_SIZES:
            raise ValueError(
                f"state_input must be one of {STATE_INPUT_SIZES} (S_t, S_t with A_t), got {self.state_input}"
            )


class MultiEncoder(torch.nn.Module):
    """PA-LOCO's three separate encoders."""

    reads_force = True

    def __init__(self, sizes: EncoderSizes = EncoderSizes(), activation: str = "elu"):
        super().__init__()
        self.terrain_encoder = mlp(TERRAIN_SIZE, sizes.terrain_hidden, sizes.terrain_latent, activation)
        self.state_encoder = mlp(sizes.state_input, sizes.state_hidden, sizes.state_latent, activation)
        self.force_encoder = mlp(FORCE_SIZE, sizes.force_hidden, sizes.force_latent, activation)
        self.latent_dim = sizes.terrain_latent + sizes.state_latent + sizes.force_latent
        self.latent_slices = {
            "terrain": slice(0, sizes.terrain_latent),
            "state": slice(sizes.terrain_latent, sizes.terrain_latent + sizes.state_latent),
            "force": slice(sizes.terrain_latent + sizes.state_latent, self.latent_dim),
        }

    def encoder_latents(
        self, force: torch.Tensor, terrain: torch.Tensor, state: torch.Tensor
    ) -> dict[str, torch.Tensor]:
        """Each encoder's own latent, by the name of its group (latent_slices' keys, in l's order)."""
        return {
            "terrain": self.terrain_encoder(terrain),
            "state": self.state_encoder(state),
            "force": self.force_encoder(force),
        }

    def forward(self, force: torch.Tensor, terrain: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        return torch.cat(list(self.encoder_latents(force, terrain, state).values()), dim=-1)


class SingleEncoder(torch.nn.Module):
    """SEFA's single encoder on all privileged information."""

    reads_force = True

    def __init__(self, sizes: EncoderSizes = EncoderSizes(), activation: str = "elu"):
        super().__init__()
        self.latent_dim = sizes.terrain_latent + sizes.state_latent + sizes.force_latent
        input_size = TERRAIN_SIZE + sizes.state_input + FORCE_SIZE
        self.encoder = mlp(input_size, sizes.single_hidden, self.latent_dim, activation)
        self.latent_slices = {"single": slice(0, self.latent_dim)}

    def encoder_latents(
        self, force: torch.Tensor, terrain: torch.Tensor, state: torch.Tensor
    ) -> dict[str, torch.Tensor]:
        """The one encoder's latent, named "single" (latent_slices' key)."""
        return {"single": self(force, terrain, state)}

    def forward(self, force: torch.Tensor, terrain: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        return self.encoder(torch.cat([terrain, state, force], dim=-1))


class RobustEncoder(torch.nn.Module):
    """The Robust baseline: terrain and state encoders, no force information."""

    reads_force = False

    def __init__(self, sizes: EncoderSizes = EncoderSizes(), activation: str = "elu"):
        super().__init__()
        self.terrain_encoder = mlp(TERRAIN_SIZE, sizes.terrain_hidden, sizes.terrain_latent, activation)
        self.state_encoder = mlp(sizes.state_input, sizes.state_hidden, sizes.state_latent, activation)
        self.latent_dim = sizes.terrain_latent + sizes.state_latent
        self.latent_slices = {"terrain": slice(0, sizes.terrain_latent), "state": slice(sizes.terrain_latent, None)}

    def encoder_latents(
        self, force: torch.Tensor | None, terrain: torch.Tensor, state: torch.Tensor
    ) -> dict[str, torch.Tensor]:
        """Each encoder's own latent, by the name of its group (latent_slices' keys, in l's order)."""
        return {"terrain": self.terrain_encoder(terrain), "state": self.state_encoder(state)}

    def forward(self, force: torch.Tensor | None, terrain: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        return torch.cat(list(self.encoder_latents(force, terrain, state).values()), dim=-1)


ENCODERS: dict[str, type[torch.nn.Module]] = dict(
    zip(TEACHER_VARIANTS, (MultiEncoder, SingleEncoder, RobustEncoder), strict=True)
)
"""Teacher variant (paloco_drake.variants) -> its encoder module."""


def make_encoder(variant: str, sizes: EncoderSizes = EncoderSizes(), activation: str = "elu") -> torch.nn.Module:
    if variant not in ENCODERS:
        raise ValueError(f"unknown teacher variant {variant!r}; choose one of {', '.join(ENCODERS)}")
    return ENCODERS[variant](sizes, activation)


class TeacherPolicy(torch.nn.Module):
    """pi^T(o_t, l) with l = encoder(F_t, T_t, S_t): the deterministic teacher, for evaluation and export."""

    def __init__(
        self,
        variant: str,
        observation_size: int,
        action_size: int,
        actor_hidden: Sequence[int] = (512, 256, 128),
        encoder_sizes: dict | None = None,
        activation: str = "elu",
        action_clip: float = DEFAULT_ACTION_CLIP,
    ):
        super().__init__()
        self.action_clip = validated_action_clip(action_clip)
        """The env's clip in training (paloco_drake.action); the action is clipped to +-this."""
        self.variant = variant
        sizes = EncoderSizes(
            **{key: tuple(v) if isinstance(v, list) else v for key, v in (encoder_sizes or {}).items()}
        )
        self.encoder = make_encoder(variant, sizes, activation)
        self.state_size = sizes.state_input
        """The state group this teacher reads: S_t (28) or S_t with A_t (40)."""
        self.actor = mlp(observation_size + self.encoder.latent_dim, actor_hidden, action_size, activation)

    def latent(self, force: torch.Tensor, terrain: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        return self.encoder(force, terrain, state)

    def encoder_latents(
        self, force: torch.Tensor, terrain: torch.Tensor, state: torch.Tensor
    ) -> dict[str, torch.Tensor]:
        """Each of the encoder's own latents by group name (force, terrain, state; single for SEFA's one
        encoder): the parts of latent(...) at ``encoder.latent_slices``."""
        return self.encoder.encoder_latents(force, terrain, state)

    def forward(
        self, observation: torch.Tensor, force: torch.Tensor, terrain: torch.Tensor, state: torch.Tensor
    ) -> torch.Tensor:
        action = self.actor(torch.cat([observation, self.encoder(force, terrain, state)], dim=-1))
        return action.clamp(-self.action_clip, self.action_clip)
