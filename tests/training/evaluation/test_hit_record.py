"""--record: a hit record's arrays and names, the pulse in its force input, latents of the inputs the policy was
given, and bad input refused before any work."""

import math

import numpy as np
import pytest
import torch

from paloco_drake import privileged
from paloco_drake.observation import HISTORY_LENGTH, OBSERVATION_SIZE
from paloco_drake.policies import load_policy
from training import evaluate
from training.evaluation.hit_record import RECORD_BEFORE_S, latent_reader, load_hit_record
from training.evaluation.protocols import IMPACT_OUTCOME_S, IMPACT_PULSE_S

IMPULSE_NS = 16.6
TRIALS = 2
DT = 0.02
ROWS = round(RECORD_BEFORE_S / DT) + round(IMPACT_OUTCOME_S / DT)
NOISE_BOUND_N = privileged.FORCE_NOISE * math.sqrt(3.0)
"""N; the most F_t's uniform noise (+-2 N a component) moves the norm of an entry."""


def _impact_record(directory, name: str, policy: str, *arguments: str) -> dict:
    path = directory / f"{name}.npz"
    command = ["--policy", policy, "--lateral-impulse", str(IMPULSE_NS), "--trials", str(TRIALS), "--json"]
    assert evaluate.main([*command, "--record", str(path), *arguments]) == 0
    return load_hit_record(path)


@pytest.fixture(scope="module")
def teacher_record(tmp_path_factory) -> dict:
    return _impact_record(tmp_path_factory.mktemp("record"), "intact", "paloco_teacher")


@pytest.fixture(scope="module")
def blind_force_record(tmp_path_factory) -> dict:
    return _impact_record(tmp_path_factory.mktemp("record"), "blind", "paloco_teacher", "--blind", "force")


def test_a_teacher_record_has_the_documented_arrays_and_metadata(teacher_record):
    record = teacher_record
    time = record["time_from_hit_s"]
    assert time.shape == (ROWS,)
    np.testing.assert_allclose(np.diff(time), DT)
    assert np.count_nonzero(time < 0) == round(RECORD_BEFORE_S / DT) and np.isclose(time[time >= 0][0], 0.0)
    assert record["hit_time_s"].shape == (TRIALS,) and np.all((record["hit_time_s"] >= 3) & (record["hit_time_s"] < 4))
    for name, shape in (
        ("force_observation_B", (TRIALS, ROWS, 3)),
        ("applied_force_W", (TRIALS, ROWS, 3)),
        ("v_WB_B", (TRIALS, ROWS, 3)),
        ("yaw_rate", (TRIALS, ROWS)),
        ("fallen", (TRIALS, ROWS)),
        ("teacher_latent_terrain", (TRIALS, ROWS, 16)),
        ("teacher_latent_state", (TRIALS, ROWS, 3)),
        ("teacher_latent_force", (TRIALS, ROWS, 3)),
    ):
        assert record[name].shape == shape, name
    assert not any(name.startswith("student_") for name in record) and "residual_correction" not in record
    assert record["latent_groups"] == ["terrain", "state", "force"] and record["latent_sources"] == ["teacher"]
    assert (record["policy"], record["teacher"], record["protocol"], record["blind"]) == (
        "paloco_teacher",
        "",
        "lateral_impulse",
        "",
    )
    assert record["impulse_ns"] == IMPULSE_NS and record["seed"] == 1 and record["dt"] == DT
    assert record["force_N"] == pytest.approx(IMPULSE_NS / IMPACT_PULSE_S)
    assert record["pulse_duration_s"] == pytest.approx(IMPACT_PULSE_S)
    # The trunk is moving: the velocities are the run's, not zeros.
    assert np.all(record["v_WB_B"][:, : round(RECORD_BEFORE_S / DT), 0].mean(axis=1) > 0.5)


