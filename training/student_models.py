"""rsl_rl model classes for the student and the residual stages, around the library's deployable modules."""

from __future__ import annotations

import torch
from rsl_rl.models import MLPModel
from tensordict import TensorDict

from paloco_drake.observation import HISTORY_LENGTH, OBSERVATION_SIZE
from paloco_drake.policy.student import StudentPolicy
from training.teacher_models import TeacherActorModel

HISTORY_GROUP = "history"


class StudentActorModel(MLPModel):
    """Student pi^S(o_t, E^H(H_t)), o_t being the newest row of H_t; deterministic by default.

    The actor MLP has the teacher's shape so that it can be warm-started from it
    (``warm_start_from``); the history encoder E^H is new.
    """

    def __init__(
        self,
        obs: TensorDict,
        obs_groups: dict[str, list[str]],
        obs_set: str,
        output_dim: int,
        latent_dim: int = 22,
        history_hidden: tuple[int, ...] | list[int] = (1024, 512, 256),
        hidden_dims: tuple[int, ...] | list[int] = (512, 256, 128),
        activation: str = "elu",
        obs_normalization: bool = False,
        distribution_cfg: dict | None = None,
    ) -> None:
        if obs_normalization:
            raise ValueError("StudentActorModel does not normalize observations (the env scales them)")
        self._latent_dim = int(latent_dim)
        super().__init__(obs, obs_groups, obs_set, output_dim, hidden_dims, activation, False, distribution_cfg)
        self.history_hidden = tuple(history_hidden)
        self.hidden_dims = tuple(hidden_dims)
        self.activation = activation
        # The library's history encoder, so that to_student_policy is a plain state-dict copy.
        self.history_encoder = StudentPolicy(
            latent_dim, history_hidden, hidden_dims, HISTORY_LENGTH, activation
        ).history_encoder

    def _get_obs_dim(self, obs: TensorDict, obs_groups: dict[str, list[str]], obs_set: str) -> tuple[list[str], int]:
        groups = list(obs_groups[obs_set])
        if groups != [HISTORY_GROUP]:
            raise ValueError(
                f"the student reads only the {HISTORY_GROUP!r} group, got obs_groups[{obs_set!r}] = {groups}"
            )
        if tuple(obs[HISTORY_GROUP].shape[1:]) != (HISTORY_LENGTH, OBSERVATION_SIZE):
            raise ValueError(f"the history group must be (N, {HISTORY_LENGTH}, {OBSERVATION_SIZE})")
        return groups, HISTORY_LENGTH * OBSERVATION_SIZE

    def _get_latent_dim(self) -> int:
        return OBSERVATION_SIZE + self._latent_dim

    def history_latent(self, obs: TensorDict) -> torch.Tensor:
        history = obs[HISTORY_GROUP]
        return self.history_encoder(history.reshape(history.shape[0], -1))

    def get_latent(self, obs: TensorDict, masks: torch.Tensor | None = None, hidden_state=None) -> torch.Tensor:
        return torch.cat([obs[HISTORY_GROUP][:, -1, :], self.history_latent(obs)], dim=-1)

    def warm_start_from(self, teacher: TeacherActorModel) -> None:
        """Copies the teacher's base policy pi^T into pi^S (the paper's warm start)."""
        if teacher.encoder.latent_dim != self._latent_dim:
            raise ValueError(f"teacher latent {teacher.encoder.latent_dim} != student latent {self._latent_dim}")
        self.mlp.load_state_dict(teacher.mlp.state_dict())

    def to_student_policy(self) -> StudentPolicy:
        policy = StudentPolicy(self._latent_dim, self.history_hidden, self.hidden_dims, HISTORY_LENGTH, self.activation)
        policy.history_encoder.load_state_dict(self.history_encoder.state_dict())
        policy.actor.load_state_dict(self.mlp.state_dict())
        return policy.eval()

    @property
    def output_std(self) -> torch.Tensor:
        return self.distribution.std if self.distribution is not None else torch.zeros(1)

    def as_jit(self) -> torch.nn.Module:
        return self.to_student_policy()

    def as_onnx(self, verbose: bool) -> torch.nn.Module:
        return self.to_student_policy()
