"""The student and residual stages end to end with the smoke preset, and the residual actor's action mix."""

from pathlib import Path

import pytest
import torch
import yaml
from tensordict import TensorDict

from paloco_drake.action import joint_targets_from_action
from paloco_drake.observation import OBSERVATION_SIZE
from paloco_drake.policies import load_policy_file
from paloco_drake.policy.student import ResidualPolicy, StudentPolicy
from paloco_drake.privileged import FORCE_OBSERVATION_SIZE as FORCE_SIZE
from paloco_drake.privileged import TERRAIN_OBSERVATION_SIZE as TERRAIN_SIZE
from training import train
from training.modules.student import ResidualActorModel
from training.stages.checkpoints import load_checkpoint
from training.stages.run_folder import newest_checkpoint, open_run, policy_from_checkpoint


def _train(*arguments: str) -> int:
    return train.main([*arguments, "--no-progress"])


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """A smoke teacher, its student and a residual on the student, trained once for the module."""
    root = tmp_path_factory.mktemp("stages")
    assert _train("teacher", "--preset", "smoke", "--run-dir", str(root / "teacher")) == 0
    assert (
        _train("student", "--teacher", str(root / "teacher"), "--preset", "smoke", "--run-dir", str(root / "student"))
        == 0
    )
    assert (
        _train("residual", "--student", str(root / "student"), "--preset", "smoke", "--run-dir", str(root / "residual"))
        == 0
    )
    return root


def test_student_smoke_run_writes_checkpoints_tensorboard_and_a_student_policy(runs):
    run = runs / "student"
    saved = yaml.safe_load((run / "config.yaml").read_text())
    assert saved["stage"] == "student" and saved["variant"] == "paloco"
    assert saved["teacher"] == str((runs / "teacher").resolve())
    assert newest_checkpoint(run).name == "checkpoint_000002.pt"
    assert list(run.glob("events.out.tfevents.*"))
    policy = load_policy_file(run / "policy.pt")
    assert type(policy) is StudentPolicy
    assert policy.history_hidden == (32, 16)  # the smoke preset's E^H
    # The checkpoint's student is the saved policy.
    from_checkpoint, *_ = policy_from_checkpoint(open_run(run, "student"))
    history = torch.randn(3, 50, 45)
    torch.testing.assert_close(from_checkpoint(history), policy(history), rtol=0, atol=0)


def test_student_resume_continues_and_the_learning_rate_keeps_decaying(runs, tmp_path):
    import shutil

    run = tmp_path / "student"
    shutil.copytree(runs / "student", run)
    before = load_checkpoint(newest_checkpoint(run))
    assert _train("student", "--resume", str(run), "--iterations", "1") == 0
    after = load_checkpoint(newest_checkpoint(run))
    assert after["completed_iterations"] == 3
    assert after["learning_rate"] < before["learning_rate"]  # lr0 * 0.995^(updates / 10)
    assert after["algorithm"]["optimizer_state_dict"]["state"]


@pytest.mark.parametrize("variant", ["sefa", "robust"])
def test_student_of_each_teacher_variant(variant, tmp_path):
    assert (
        _train(
            "teacher", "--variant", variant, "--preset", "smoke", "--run-dir", str(tmp_path / "t"), "--iterations", "1"
        )
        == 0
    )
    assert (
        _train(
            "student",
            "--variant",
            variant,
            "--teacher",
            str(tmp_path / "t"),
            "--preset",
            "smoke",
            "--run-dir",
            str(tmp_path / "s"),
            "--iterations",
            "1",
        )
        == 0
    )
    policy = load_policy_file(tmp_path / "s" / "policy.pt")
    assert policy.latent_dim == (19 if variant == "robust" else 22)