def test_the_force_input_holds_the_pulse_from_time_zero_for_its_duration_in_the_trunk_frame(teacher_record):
    record = teacher_record
    time = record["time_from_hit_s"]
    pulse = (time > -DT / 2) & (time < IMPACT_PULSE_S - DT / 2)
    assert np.count_nonzero(pulse) == round(IMPACT_PULSE_S / DT)
    magnitude = IMPULSE_NS / IMPACT_PULSE_S
    force_B = record["force_observation_B"]
    np.testing.assert_allclose(np.linalg.norm(force_B[:, pulse], axis=-1), magnitude, atol=NOISE_BOUND_N)
    assert np.all(np.linalg.norm(force_B[:, ~pulse], axis=-1) <= NOISE_BOUND_N)
    # Along the trunk's +y at the hit (from the robot's right), before the trunk turns under it.
    first = np.flatnonzero(pulse)[0]
    assert np.all(force_B[:, first, 1] > magnitude - 2 * NOISE_BOUND_N)
    applied_W = record["applied_force_W"]
    np.testing.assert_allclose(np.linalg.norm(applied_W[:, pulse], axis=-1), magnitude, rtol=1e-5)
    assert np.all(applied_W[:, pulse, 2] == 0.0) and np.all(applied_W[:, ~pulse] == 0.0)


def test_a_blinded_force_channel_gives_a_constant_force_latent_through_the_hit(teacher_record, blind_force_record):
    intact, blind = teacher_record, blind_force_record
    assert blind["blind"] == "force"
    # The force still hits (F_t is the env's), but the teacher reads zeros instead: its l^F is E^F(0) throughout.
    np.testing.assert_allclose(np.linalg.norm(blind["applied_force_W"], axis=-1).max(), IMPULSE_NS / IMPACT_PULSE_S)
    assert np.ptp(blind["teacher_latent_force"], axis=(0, 1)).max() == 0.0
    assert np.ptp(intact["teacher_latent_force"], axis=(0, 1)).max() > 1.0
    # The other encoders' latents still move with the states they read.
    for group in ("terrain", "state"):
        assert np.ptp(blind[f"teacher_latent_{group}"], axis=1).max() > 0.1, group


def test_a_student_record_holds_its_estimate_beside_the_teachers_latent_split_by_the_teachers_slices(tmp_path):
    record = _impact_record(tmp_path, "student", "mefa", "--teacher", "paloco_teacher")
    assert record["latent_sources"] == ["student", "teacher"] and record["teacher"] == "paloco_teacher"
    for group, size in (("terrain", 16), ("state", 3), ("force", 3)):
        for source in ("student", "teacher"):
            assert record[f"{source}_latent_{group}"].shape == (TRIALS, ROWS, size)
    assert "residual_correction" not in record
    # The teacher's l^F follows the pulse in F_t, on the student's own states.
    assert np.ptp(record["teacher_latent_force"], axis=1).max() > 1.0


def test_recording_leaves_the_run_unchanged(tmp_path, capsys):
    import json

    command = ["--policy", "paloco_teacher", "--lateral-impulse", str(IMPULSE_NS), "--trials", str(TRIALS), "--json"]
    figures = []
    for extra in ([], ["--record", str(tmp_path / "r.npz")]):
        assert evaluate.main([*command, *extra]) == 0
        figures.append(json.loads(capsys.readouterr().out))
    assert figures[1].pop("record") == str(tmp_path / "r.npz")
    assert figures[0] == figures[1]


def _observations(teacher, batch: int = 4) -> dict[str, torch.Tensor]:
    generator = torch.Generator().manual_seed(3)
    sizes = {
        "policy": (OBSERVATION_SIZE,),
        "history": (HISTORY_LENGTH, OBSERVATION_SIZE),
        "force": (privileged.FORCE_OBSERVATION_SIZE,),
        "terrain": (privileged.TERRAIN_OBSERVATION_SIZE,),
        "state": (teacher.state_size,),
    }
    return {name: torch.randn(batch, *size, generator=generator) for name, size in sizes.items()}


