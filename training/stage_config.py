"""Configuration of the training stages (teacher PPO; later student and residual), apart from the env's.

A preset file (training/presets/<name>.yaml) holds an ``env:`` section (training.config) and one
section per stage; each section only names what differs from the defaults below, which are the
paper's (PPO table, network table). Unknown keys and wrong types are errors that name them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from training.config import ConfigError, EnvConfig, config_from_dict, config_to_dict, load_env_config, read_preset

TEACHER_VARIANTS = ("paloco", "sefa", "robust")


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


@dataclass(frozen=True)
class TeacherRunConfig:
    """Everything a teacher run is made from; written beside its checkpoints as config.yaml."""

    env: EnvConfig
    teacher: TeacherStageConfig

    def to_dict(self) -> dict[str, Any]:
        return {"env": config_to_dict(self.env), "teacher": config_to_dict(self.teacher)}


def load_teacher_run_config(preset_or_path: str | Path) -> TeacherRunConfig:
    path, document = read_preset(preset_or_path)
    try:
        teacher = config_from_dict(TeacherStageConfig, document.get("teacher") or {}, "teacher")
    except ConfigError as error:
        raise ConfigError(f"{path}: {error}") from None
    return TeacherRunConfig(env=load_env_config(path), teacher=teacher)


def rsl_rl_teacher_config(variant: str, stage: TeacherStageConfig) -> dict[str, Any]:
    """The train_cfg dict of rsl_rl's OnPolicyRunner for a teacher variant."""
    if variant not in TEACHER_VARIANTS:
        raise ConfigError(f"unknown teacher variant {variant!r}; choose one of {', '.join(TEACHER_VARIANTS)}")
    ppo, networks = stage.ppo, stage.networks
    return {
        "num_steps_per_env": ppo.num_steps_per_env,
        "save_interval": stage.checkpoint_interval,
        "obs_groups": {"actor": ["policy", "force", "terrain", "state"], "critic": ["critic"]},
        "logger": "tensorboard",
        "check_for_nan": True,
        "algorithm": {
            "class_name": "PPO",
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
        },
        "actor": {
            "class_name": "training.teacher_models:TeacherActorModel",
            "variant": variant,
            "hidden_dims": list(networks.actor_hidden),
            "activation": "elu",
            "encoder_sizes": networks.encoder_sizes(),
            "distribution_cfg": {"class_name": "GaussianDistribution", "init_std": ppo.init_noise_std},
        },
        "critic": {
            "class_name": "training.teacher_models:PrivilegedCriticModel",
            "hidden_dims": list(networks.critic_hidden),
            "activation": "elu",
            "exclude_force": variant == "robust",
        },
    }