def test_student_from_the_shipped_teacher_policy_and_a_variant_mismatch_is_an_error(tmp_path, capsys):
    run = tmp_path / "s"
    assert (
        _train(
            "student", "--teacher", "paloco_teacher", "--preset", "smoke", "--run-dir", str(run), "--iterations", "1"
        )
        == 0
    )
    assert yaml.safe_load((run / "config.yaml").read_text())["teacher"] == "paloco_teacher"
    capsys.readouterr()
    assert (
        _train(
            "student",
            "--variant",
            "sefa",
            "--teacher",
            "paloco_teacher",
            "--preset",
            "smoke",
            "--run-dir",
            str(tmp_path / "other"),
        )
        == 2
    )
    assert "is 'paloco'" in capsys.readouterr().err
    assert _train("student", "--preset", "smoke", "--run-dir", str(tmp_path / "none")) == 2


def test_residual_smoke_run_keeps_the_student_frozen_and_starts_from_the_teacher_critic(runs):
    run = runs / "residual"
    saved = yaml.safe_load((run / "config.yaml").read_text())
    assert saved["critic_from"] == str((runs / "teacher").resolve())
    assert saved["critic_hidden"] == [32, 16]  # the teacher's critic shape, not the residual section's fallback
    assert newest_checkpoint(run).name == "checkpoint_000002.pt"
    residual = load_policy_file(run / "policy.pt")
    student = load_policy_file(runs / "student" / "policy.pt")
    assert isinstance(residual, ResidualPolicy)
    # Two PPO iterations later the student inside is bit for bit the student run's.
    for name, tensor in student.state_dict().items():
        torch.testing.assert_close(residual.student.state_dict()[name], tensor, rtol=0, atol=0, msg=name)
    actor = load_checkpoint(newest_checkpoint(run))["algorithm"]["actor_state_dict"]
    for name, tensor in student.state_dict().items():
        torch.testing.assert_close(actor[f"student.{name}"], tensor, rtol=0, atol=0, msg=name)
    # ... while R did learn something (its last layer started at zero).
    assert any(value.abs().sum() > 0 for name, value in residual.residual.state_dict().items() if name.startswith("4."))


def test_residual_resume(runs, tmp_path):
    import shutil

    run = tmp_path / "residual"
    shutil.copytree(runs / "residual", run)
    assert _train("residual", "--resume", str(run), "--iterations", "1") == 0
    assert load_checkpoint(newest_checkpoint(run))["completed_iterations"] == 3


def _residual_actor() -> tuple[ResidualActorModel, TensorDict]:
    torch.manual_seed(0)
    obs = TensorDict({"history": torch.randn(4, 50, 45)}, batch_size=[4])
    student_kwargs = {"history_hidden": [32], "actor_hidden": [32]}
    actor = ResidualActorModel(
        obs,
        {"actor": ["history"]},
        "actor",
        12,
        student_kwargs=student_kwargs,
        hidden_dims=(16,),
        distribution_cfg={"class_name": "GaussianDistribution", "init_std": 0.25},
    )
    return actor, obs


def test_residual_actor_starts_as_the_student_and_mixes_a_s_plus_0_4_a_r():
    actor, obs = _residual_actor()
    history = obs["history"]
    student_action = actor.student(history)
    torch.testing.assert_close(actor(obs), student_action, rtol=0, atol=0)  # R's last layer starts at zero
    for parameter in actor.mlp.parameters():
        torch.nn.init.normal_(parameter)
    residual_action = actor.mlp(torch.cat([history[:, -1], actor.student.latent(history)], dim=-1))
    mean = actor(obs).detach()
    torch.testing.assert_close(mean, (student_action + 0.4 * residual_action).detach())
    # q* = q_default + s (0.25 a_s + 0.1 a_r), through the library's one action mapping.
    torch.testing.assert_close(
        torch.as_tensor(joint_targets_from_action(mean.double().numpy())),
        torch.as_tensor(
            joint_targets_from_action(
                student_action.detach().double().numpy(), residual_action=residual_action.detach().double().numpy()
            )
        ),
        rtol=0,
        atol=1e-6,
    )
    # The deployable ResidualPolicy gives the same action.
    torch.testing.assert_close(actor.to_residual_policy()(history), mean, rtol=0, atol=1e-6)


