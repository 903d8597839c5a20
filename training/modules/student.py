"""rsl_rl model classes for the student and the residual stages, around the library's deployable modules."""

from __future__ import annotations

import torch
from rsl_rl.models import MLPModel
from rsl_rl.modules import HiddenState
from tensordict import TensorDict

from paloco_drake.action import ACTION_SCALE, RESIDUAL_ACTION_SCALE
from paloco_drake.observation import HISTORY_LENGTH, OBSERVATION_SIZE
from paloco_drake.policy.student import ResidualPolicy, StudentPolicy
from training.modules.teacher import TeacherActorModel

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
        return _check_history_group(obs, obs_groups, obs_set)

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


def _check_history_group(obs: TensorDict, obs_groups: dict[str, list[str]], obs_set: str) -> tuple[list[str], int]:
    groups = list(obs_groups[obs_set])
    if groups != [HISTORY_GROUP]:
        raise ValueError(f"the model reads only the {HISTORY_GROUP!r} group, got obs_groups[{obs_set!r}] = {groups}")
    if tuple(obs[HISTORY_GROUP].shape[1:]) != (HISTORY_LENGTH, OBSERVATION_SIZE):
        raise ValueError(f"the history group must be (N, {HISTORY_LENGTH}, {OBSERVATION_SIZE})")
    return groups, HISTORY_LENGTH * OBSERVATION_SIZE


class ResidualActorModel(MLPModel):
    """Gaussian actor of the residual stage: mean a = a_s + 0.4 R(o_t, l_t), the student frozen inside.

    ``self.mlp`` is R; the student (E^H and pi^S, a ``StudentPolicy``) has requires_grad False and is
    evaluated without a graph, so PPO's optimizer and gradient clip touch only R and the std. The
    Gaussian is over the env action, which ``joint_targets_from_action`` maps to
    q* = q_default + s (0.25 a_s + 0.1 a_r): 0.4 = RESIDUAL_ACTION_SCALE / ACTION_SCALE. R's last layer
    starts at zero, so the stage starts from the student's behaviour exactly.
    """

    def __init__(
        self,
        obs: TensorDict,
        obs_groups: dict[str, list[str]],
        obs_set: str,
        output_dim: int,
        student_kwargs: dict | None = None,
        hidden_dims: tuple[int, ...] | list[int] = (256, 128, 64),
        activation: str = "elu",
        obs_normalization: bool = False,
        distribution_cfg: dict | None = None,
    ) -> None:
        if obs_normalization:
            raise ValueError("ResidualActorModel does not normalize observations (the env scales them)")
        student = StudentPolicy(**(student_kwargs or {}))
        self._student_latent_dim = student.latent_dim
        super().__init__(obs, obs_groups, obs_set, output_dim, hidden_dims, activation, False, distribution_cfg)
        if self.distribution is not None and self.distribution.input_dim != output_dim:
            raise ValueError("ResidualActorModel needs a distribution whose parameters are the mean only (scalar std)")
        self.hidden_dims = tuple(hidden_dims)
        self.activation = activation
        self.residual_weight = RESIDUAL_ACTION_SCALE / ACTION_SCALE
        self.student = student.requires_grad_(False)
        last_layer = [module for module in self.mlp if isinstance(module, torch.nn.Linear)][-1]
        torch.nn.init.zeros_(last_layer.weight)
        torch.nn.init.zeros_(last_layer.bias)

    def _get_obs_dim(self, obs: TensorDict, obs_groups: dict[str, list[str]], obs_set: str) -> tuple[list[str], int]:
        return _check_history_group(obs, obs_groups, obs_set)

    def _get_latent_dim(self) -> int:
        return OBSERVATION_SIZE + self._student_latent_dim

    def load_student(self, student: StudentPolicy) -> None:
        """Copies a trained student's weights in (they stay frozen)."""
        self.student.load_state_dict(student.state_dict())

    def student_and_residual(self, obs: TensorDict) -> tuple[torch.Tensor, torch.Tensor]:
        """(a_s, R(o_t, l_t)); the student part carries no graph."""
        history = obs[HISTORY_GROUP]
        with torch.no_grad():
            latent = self.student.latent(history)
            student_action = self.student.act(history, latent)
        residual = self.mlp(torch.cat([history[:, -1, :], latent], dim=-1))
        return student_action, residual

    def forward(
        self,
        obs: TensorDict,
        masks: torch.Tensor | None = None,
        hidden_state: HiddenState = None,
        stochastic_output: bool = False,
    ) -> torch.Tensor:
        student_action, residual = self.student_and_residual(obs)
        mean = student_action + self.residual_weight * residual
        if self.distribution is None:
            return mean
        if stochastic_output:
            self.distribution.update(mean)
            return self.distribution.sample()
        return self.distribution.deterministic_output(mean)

    def train(self, mode: bool = True) -> ResidualActorModel:
        super().train(mode)
        self.student.eval()  # frozen: always in inference behaviour
        return self

    def to_residual_policy(self) -> ResidualPolicy:
        policy = ResidualPolicy(self.student.policy_kwargs(), self.hidden_dims, self.activation)
        policy.student.load_state_dict(self.student.state_dict())
        policy.residual.load_state_dict(self.mlp.state_dict())
        return policy.eval()

    def as_jit(self) -> torch.nn.Module:
        return self.to_residual_policy()

    def as_onnx(self, verbose: bool) -> torch.nn.Module:
        return self.to_residual_policy()
