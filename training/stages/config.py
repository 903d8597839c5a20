"""Configuration of the training stages (teacher PPO, student distillation, residual PPO), apart from the env's.

A preset file (training/presets/<name>.yaml) holds an ``env:`` section (training.env.config) and one
section per stage; each section only names what differs from the defaults below, which are the
paper's (PPO table, network table). Unknown keys and wrong types are errors that name them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from paloco_drake.typed_yaml import (
    ConfigError,
    from_plain,
    require,
    require_fraction,
    require_layers,
    require_non_negative,
    require_one_of,
    require_positive,
)
from paloco_drake.variants import TEACHER_VARIANTS
from training.env.config import EnvConfig, load_env_config
from training.typed_config import read_preset


@dataclass(frozen=True)
class PpoConfig:
    """rsl_rl PPO hyper-parameters (the paper's PPO table)."""

    num_steps_per_env: int = 24
    """Rollout length per world and iteration (batch = num_envs x this)."""
    num_learning_epochs: int = 5
    num_mini_batches: int = 4
    """The paper's mini-batch is 4096 x 6 of a 4096 x 24 batch, i.e. 4 mini-batches (its authors' code: 6)."""
    clip_param: float = 0.2
    gamma: float = 0.99
    lam: float = 0.95
    value_loss_coef: float = 1.0
    entropy_coef: float = 0.01
    learning_rate: float = 1.0e-3
    """Initial learning rate, adapted to desired_kl."""
    schedule: str = "adaptive"
    desired_kl: float = 0.01
    max_grad_norm: float = 1.0
    use_clipped_value_loss: bool = True
    init_noise_std: float = 1.0
    """Initial standard deviation of the Gaussian actions."""
    mirror_augmentation: bool = False
    """Append each mini-batch's left-right mirror (training.algorithms.symmetry) to it: the policy and value
    losses see both sides of the robot (not in the paper)."""
    mirror_loss_coefficient: float = 0.0
    """Weight of rsl_rl's mirror loss, MSE(pi(mirror o), mirror pi(o)) on the action means; 0: none."""

    def __post_init__(self) -> None:
        require_positive(self, "num_steps_per_env", "num_learning_epochs", "num_mini_batches", "clip_param")
        require_non_negative(self, "mirror_loss_coefficient")
        require_positive(self, "learning_rate", "desired_kl", "max_grad_norm", "init_noise_std")
        require(0.0 < self.gamma <= 1.0, "gamma", self.gamma, "must be in (0, 1]")
        require_fraction(self, "lam")
        require_non_negative(self, "value_loss_coef", "entropy_coef")
        require_one_of(self, "schedule", ("adaptive", "fixed"))


@dataclass(frozen=True)
class TeacherNetworkConfig:
    """Hidden layers (ELU everywhere); the paper's network table by default."""

    actor_hidden: tuple[int, ...] = (512, 256, 128)
    critic_hidden: tuple[int, ...] = (512, 256, 128)
    terrain_encoder_hidden: tuple[int, ...] = (256, 128)
    state_encoder_hidden: tuple[int, ...] = (64, 32)
    force_encoder_hidden: tuple[int, ...] = (64, 32)
    single_encoder_hidden: tuple[int, ...] = (256, 128)
    """SEFA's one encoder."""

    def __post_init__(self) -> None:
        require_layers(
            self,
            "actor_hidden",
            "critic_hidden",
            "terrain_encoder_hidden",
            "state_encoder_hidden",
            "force_encoder_hidden",
            "single_encoder_hidden",
        )

    def encoder_sizes(self) -> dict[str, Any]:
        return {
            "terrain_hidden": list(self.terrain_encoder_hidden),
            "state_hidden": list(self.state_encoder_hidden),
            "force_hidden": list(self.force_encoder_hidden),
            "single_hidden": list(self.single_encoder_hidden),
        }


@dataclass(frozen=True)
class TeacherStageConfig:
    iterations: int = 6000
    """PPO iterations of a run (the paper's 6000 per stage)."""
    checkpoint_interval: int = 50
    """Iterations between checkpoints (and one at the end, or when interrupted)."""
    ppo: PpoConfig = field(default_factory=PpoConfig)
    networks: TeacherNetworkConfig = field(default_factory=TeacherNetworkConfig)

    def __post_init__(self) -> None:
        require_positive(self, "iterations", "checkpoint_interval")


@dataclass(frozen=True)
class StudentStageConfig:
    """Latent distillation (training.algorithms.distillation.LatentDistillation); the authors' values by default."""

    iterations: int = 6000
    """Distillation iterations (rollout + update) of a run."""
    checkpoint_interval: int = 50
    """Iterations between checkpoints (and one at the end, or when interrupted)."""
    num_steps_per_env: int = 24
    """Rollout length per world and iteration, acted by the student."""
    num_learning_epochs: int = 1
    """Passes over a rollout per update."""
    gradient_length: int = 4
    """Time steps (each a batch of all worlds) whose losses are summed into one gradient step; a divisor of
    num_learning_epochs x num_steps_per_env, else rsl_rl leaves the remainder unused (6 steps per iteration here)."""
    learning_rate: float = 1.0e-4
    """lr0 of the exponential schedule lr = lr0 * learning_rate_decay^(updates / learning_rate_decay_every)."""
    learning_rate_decay: float = 0.995
    learning_rate_decay_every: int = 10
    """Updates per decay factor (the authors' 0.995 every 10 updates)."""
    latent_loss_weight: float = 1.0
    """Weight of MSE(l_teacher, l_student) beside MSE(a_teacher, a_student)."""
    mirror_augmentation: bool = False
    """Append each mini-batch's left-right mirror, labelled with the mirror of the teacher's actions (not in the
    paper; training.algorithms.distillation)."""
    max_grad_norm: float = 1.0
    """Gradient-norm clip of a step; 0 disables it."""
    history_hidden: tuple[int, ...] = (1024, 512, 256)
    """Hidden layers of E^H on the flattened H_t (50 x 45 = 2250 inputs). pi^S takes the teacher's shape."""
    teacher_policy: str = ""
    """The teacher: a teacher run folder, a shipped policy name or a teacher policy file; --teacher overrides it."""

    def __post_init__(self) -> None:
        require_positive(self, "iterations", "checkpoint_interval", "num_steps_per_env", "num_learning_epochs")
        require_positive(self, "gradient_length", "learning_rate", "learning_rate_decay_every")
        require(
            0.0 < self.learning_rate_decay <= 1.0, "learning_rate_decay", self.learning_rate_decay, "must be in (0, 1]"
        )
        require_non_negative(self, "latent_loss_weight", "max_grad_norm")
        require_layers(self, "history_hidden")


@dataclass(frozen=True)
class ResidualPpoConfig(PpoConfig):
    """PPO of the residual stage: the teacher's table with a small initial action noise."""

    init_noise_std: float = 0.25
    """Initial std of the Gaussian on the env action a_s + 0.4 a_r (0.06 rad at the joints): the student already
    walks, so exploration starts near it (a teacher starts at 1.0)."""


@dataclass(frozen=True)
class ResidualStageConfig:
    iterations: int = 6000
    """PPO iterations of a run (the paper's 6000 per stage)."""
    checkpoint_interval: int = 50
    ppo: ResidualPpoConfig = field(default_factory=ResidualPpoConfig)
    residual_hidden: tuple[int, ...] = (256, 128, 64)
    """Hidden layers of R(o_t, l_t) -> 12 (the paper's network table)."""
    critic_hidden: tuple[int, ...] = (512, 256, 128)
    """Critic layers when no teacher critic is available to start from (else the teacher critic's shape)."""
    student_policy: str = ""
    """The student: a student run folder, a shipped policy name or a student policy file; --student overrides it."""

    def __post_init__(self) -> None:
        require_positive(self, "iterations", "checkpoint_interval")
        require_layers(self, "residual_hidden", "critic_hidden")


STAGE_CONFIGS: dict[str, type] = {
    "teacher": TeacherStageConfig,
    "student": StudentStageConfig,
    "residual": ResidualStageConfig,
}


def load_stage_config(stage: str, preset_or_path: str | Path) -> tuple[EnvConfig, Any]:
    """(env config, stage config) of a preset's ``env:`` and ``<stage>:`` sections."""
    path, document = read_preset(preset_or_path)
    try:
        stage_config = from_plain(STAGE_CONFIGS[stage], document.get(stage) or {}, stage)
    except ConfigError as error:
        raise ConfigError(f"{path}: {error}") from None
    return load_env_config(path), stage_config


def check_teacher_variant(variant: str, where: str = "variant") -> None:
    if variant not in TEACHER_VARIANTS:
        raise ConfigError(f"{where}: unknown teacher variant {variant!r}; one of {', '.join(TEACHER_VARIANTS)}")


def ppo_algorithm_config(ppo: PpoConfig) -> dict[str, Any]:
    """The ``algorithm`` section of rsl_rl's train_cfg for its PPO."""
    return {
        "class_name": "training.algorithms.ppo:MirrorPPO",
        "num_learning_epochs": ppo.num_learning_epochs,
        "num_mini_batches": ppo.num_mini_batches,
        "clip_param": ppo.clip_param,
        "gamma": ppo.gamma,
        "lam": ppo.lam,
        "value_loss_coef": ppo.value_loss_coef,
        "entropy_coef": ppo.entropy_coef,
        "learning_rate": ppo.learning_rate,
        "max_grad_norm": ppo.max_grad_norm,
        "use_clipped_value_loss": ppo.use_clipped_value_loss,
        "schedule": ppo.schedule,
        "desired_kl": ppo.desired_kl,
        "symmetry_cfg": (
            {
                "data_augmentation_func": "training.algorithms.symmetry:mirror_augmentation",
                "use_data_augmentation": ppo.mirror_augmentation,
                "use_mirror_loss": ppo.mirror_loss_coefficient > 0.0,
                "mirror_loss_coeff": ppo.mirror_loss_coefficient,
            }
            if ppo.mirror_augmentation or ppo.mirror_loss_coefficient > 0.0
            else None
        ),
    }


def rsl_rl_teacher_config(variant: str, stage: TeacherStageConfig) -> dict[str, Any]:
    """The train_cfg dict of rsl_rl's OnPolicyRunner for a teacher variant."""
    check_teacher_variant(variant)
    ppo, networks = stage.ppo, stage.networks
    return {
        "num_steps_per_env": ppo.num_steps_per_env,
        "save_interval": stage.checkpoint_interval,
        "obs_groups": {"actor": ["policy", "force", "terrain", "state"], "critic": ["critic"]},
        "logger": "tensorboard",
        "check_for_nan": True,
        "algorithm": ppo_algorithm_config(ppo),
        "actor": {
            "class_name": "training.modules.teacher:TeacherActorModel",
            "variant": variant,
            "hidden_dims": list(networks.actor_hidden),
            "activation": "elu",
            "encoder_sizes": networks.encoder_sizes(),
            "distribution_cfg": {"class_name": "GaussianDistribution", "init_std": ppo.init_noise_std},
        },
        "critic": {
            "class_name": "training.modules.teacher:PrivilegedCriticModel",
            "hidden_dims": list(networks.critic_hidden),
            "activation": "elu",
            "exclude_force": variant == "robust",
        },
    }


def rsl_rl_student_config(
    stage: StudentStageConfig, teacher_actor_kwargs: dict[str, Any], latent_dim: int
) -> dict[str, Any]:
    """The train_cfg dict of a distillation run: the student rolls out, the (deterministic) teacher labels.

    teacher_actor_kwargs: TeacherActorModel keyword arguments (variant, hidden_dims, activation, encoder_sizes)
    of the teacher being distilled; pi^S takes its hidden layers so that it can be warm-started from pi^T.
    """
    return {
        "num_steps_per_env": stage.num_steps_per_env,
        "save_interval": stage.checkpoint_interval,
        "obs_groups": {"student": ["history"], "teacher": ["policy", "force", "terrain", "state"]},
        "logger": "tensorboard",
        "check_for_nan": True,
        "algorithm": {
            "class_name": "training.algorithms.distillation:LatentDistillation",
            "num_learning_epochs": stage.num_learning_epochs,
            "gradient_length": stage.gradient_length,
            "learning_rate": stage.learning_rate,
            "learning_rate_decay": stage.learning_rate_decay,
            "learning_rate_decay_every": stage.learning_rate_decay_every,
            "latent_loss_weight": stage.latent_loss_weight,
            "mirror_augmentation": stage.mirror_augmentation,
            "max_grad_norm": stage.max_grad_norm or None,
        },
        "student": {
            "class_name": "training.modules.student:StudentActorModel",
            "latent_dim": latent_dim,
            "history_hidden": list(stage.history_hidden),
            "hidden_dims": list(teacher_actor_kwargs["hidden_dims"]),
            "activation": teacher_actor_kwargs["activation"],
        },
        "teacher": {"class_name": "training.modules.teacher:TeacherActorModel", **teacher_actor_kwargs},
    }


def rsl_rl_residual_config(
    stage: ResidualStageConfig,
    student_kwargs: dict[str, Any],
    critic_hidden: tuple[int, ...] | list[int],
    critic_exclude_force: bool,
) -> dict[str, Any]:
    """The train_cfg dict of the residual stage: PPO on R with the student frozen inside the actor."""
    ppo = stage.ppo
    return {
        "num_steps_per_env": ppo.num_steps_per_env,
        "save_interval": stage.checkpoint_interval,
        "obs_groups": {"actor": ["history"], "critic": ["critic"]},
        "logger": "tensorboard",
        "check_for_nan": True,
        "algorithm": ppo_algorithm_config(ppo),
        "actor": {
            "class_name": "training.modules.student:ResidualActorModel",
            "student_kwargs": dict(student_kwargs),
            "hidden_dims": list(stage.residual_hidden),
            "activation": "elu",
            "distribution_cfg": {"class_name": "GaussianDistribution", "init_std": ppo.init_noise_std},
        },
        "critic": {
            "class_name": "training.modules.teacher:PrivilegedCriticModel",
            "hidden_dims": list(critic_hidden),
            "activation": "elu",
            "exclude_force": bool(critic_exclude_force),
        },
    }