def test_residual_actor_optimizer_steps_leave_the_student_unchanged():
    actor, obs = _residual_actor()
    frozen = {name: tensor.clone() for name, tensor in actor.student.state_dict().items()}
    assert not any(parameter.requires_grad for parameter in actor.student.parameters())
    optimizer = torch.optim.Adam(actor.parameters(), lr=1e-2)
    for _ in range(3):
        actor.train()
        actions = actor(obs, stochastic_output=True)
        loss = -actor.get_output_log_prob(actions.detach()).mean() + actor(obs).pow(2).mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    for name, tensor in actor.student.state_dict().items():
        torch.testing.assert_close(tensor, frozen[name], rtol=0, atol=0, msg=name)
    assert actor.mlp[0].weight.grad is not None


@pytest.mark.parametrize("preset", ["paper", "cpu", "smoke"])
def test_every_preset_has_student_and_residual_sections(preset):
    from training.stages.config import load_stage_config

    _, student = load_stage_config("student", preset)
    _, residual = load_stage_config("residual", preset)
    assert student.learning_rate == 1e-4 and student.learning_rate_decay == 0.995
    assert student.learning_rate_decay_every == 10 and student.latent_loss_weight == 1.0
    assert residual.ppo.init_noise_std == 0.25  # the residual's own default survives a partial ppo section
    if preset == "paper":
        assert student.history_hidden == (1024, 512, 256) and residual.residual_hidden == (256, 128, 64)


def test_stages_start_from_the_teacher_and_the_student(runs, tmp_path, monkeypatch):
    """What each stage holds when its first iteration starts: the teacher's weights, the warm start, the critic."""
    from training.stages.runner import TrainingRunner

    starts = []
    original_learn = TrainingRunner.learn

    def recording_learn(self, *args, **kwargs):
        models = ("student_state_dict", "teacher_state_dict", "actor_state_dict", "critic_state_dict")
        saved = self.alg.save()
        starts.append({key: {name: t.clone() for name, t in saved[key].items()} for key in models if key in saved})
        return original_learn(self, *args, **kwargs)

    monkeypatch.setattr(TrainingRunner, "learn", recording_learn)
    teacher_run = runs / "teacher"
    arguments = ["--preset", "smoke", "--iterations", "1"]
    assert _train("student", "--teacher", str(teacher_run), "--run-dir", str(tmp_path / "s"), *arguments) == 0
    assert _train("residual", "--student", str(tmp_path / "s"), "--run-dir", str(tmp_path / "r"), *arguments) == 0
    student_start, residual_start = starts

    teacher_checkpoint = load_checkpoint(newest_checkpoint(teacher_run))["algorithm"]
    teacher_actor = teacher_checkpoint["actor_state_dict"]
    for name, tensor in student_start["teacher_state_dict"].items():
        torch.testing.assert_close(tensor, teacher_actor[name], rtol=0, atol=0, msg=name)  # the teacher's weights
    for name, tensor in student_start["student_state_dict"].items():
        if name.startswith("mlp."):
            torch.testing.assert_close(tensor, teacher_actor[name], rtol=0, atol=0, msg=name)  # pi^S <- pi^T

    for name, tensor in residual_start["critic_state_dict"].items():
        torch.testing.assert_close(tensor, teacher_checkpoint["critic_state_dict"][name], rtol=0, atol=0, msg=name)
    student = load_policy_file(tmp_path / "s" / "policy.pt")
    for name, tensor in student.state_dict().items():
        torch.testing.assert_close(residual_start["actor_state_dict"][f"student.{name}"], tensor, rtol=0, atol=0)


@pytest.mark.parametrize("stage", ["student", "residual"])
def test_export_from_a_checkpoint_of_each_stage_gives_the_saved_policy(runs, stage, tmp_path):
    from training import export

    out = tmp_path / f"{stage}.pt"
    assert export.main(["--run", str(runs / stage), "--out", str(out)]) == 0
    exported, saved = load_policy_file(out), load_policy_file(runs / stage / "policy.pt")
    assert type(exported) is type(saved)
    history = torch.randn(3, 50, 45, generator=torch.Generator().manual_seed(2))
    torch.testing.assert_close(exported(history), saved(history), rtol=0, atol=0)


