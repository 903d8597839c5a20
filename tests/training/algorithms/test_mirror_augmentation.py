"""Mirror augmentation: the env's mirrored trajectories are its own, and rsl_rl's PPO trains with the mirror."""

import numpy as np
import pytest
import torch
import yaml
from tensordict import TensorDict

from paloco_drake import privileged, symmetry
from training.algorithms.symmetry import mirror_augmentation, mirror_observations
from training.env.config import load_env_config
from training.env.go1_env import Go1MujocoEnv
from training.stages.config import PpoConfig, ppo_algorithm_config

IDENTICAL_WORLDS = {
    "num_envs": 2,
    "episode_length": 10.0,
    "spawn_random_yaw": False,
    "terrain": {"mode": "flat"},
    "noise": {"noise_level": 0.0},
    "commands": {"resampling_time": 100.0},
    "perturbation": {"kick_interval": 0.0, "max_force_xy_start": 0.0, "force_z": 0.0},
    "domain_randomization": {
        "added_mass": [0.0, 0.0],
        "com_displacement": [0.0, 0.0],
        "friction": [1.0, 1.0],
        "actuators": {"joint_damping": [0.5, 0.5], "observed": True},
    },
}


FOOT_FORCES = np.arange(45 + 30, 45 + 30 + 28)[privileged.STATE_SLICES["foot_contact_forces"]]
"""The critic's columns of S_t's foot contact forces."""


def _mirrored_rollout(mirror_actions, steps: int = 40) -> tuple[float, float]:
    """Largest |critic_1 - mirror(critic_0)| over a rollout where world 1 acts mirror_actions(world 0's): over the
    foot contact forces (N / 100), and over every other value."""
    env = Go1MujocoEnv(load_env_config("smoke", IDENTICAL_WORLDS))
    env.commands[0] = [0.6, 0.3, 0.5]
    env.commands[1] = env.commands[0] * [1.0, -1.0, -1.0]
    rng = np.random.default_rng(0)
    action = np.zeros(12)
    largest_force, largest = 0.0, 0.0
    others = np.setdiff1d(np.arange(env.get_observations()["critic"].shape[1]), FOOT_FORCES)
    for _ in range(steps):
        action = 0.8 * action + 0.2 * rng.normal(0.0, 1.0, size=12)  # a smooth gait-like excitation
        actions = torch.from_numpy(np.stack([action, mirror_actions(action)]).astype(np.float32))
        observations, _, dones, _ = env.step(actions)
        assert not dones.any()
        critic = observations["critic"].numpy().astype(float)
        error = np.abs(critic[1] - symmetry_of_critic(critic[0]))
        largest_force = max(largest_force, float(error[FOOT_FORCES].max()))
        largest = max(largest, float(error[others].max()))
    return largest_force, largest


def symmetry_of_critic(critic: np.ndarray) -> np.ndarray:
    return mirror_observations_of({"critic": torch.from_numpy(critic[None])})["critic"][0].numpy()


def mirror_observations_of(groups: dict) -> TensorDict:
    return mirror_observations(TensorDict(groups, batch_size=[1]))


def test_a_mirrored_action_sequence_gives_the_mirrored_trajectory_in_the_env():
    # Every critic value (o_t, F_t, S_t with A_t, T_t) of world 1 is the mirror of world 0's for 0.8 s. The model
    # is symmetric but for its trunk and calf COMs (y = 2 and 1 mm), which shift touch-downs enough to show in the
    # impact peaks of the foot forces (measured: 18 N at most, 0.05 elsewhere). Legs not swapped, or every sign
    # flipped, are off by far more.
    largest_force, largest = _mirrored_rollout(symmetry.ACTION)
    assert largest < 0.1 and largest_force < 0.3
    for broken in (lambda action: action, symmetry.SignedPermutation(symmetry.ACTION.source, -symmetry.ACTION.sign)):
        assert _mirrored_rollout(broken)[1] > 0.5


