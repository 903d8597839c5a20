"""The student: latent-distillation loss by hand, warm start, and the deployable modules."""

import pytest
import torch
from tensordict import TensorDict

from paloco_drake.action import joint_targets_from_action
from paloco_drake.policy.student import ResidualPolicy, StudentPolicy
from training.algorithms.distillation import LatentDistillation, latent_distillation_loss
from training.modules.student import StudentActorModel
from training.modules.teacher import TeacherActorModel


def test_latent_distillation_loss_by_hand():
    student_actions = torch.tensor([[1.0, 2.0], [0.0, 0.0]])
    teacher_actions = torch.tensor([[0.0, 2.0], [0.0, 2.0]])  # squared errors 1, 0, 0, 4 -> mean 1.25
    student_latents = torch.tensor([[0.5, 0.5, 0.5]])
    teacher_latents = torch.tensor([[0.5, -0.5, 1.5]])  # squared errors 0, 1, 1 -> mean 2/3
    total, action_term, latent_term = latent_distillation_loss(
        student_actions, teacher_actions, student_latents, teacher_latents, latent_loss_weight=3.0
    )
    assert action_term.item() == pytest.approx(1.25)
    assert latent_term.item() == pytest.approx(2.0 / 3.0)
    assert total.item() == pytest.approx(1.25 + 3.0 * 2.0 / 3.0)


def test_learning_rate_decays_as_the_authors_code():
    algorithm = LatentDistillation.__new__(LatentDistillation)
    algorithm.initial_learning_rate, algorithm.learning_rate_decay, algorithm.learning_rate_decay_every = (
        1e-4,
        0.995,
        10,
    )
    assert algorithm.scheduled_learning_rate(0) == pytest.approx(1e-4)
    assert algorithm.scheduled_learning_rate(100) == pytest.approx(1e-4 * 0.995**10)


def observations(batch=5):
    generator = torch.Generator().manual_seed(0)
    return TensorDict(
        {
            "policy": torch.randn(batch, 45, generator=generator),
            "history": torch.randn(batch, 50, 45, generator=generator),
            "force": torch.randn(batch, 30, generator=generator),
            "terrain": torch.randn(batch, 187, generator=generator),
            "state": torch.randn(batch, 28, generator=generator),
        },
        batch_size=[batch],
    )


def test_student_warm_start_and_deployable_conversion():
    obs = observations()
    teacher = TeacherActorModel(obs, {"teacher": ["policy", "force", "terrain", "state"]}, "teacher", 12)
    student = StudentActorModel(obs, {"student": ["history"]}, "student", 12, history_hidden=(64, 32))
    student.warm_start_from(teacher)
    for (name, a), (_, b) in zip(student.mlp.state_dict().items(), teacher.mlp.state_dict().items()):
        torch.testing.assert_close(a, b, msg=name)
    assert student.history_latent(obs).shape == (5, 22)
    policy = student.to_student_policy()
    torch.testing.assert_close(policy(obs["history"]), student(obs), rtol=0, atol=1e-6)
    torch.testing.assert_close(policy.latent(obs["history"]), student.history_latent(obs))
    with pytest.raises(ValueError, match="teacher latent"):
        robust = TeacherActorModel(
            obs, {"teacher": ["policy", "force", "terrain", "state"]}, "teacher", 12, variant="robust"
        )
        student.warm_start_from(robust)


def test_residual_policy_mixes_actions_as_the_paper():
    torch.manual_seed(0)
    student = StudentPolicy(history_hidden=(32,), actor_hidden=(32,))
    residual = ResidualPolicy(student, residual_hidden=(16,))
    history = torch.randn(3, 50, 45)
    latent = student.latent(history)
    a_student = student(history)
    a_residual = residual.residual_action(history, latent)
    mixed = residual(history)
    q_star = joint_targets_from_action(mixed.detach().double().numpy())
    # q* = q_default + s (0.25 a_student + 0.1 a_residual)
    expected = joint_targets_from_action(
        a_student.detach().double().numpy(), residual_action=a_residual.detach().double().numpy()
    )
    torch.testing.assert_close(torch.as_tensor(q_star), torch.as_tensor(expected), rtol=0, atol=1e-6)


class _FixedBatchStorage:
    """The part of rsl_rl's RolloutStorage an update reads: one fixed mini-batch per pass."""

    num_transitions_per_env = 1

    def __init__(self, batch):
        self.batch = batch

    def generator(self):
        yield self.batch

    def clear(self):
        pass


def _distilled_mirror_error(mirror_augmentation: bool) -> tuple[float, float]:
    """(student's mirror error, its logged value) after 300 updates on 8 fixed observations."""
    from types import SimpleNamespace

    from paloco_drake import symmetry

    torch.manual_seed(0)
    obs = observations(batch=8)
    groups = {"teacher": ["policy", "force", "terrain", "state"], "student": ["history"]}
    teacher = TeacherActorModel(obs, groups, "teacher", 12)
    student = StudentActorModel(obs, groups, "student", 12, history_hidden=(64, 32))
    with torch.no_grad():
        labels = teacher(obs)
    algorithm = LatentDistillation(
        student,
        teacher,
        _FixedBatchStorage(SimpleNamespace(observations=obs, privileged_actions=labels)),
        gradient_length=1,
        learning_rate=3e-3,
        learning_rate_decay=1.0,
        mirror_augmentation=mirror_augmentation,
    )
    for _ in range(300):
        logged = algorithm.update()
    from training.algorithms.symmetry import mirror_observations

    with torch.no_grad():
        error = torch.nn.functional.mse_loss(student(mirror_observations(obs)), symmetry.ACTION(student(obs)))
    return error.item(), logged["mirror"]


def test_mirror_augmentation_teaches_the_student_the_mirrored_gait():
    # The teacher is untrained, so not symmetric: only the augmentation makes pi(mirror o) = mirror pi(o).
    augmented, logged_augmented = _distilled_mirror_error(True)
    plain, logged_plain = _distilled_mirror_error(False)
    assert augmented < 0.02 * plain
    # The logged figure is the same measure (one update before the last weights).
    assert logged_augmented == pytest.approx(augmented, rel=0.3, abs=1e-5)
    assert logged_plain == pytest.approx(plain, rel=0.3)