@pytest.mark.parametrize("stage", ["teacher", "student", "residual"])
def test_a_policy_file_carries_the_action_clip_of_its_runs_env(runs, stage, tmp_path):
    """The exported module clips as the env of its run did, so that Drake (which reads the file) clips alike."""
    import shutil

    from paloco_drake.policies import read_policy_payload
    from training import export

    run = tmp_path / stage
    shutil.copytree(runs / stage, run)
    config = yaml.safe_load((run / "config.yaml").read_text())
    assert config["env"]["action_clip"] == 100.0  # the smoke preset's, the authors' clip
    config["env"]["action_clip"] = 0.05
    (run / "config.yaml").write_text(yaml.safe_dump(config))
    out = tmp_path / "policy.pt"
    assert export.main(["--run", str(run), "--out", str(out)]) == 0
    assert read_policy_payload(out)["kwargs"]["action_clip"] == 0.05
    module = load_policy_file(out)
    assert module.action_clip == 0.05
    if stage == "residual":
        assert module.student.action_clip == 0.05
    if stage == "teacher":
        inputs = [torch.randn(64, size) for size in (OBSERVATION_SIZE, FORCE_SIZE, TERRAIN_SIZE, module.state_size)]
    else:
        inputs = [torch.randn(64, 50, 45, generator=torch.Generator().manual_seed(3))]
    with torch.inference_mode():
        action = module(*inputs)
    assert action.abs().max() == pytest.approx(0.05) and (action.abs() < 0.05).any()


@pytest.mark.slow
def test_evaluate_reports_imitation_errors_against_the_teacher(runs, capsys):
    import json

    from training import evaluate

    student, teacher = str(runs / "student" / "policy.pt"), str(runs / "teacher" / "policy.pt")
    common = ["--preset", "smoke", "--num-envs", "4", "--duration", "1.0", "--settle", "0.2", "--json"]
    assert evaluate.main(["--policy", student, "--teacher", teacher, *common]) == 0
    figures = json.loads(capsys.readouterr().out)
    assert figures["imitation_latent_mse"] > 0.0 and figures["imitation_action_mse"] > 0.0
    residual = str(runs / "residual" / "policy.pt")
    assert evaluate.main(["--policy", residual, "--teacher", teacher, *common]) == 0
    # The residual run's student is the student run's (frozen), so its imitation errors are the student's own
    # on the residual's rollout: finite, and positive.
    assert json.loads(capsys.readouterr().out)["imitation_latent_mse"] > 0.0
    assert evaluate.main(["--policy", teacher, "--teacher", teacher, *common]) == 2
    assert "needs a student or residual --policy" in capsys.readouterr().err


def test_stages_from_a_chosen_teacher_checkpoint(runs, tmp_path, monkeypatch):
    """--teacher RUN/checkpoint_<i>.pt: the student distils that checkpoint's actor, under its curricula, and
    the residual on that student takes the same checkpoint's critic."""
    import shutil

    from training.stages.runner import TrainingRunner

    teacher_run = tmp_path / "teacher"
    shutil.copytree(runs / "teacher", teacher_run)  # the module's run stays as it is
    chosen, newest = teacher_run / "checkpoint_000001.pt", newest_checkpoint(teacher_run)
    assert chosen != newest
    chosen_payload = load_checkpoint(chosen)
    chosen_payload["env_curriculum"]["max_force_xy"] = 17.0  # a mark that only this checkpoint carries
    torch.save(chosen_payload, chosen)
    chosen_algorithm = chosen_payload["algorithm"]
    newest_actor = load_checkpoint(newest)["algorithm"]["actor_state_dict"]
    assert any(not torch.equal(chosen_algorithm["actor_state_dict"][name], t) for name, t in newest_actor.items())

    starts = []
    original_learn = TrainingRunner.learn

    def recording_learn(self, *args, **kwargs):
        saved = self.alg.save()
        models = ("teacher_state_dict", "critic_state_dict")
        starts.append(
            {
                "models": {key: {n: t.clone() for n, t in saved[key].items()} for key in models if key in saved},
                "max_force_xy": self.env.max_force_xy,
            }
        )
        return original_learn(self, *args, **kwargs)

    monkeypatch.setattr(TrainingRunner, "learn", recording_learn)
    arguments = ["--preset", "smoke", "--iterations", "1"]
    assert _train("student", "--teacher", str(chosen), "--run-dir", str(tmp_path / "s"), *arguments) == 0
    assert yaml.safe_load((tmp_path / "s" / "config.yaml").read_text())["teacher"] == str(chosen.resolve())
    assert _train("residual", "--student", str(tmp_path / "s"), "--run-dir", str(tmp_path / "r"), *arguments) == 0
    assert yaml.safe_load((tmp_path / "r" / "config.yaml").read_text())["critic_from"] == str(chosen.resolve())
    student_start, residual_start = starts

    assert student_start["max_force_xy"] == 17.0 and residual_start["max_force_xy"] == 17.0
    for name, tensor in student_start["models"]["teacher_state_dict"].items():
        torch.testing.assert_close(tensor, chosen_algorithm["actor_state_dict"][name], rtol=0, atol=0, msg=name)
    for name, tensor in residual_start["models"]["critic_state_dict"].items():
        torch.testing.assert_close(tensor, chosen_algorithm["critic_state_dict"][name], rtol=0, atol=0, msg=name)


