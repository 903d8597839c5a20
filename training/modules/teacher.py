"""rsl_rl model classes for the three teachers: the library's encoders in front of rsl_rl's MLP actor.

PPO, storage and the runner stay rsl_rl's; only the actor's latent differs from a plain
MLPModel: latent = (o_t, encoder(F_t, T_t, S_t)). The encoders are the library's
(``paloco_drake.policy.teacher``), so a trained teacher converts to a torch-only
``TeacherPolicy`` that loads without rsl_rl.
"""

from __future__ import annotations

import dataclasses

import torch
from rsl_rl.models import MLPModel
from tensordict import TensorDict

from paloco_drake.action import DEFAULT_ACTION_CLIP
from paloco_drake.observation import OBSERVATION_SIZE
from paloco_drake.policy.teacher import (
    ENCODERS,
    FORCE_SIZE,
    STATE_SIZE,
    TERRAIN_SIZE,
    EncoderSizes,
    SingleEncoder,
    TeacherPolicy,
    make_encoder,
)
from paloco_drake.privileged import ACTUATOR_OBSERVATION_SIZE as ACTUATOR_SIZE

OBSERVATION_GROUP = "policy"
FORCE_GROUP = "force"
TERRAIN_GROUP = "terrain"
STATE_GROUP = "state"
TEACHER_ACTOR_GROUPS = (OBSERVATION_GROUP, FORCE_GROUP, TERRAIN_GROUP, STATE_GROUP)
CRITIC_FORCE_COLUMNS = slice(OBSERVATION_SIZE, OBSERVATION_SIZE + FORCE_SIZE)
"""F_t's columns in the env's critic group (o_t, F_t, S_t, T_t)."""


def encoder_sizes_from_config(encoder_sizes: dict | None) -> EncoderSizes:
    """EncoderSizes from a plain dict (lists become tuples); unknown keys are an error."""
    values = dict(encoder_sizes or {})
    known = set(EncoderSizes.__dataclass_fields__)
    unknown = sorted(set(values) - known)
    if unknown:
        raise ValueError(f"unknown encoder size keys {unknown}; known: {sorted(known)}")
    return EncoderSizes(**{key: tuple(value) if isinstance(value, list) else value for key, value in values.items()})


def with_state_input(encoder_state: dict[str, torch.Tensor], variant: str, state_input: int) -> dict[str, torch.Tensor]:
    """A teacher encoder's weights (encoder.state_dict()) made to read a state group of state_input values: a
    teacher of S_t alone starts reading S_t with A_t through zero weights on A_t's columns, so that it acts as
    before until training moves them. Weights that already fit are returned as they are."""
    weights = dict(encoder_state)
    # The first layer that reads the state group, and where the state group's columns start in its input:
    # SEFA's one encoder reads (T_t, S_t, F_t), the others' state encoder S_t alone.
    single = ENCODERS[variant] is SingleEncoder
    key, start = ("encoder.0.weight", TERRAIN_SIZE) if single else ("state_encoder.0.weight", 0)
    layer = weights[key]
    old_input = layer.shape[1] - (TERRAIN_SIZE + FORCE_SIZE if single else 0)
    if old_input == state_input:
        return weights
    if (old_input, state_input) != (STATE_SIZE, STATE_SIZE + ACTUATOR_SIZE):
        raise ValueError(f"a teacher reading {old_input} state values cannot be made to read {state_input}")
    stop = start + old_input
    zeros = layer.new_zeros(layer.shape[0], ACTUATOR_SIZE)
    weights[key] = torch.cat([layer[:, :stop], zeros, layer[:, stop:]], dim=1)
    return weights