def test_the_latent_reader_gives_each_encoders_latent_the_students_estimate_and_the_residuals_correction():
    teacher, residual = load_policy("paloco_teacher"), load_policy("paloco")
    obs = _observations(teacher)
    with torch.inference_mode():
        latent = teacher.latent(obs["force"], obs["terrain"], obs["state"])
        estimate = residual.student.latent(obs["history"])
        correction = residual.residual_weight * residual.residual_action(obs["history"], estimate)
        blinded = teacher.latent(torch.zeros_like(obs["force"]), obs["terrain"], obs["state"])
    slices = teacher.encoder.latent_slices
    groups, sources, read = latent_reader(residual, teacher)
    arrays = read(obs)
    assert groups == ["terrain", "state", "force"] and sources == ["student", "teacher"]
    for group, part in slices.items():
        np.testing.assert_array_equal(arrays[f"teacher_latent_{group}"], latent[:, part].numpy())
        np.testing.assert_array_equal(arrays[f"student_latent_{group}"], estimate[:, part].numpy())
    np.testing.assert_allclose(arrays["residual_correction"], np.linalg.norm(correction.numpy(), axis=-1), rtol=1e-6)
    # A residual's action is its student's plus that correction.
    with torch.inference_mode():
        student_action = residual.student.act(obs["history"], estimate)
        np.testing.assert_allclose(
            residual(obs["history"]).numpy(),
            (student_action + correction).clamp(-residual.action_clip, residual.action_clip).numpy(),
            rtol=1e-5,
            atol=1e-6,
        )
    _, _, read_blind = latent_reader(teacher, blind="force")
    np.testing.assert_array_equal(read_blind(obs)["teacher_latent_force"], blinded[:, slices["force"]].numpy())
    groups, sources, read_alone = latent_reader(load_policy("mefa"))
    assert groups == ["all"] and sources == ["student"]
    assert read_alone(obs)["student_latent_all"].shape == (4, 22)
    groups, _, read_sefa = latent_reader(load_policy("sefa_teacher"))
    assert groups == ["single"] and read_sefa(obs)["teacher_latent_single"].shape == (4, 22)


def test_a_walk_under_a_constant_force_is_recorded_from_the_force_windows_start(tmp_path):
    path = tmp_path / "walk.npz"
    arguments = ["--policy", "paloco_teacher", "--num-envs", "2", "--duration", "3", "--settle", "1", "--json"]
    force = ["--constant-force", "0", "40", "0", "--force-window", "2", "2.5", "--record", str(path)]
    assert evaluate.main([*arguments, *force]) == 0
    record = load_hit_record(path)
    time = record["time_from_hit_s"]
    # From RECORD_BEFORE_S before the window to the episode's last step but one (the env resets every world there).
    assert time.shape == (round(RECORD_BEFORE_S / DT) + round(1.0 / DT) - 1,)
    assert record["protocol"] == "constant_force" and record["force_N"] == 40.0 and record["pulse_duration_s"] == 0.5
    assert math.isnan(record["impulse_ns"])
    acting = (time > -DT / 2) & (time < 0.5 - DT / 2)
    np.testing.assert_allclose(record["applied_force_W"][:, acting], np.broadcast_to([0.0, 40.0, 0.0], (2, 25, 3)))
    assert np.all(record["applied_force_W"][:, ~acting] == 0.0)
    force_B = record["force_observation_B"]
    np.testing.assert_allclose(np.linalg.norm(force_B[:, acting], axis=-1), 40.0, atol=NOISE_BOUND_N)
    assert np.all(np.linalg.norm(force_B[:, ~acting], axis=-1) <= NOISE_BOUND_N)


@pytest.mark.parametrize(
    "arguments, message",
    [
        (
            ["--lateral-impulse", "16.6", "--record", "{tmp}/missing/r.npz"],
            "--record '{tmp}/missing/r.npz': the folder '{tmp}/missing' does not exist",
        ),
        (["--lateral-impulse", "16.6", "--record", "{tmp}/r.csv"], "--record needs a .npz file name"),
        (["--record", "{tmp}/r.npz"], "--record needs a hit: --lateral-impulse NS, or --constant-force"),
        (
            ["--constant-force", "0", "30", "0", "--force-window", "0", "3", "--record", "{tmp}/r.npz"],
            "--record on a walk needs --force-window T0 > 0",
        ),
        (["--lateral-impulse", "16.6", "--teacher", "paloco_teacher"], "--teacher with --lateral-impulse goes with"),
    ],
)
def test_bad_record_input_is_a_one_line_error_before_any_work(arguments, message, tmp_path, capsys):
    arguments = [argument.replace("{tmp}", str(tmp_path)) for argument in arguments]
    with pytest.raises(SystemExit) as exit_info:
        evaluate.main(["--policy", "mefa", *arguments])
    assert exit_info.value.code == 2
    error = capsys.readouterr().err
    assert message.replace("{tmp}", str(tmp_path)) in error and error.count("\n") == 1
    assert list(tmp_path.rglob("*")) == []


def test_a_record_of_a_policy_without_a_latent_is_refused_before_any_work(tmp_path, capsys):
    path = tmp_path / "r.npz"
    code = evaluate.main(["--policy", "default_pose", "--lateral-impulse", "16.6", "--record", str(path)])
    error = capsys.readouterr().err
    assert code == 2 and error.count("\n") == 1
    assert error.startswith("error: a record needs a teacher, student or residual policy") and not path.exists()