def test_a_later_stage_that_takes_the_teachers_curricula_holds_its_terrain_levels():
    from training.env.config import load_env_config
    from training.env.go1_env import Go1MujocoEnv
    from training.stages.launch import continue_curricula

    teacher_env = Go1MujocoEnv(load_env_config("smoke", {"num_envs": 4}))
    teacher_env.curricula.terrain_levels[:] = [1, 1, 0, 1]
    stage_env = Go1MujocoEnv(load_env_config("smoke", {"num_envs": 4, "terrain": {"warm_start_hold": 10.0}}))
    continue_curricula(stage_env, teacher_env.curriculum_state())
    assert stage_env.curricula.terrain_levels.tolist() == [1, 1, 0, 1]
    assert stage_env.curricula.demotion_hold_steps == 500


def test_a_line_whose_teacher_observes_a_t_carries_it_through_the_student_and_the_residual(tmp_path, capsys):
    """A teacher trained with A_t: its student's env gives A_t for the teacher to label with, whatever the preset
    says, and the residual's critic (the teacher's) reads the teacher's critic group; the policies load and act."""
    preset = tmp_path / "observed.yaml"
    document = yaml.safe_load((Path(train.__file__).parent / "presets" / "smoke.yaml").read_text())
    document["env"]["domain_randomization"] = {"actuators": {"joint_damping": [0.0, 2.0], "observed": True}}
    preset.write_text(yaml.safe_dump(document))
    assert _train("teacher", "--preset", str(preset), "--run-dir", str(tmp_path / "teacher")) == 0
    teacher = load_policy_file(tmp_path / "teacher" / "policy.pt")
    assert teacher.state_size == 40
    # The student and the residual under the plain smoke preset (no A_t there).
    arguments = ["--preset", "smoke", "--iterations", "1"]
    assert _train("student", "--teacher", str(tmp_path / "teacher"), "--run-dir", str(tmp_path / "s"), *arguments) == 0
    assert "actuators.observed set to True: the teacher reads a state group of 40 values" in capsys.readouterr().out
    saved = yaml.safe_load((tmp_path / "s" / "config.yaml").read_text())
    assert saved["env"]["domain_randomization"]["actuators"]["observed"] is True
    assert _train("residual", "--student", str(tmp_path / "s"), "--run-dir", str(tmp_path / "r"), *arguments) == 0
    assert "actuators.observed set to True: the critic is the teacher run" in capsys.readouterr().out
    residual = load_policy_file(tmp_path / "r" / "policy.pt")
    assert residual(torch.zeros(2, 50, 45)).shape == (2, 12)
    # Widening goes one way only: a teacher of A_t cannot start a run without it.
    other = ["teacher", "--preset", "smoke", "--run-dir", str(tmp_path / "narrow"), "--iterations", "1"]
    assert _train(*other, "--init-from", str(tmp_path / "teacher" / "policy.pt")) == 2
    assert "cannot be made to read 28" in capsys.readouterr().err