class TeacherActorModel(MLPModel):
    """Gaussian teacher actor pi^T(o_t, l), l = encoder(F_t, T_t, S_t), for rsl_rl's PPO.

    The actor observation set must list the groups ``policy``, ``force``, ``terrain`` and
    ``state`` (the Robust variant's encoder ignores ``force``).
    """

    def __init__(
        self,
        obs: TensorDict,
        obs_groups: dict[str, list[str]],
        obs_set: str,
        output_dim: int,
        variant: str = "paloco",
        hidden_dims: tuple[int, ...] | list[int] = (512, 256, 128),
        activation: str = "elu",
        obs_normalization: bool = False,
        distribution_cfg: dict | None = None,
        encoder_sizes: dict | None = None,
    ) -> None:
        if obs_normalization:
            raise ValueError("TeacherActorModel does not normalize observations (the env scales them)")
        # The state encoder takes the env's state group as it is: S_t, or S_t with A_t.
        state_size = int(obs[STATE_GROUP].shape[-1])
        if "state_input" in (encoder_sizes or {}) and int(encoder_sizes["state_input"]) != state_size:
            raise ValueError(
                f"the teacher's state encoder takes {encoder_sizes['state_input']} values but the env's state group "
                f"has {state_size} (env.domain_randomization.actuators.observed decides whether A_t follows S_t)"
            )
        sizes = dataclasses.replace(encoder_sizes_from_config(encoder_sizes), state_input=state_size)
        encoder = make_encoder(variant, sizes, activation)
        self._observation_dim = int(obs[OBSERVATION_GROUP].shape[-1])
        self._encoder_latent_dim = int(encoder.latent_dim)
        self._action_dim = int(output_dim)
        super().__init__(obs, obs_groups, obs_set, output_dim, hidden_dims, activation, False, distribution_cfg)
        self.variant = variant
        self.encoder_sizes = sizes
        self.hidden_dims = tuple(hidden_dims)
        self.activation = activation
        self.encoder = encoder

    def _get_obs_dim(self, obs: TensorDict, obs_groups: dict[str, list[str]], obs_set: str) -> tuple[list[str], int]:
        groups = list(obs_groups[obs_set])
        missing = [group for group in TEACHER_ACTOR_GROUPS if group not in groups]
        if missing:
            raise ValueError(f"the teacher actor needs the observation groups {missing} in obs_groups[{obs_set!r}]")
        return groups, sum(int(obs[group].shape[-1]) for group in groups)

    def _get_latent_dim(self) -> int:
        return self._observation_dim + self._encoder_latent_dim

    def privileged_latent(self, obs: TensorDict) -> torch.Tensor:
        """l = encoder(F_t, T_t, S_t), the latent the student imitates."""
        return self.encoder(obs[FORCE_GROUP], obs[TERRAIN_GROUP], obs[STATE_GROUP])

    def get_latent(self, obs: TensorDict, masks: torch.Tensor | None = None, hidden_state=None) -> torch.Tensor:
        return torch.cat([obs[OBSERVATION_GROUP], self.privileged_latent(obs)], dim=-1)

    def to_teacher_policy(self, action_clip: float = DEFAULT_ACTION_CLIP) -> TeacherPolicy:
        """The deterministic teacher as a torch-only module (mean action, clipped as the env clips)."""
        policy = TeacherPolicy(**self.teacher_policy_kwargs(action_clip))
        policy.encoder.load_state_dict(self.encoder.state_dict())
        policy.actor.load_state_dict(self.mlp.state_dict())
        return policy.eval()

    def teacher_policy_kwargs(self, action_clip: float = DEFAULT_ACTION_CLIP) -> dict:
        """Plain keyword arguments of the equivalent TeacherPolicy (what a policy file stores); `action_clip` is
        the training env's."""
        return {
            "variant": self.variant,
            "observation_size": self._observation_dim,
            "action_size": self._action_dim,
            "actor_hidden": list(self.hidden_dims),
            "encoder_sizes": {
                key: list(value) if isinstance(value, tuple) else value
                for key, value in dataclasses.asdict(self.encoder_sizes).items()
            },
            "activation": self.activation,
            "action_clip": float(action_clip),
        }

    def as_jit(self) -> torch.nn.Module:
        return self.to_teacher_policy()

    def as_onnx(self, verbose: bool) -> torch.nn.Module:
        return self.to_teacher_policy()


class PrivilegedCriticModel(MLPModel):
    """The asymmetric critic V(o_t, F_t, S_t, T_t) on the env's ``critic`` group.

    With ``exclude_force`` (the Robust baseline, which sees no force information anywhere)
    the F_t columns of the group are dropped.
    """

    def __init__(
        self,
        obs: TensorDict,
        obs_groups: dict[str, list[str]],
        obs_set: str,
        output_dim: int,
        hidden_dims: tuple[int, ...] | list[int] = (512, 256, 128),
        activation: str = "elu",
        obs_normalization: bool = False,
        distribution_cfg: dict | None = None,
        exclude_force: bool = False,
    ) -> None:
        if obs_normalization:
            raise ValueError("PrivilegedCriticModel does not normalize observations (the env scales them)")
        self.exclude_force = bool(exclude_force)
        super().__init__(obs, obs_groups, obs_set, output_dim, hidden_dims, activation, False, distribution_cfg)
        keep = torch.ones(self.obs_dim, dtype=torch.bool)
        if self.exclude_force:
            keep[CRITIC_FORCE_COLUMNS] = False
        self.register_buffer("kept_columns", torch.nonzero(keep).flatten(), persistent=False)

    def _get_latent_dim(self) -> int:
        return self.obs_dim - (CRITIC_FORCE_COLUMNS.stop - CRITIC_FORCE_COLUMNS.start if self.exclude_force else 0)

    def get_latent(self, obs: TensorDict, masks: torch.Tensor | None = None, hidden_state=None) -> torch.Tensor:
        latent = super().get_latent(obs, masks, hidden_state)
        return latent.index_select(-1, self.kept_columns) if self.exclude_force else latent