def test_the_augmentation_doubles_the_batch_with_each_groups_mirror():
    env = Go1MujocoEnv(
        load_env_config("smoke", {"num_envs": 3, "domain_randomization": {"actuators": {"observed": True}}})
    )
    observations = env.get_observations()
    actions = torch.randn(3, 12)
    augmented, augmented_actions = mirror_augmentation(env=env, obs=observations, actions=actions)
    assert augmented.batch_size[0] == 6 and augmented_actions.shape == (6, 12)
    torch.testing.assert_close(augmented[:3]["critic"], observations["critic"])
    torch.testing.assert_close(augmented[3:]["policy"], symmetry.OBSERVATION(observations["policy"]))
    torch.testing.assert_close(augmented[3:]["history"][:, -1], symmetry.OBSERVATION(observations["policy"]))
    torch.testing.assert_close(augmented[3:]["state"], symmetry.STATE_WITH_ACTUATORS(observations["state"]))
    torch.testing.assert_close(augmented_actions[3:], symmetry.ACTION(actions))
    # The critic's parts are mirrored where they lie in it.
    critic = augmented[3:]["critic"]
    torch.testing.assert_close(critic[:, :45], symmetry.OBSERVATION(observations["critic"][:, :45]))
    torch.testing.assert_close(critic[:, -187:], symmetry.TERRAIN(observations["critic"][:, -187:]))
    assert mirror_augmentation(env=env, obs=None, actions=actions)[0] is None
    with pytest.raises(KeyError, match="no mirror for the observation group 'camera'"):
        mirror_observations_of({"camera": torch.zeros(1, 4)})


def test_the_ppo_config_turns_rsl_rls_symmetry_on():
    assert ppo_algorithm_config(PpoConfig())["symmetry_cfg"] is None
    config = ppo_algorithm_config(PpoConfig(mirror_augmentation=True))["symmetry_cfg"]
    assert config["use_data_augmentation"] and not config["use_mirror_loss"]
    assert config["data_augmentation_func"] == "training.algorithms.symmetry:mirror_augmentation"
    assert ppo_algorithm_config(PpoConfig(mirror_loss_coefficient=0.1))["symmetry_cfg"]["use_mirror_loss"]


def test_a_teacher_run_with_mirror_augmentation_trains_and_logs_the_mirror_loss(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    from training import train
    from training.typed_config import read_preset

    _, document = read_preset("smoke")
    document["teacher"]["ppo"]["mirror_augmentation"] = True
    preset = tmp_path / "mirrored.yaml"
    preset.write_text(yaml.safe_dump(document))
    run = tmp_path / "run"
    assert train.main(["teacher", "--preset", str(preset), "--run-dir", str(run), "--no-progress"]) == 0
    events = EventAccumulator(str(next(run.glob("events.out.tfevents*"))))
    events.Reload()
    mirror_losses = [scalar.value for scalar in events.Scalars("Loss/symmetry")]
    assert len(mirror_losses) == 2 and all(np.isfinite(mirror_losses))


def test_a_student_run_with_mirror_augmentation_trains_and_logs_its_mirror_error(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    from training import train
    from training.typed_config import read_preset

    _, document = read_preset("smoke")
    document.setdefault("student", {})["mirror_augmentation"] = True
    preset = tmp_path / "mirrored.yaml"
    preset.write_text(yaml.safe_dump(document))
    run = tmp_path / "run"
    arguments = ["student", "--teacher", "paloco_teacher", "--preset", str(preset), "--run-dir", str(run)]
    assert train.main([*arguments, "--no-progress"]) == 0
    events = EventAccumulator(str(next(run.glob("events.out.tfevents*"))))
    events.Reload()
    mirror_errors = [scalar.value for scalar in events.Scalars("Loss/mirror")]
    assert len(mirror_errors) >= 1 and all(np.isfinite(mirror_errors))
    assert yaml.safe_load((run / "config.yaml").read_text())["student"]["mirror_augmentation"] is True


def _mirror_loss_and_gradients(extension, actor, observations: TensorDict) -> tuple[float, list[torch.Tensor]]:
    """The extension's mirror loss after a PPO-style stochastic pass over the augmented batch, and its gradient
    (none when the loss is only logged)."""
    from types import SimpleNamespace

    augmented, _ = mirror_augmentation(obs=observations)
    actor(augmented, stochastic_output=True)
    loss = extension.compute_loss(actor, SimpleNamespace(observations=augmented), observations.batch_size[0])
    if not loss.requires_grad:
        return float(loss), []
    parameters = [parameter for parameter in actor.parameters() if parameter.requires_grad]
    gradients = torch.autograd.grad(loss, parameters, allow_unused=True)
    return float(loss), [torch.zeros_like(p) if g is None else g for p, g in zip(parameters, gradients)]


def _mirror_extensions(**flags):
    from rsl_rl.extensions import Symmetry

    from training.algorithms.ppo import SharedForwardSymmetry

    arguments = dict(env=None, data_augmentation_func=mirror_augmentation, mirror_loss_coeff=0.1, **flags)
    return Symmetry(**arguments), SharedForwardSymmetry(**arguments)


def _small_actor(observations: TensorDict):
    from rsl_rl.models import MLPModel

    torch.manual_seed(3)
    return MLPModel(
        observations,
        {"actor": ["policy"]},
        "actor",
        12,
        hidden_dims=[32, 32],
        distribution_cfg={"class_name": "GaussianDistribution", "init_std": 0.5},
    )


def test_the_shared_forward_mirror_loss_and_its_gradient_are_rsl_rls():
    from paloco_drake.observation import OBSERVATION_SIZE

    observations = TensorDict({"policy": torch.randn(64, OBSERVATION_SIZE)}, batch_size=[64])
    actor = _small_actor(observations)
    for flags in ({"use_data_augmentation": True, "use_mirror_loss": True}, {"use_data_augmentation": True}):
        reference, shared = _mirror_extensions(**flags)
        reference_loss, reference_gradients = _mirror_loss_and_gradients(reference, actor, observations)
        shared_loss, shared_gradients = _mirror_loss_and_gradients(shared, actor, observations)
        assert reference_loss > 1e-3  # an untrained actor is far from symmetric
        assert shared_loss == pytest.approx(reference_loss, rel=1e-6)
        for ours, theirs in zip(shared_gradients, reference_gradients):
            torch.testing.assert_close(ours, theirs, rtol=1e-5, atol=1e-8)
        assert len(shared_gradients) == len(reference_gradients)
        if flags.get("use_mirror_loss"):
            assert shared_gradients and max(float(gradient.abs().max()) for gradient in shared_gradients) > 1e-4


def test_the_shared_forward_mirror_loss_refuses_a_pass_over_another_batch():
    from types import SimpleNamespace

    from paloco_drake.observation import OBSERVATION_SIZE

    observations = TensorDict({"policy": torch.randn(8, OBSERVATION_SIZE)}, batch_size=[8])
    actor = _small_actor(observations)
    _, shared = _mirror_extensions(use_data_augmentation=True, use_mirror_loss=True)
    augmented, _ = mirror_augmentation(obs=observations)
    actor(observations, stochastic_output=True)  # the original half only
    with pytest.raises(RuntimeError, match="not on this augmented mini-batch's 16"):
        shared.compute_loss(actor, SimpleNamespace(observations=augmented), 8)


def test_the_teacher_ppo_is_mirror_ppo_with_the_shared_forward_extension():
    from rsl_rl.utils import resolve_callable

    from training.algorithms.ppo import MirrorPPO, SharedForwardSymmetry

    configuration = ppo_algorithm_config(PpoConfig(mirror_augmentation=True, mirror_loss_coefficient=0.1))
    assert resolve_callable(configuration["class_name"]) is MirrorPPO
    assert issubclass(SharedForwardSymmetry, __import__("rsl_rl").extensions.Symmetry)
