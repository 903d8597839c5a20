"""analysis.training_curves joins a fine-tuned run's curves with those of the runs it started from."""

import csv

import numpy as np
import pytest
import yaml
from torch.utils.tensorboard import SummaryWriter

from analysis import training_curves
from training.stages.checkpoints import CHECKPOINT_FORMAT, CHECKPOINT_VERSION, save_checkpoint

TAG = "Train/mean_reward"


def make_run(folder, iterations, value, init_from=None, critic_warmup=None):
    """A run folder with TAG = value at each iteration, a checkpoint at its last, and the config keys that say
    where it started (as training.train writes them)."""
    folder.mkdir(parents=True)
    writer = SummaryWriter(log_dir=str(folder))
    for iteration in iterations:
        writer.add_scalar(TAG, value, iteration)
    writer.close()
    config = {"init_from": None if init_from is None else str(init_from), "critic_warmup_iterations": critic_warmup}
    (folder / "config.yaml").write_text(yaml.safe_dump(config))
    checkpoint = folder / f"checkpoint_{iterations[-1] + 1:06d}.pt"
    payload = {"format": CHECKPOINT_FORMAT, "version": CHECKPOINT_VERSION, "completed_iterations": iterations[-1] + 1}
    save_checkpoint(payload, checkpoint)
    return checkpoint


def points(csv_file):
    with csv_file.open() as file:
        return [(int(row["iteration"]), float(row["value"])) for row in csv.DictReader(file) if row["tag"] == TAG]


def test_a_chain_of_fine_tunes_is_drawn_as_one_history(tmp_path):
    first = make_run(tmp_path / "a", range(0, 10), 1.0)
    # b starts from a's checkpoint at 10 but runs to 15 and is fine-tuned from its iteration-15 checkpoint by c.
    second = make_run(tmp_path / "b", range(10, 15), 2.0, init_from=first)
    make_run(tmp_path / "c", range(15, 18), 3.0, init_from=second)
    scalars, starts = training_curves.run_scalars(tmp_path / "c")
    assert starts == [10, 15]
    assert scalars[TAG] == [(k, 1.0) for k in range(10)] + [(k, 2.0) for k in range(10, 15)] + [
        (15, 3.0),
        (16, 3.0),
        (17, 3.0),
    ]
    assert training_curves.main([str(tmp_path / "c"), "--out", str(tmp_path / "out")]) == 0
    assert points(tmp_path / "out" / "c_curves.csv") == scalars[TAG]


def test_the_history_stops_where_a_source_is_gone_or_is_a_policy_file(tmp_path):
    first = make_run(tmp_path / "a", range(0, 10), 1.0)
    make_run(tmp_path / "b", range(10, 12), 2.0, init_from=first)
    # A fine-tune from a policy file records its critic warm-up: no run history to join.
    make_run(tmp_path / "p", range(0, 3), 4.0, init_from=first, critic_warmup=30)
    assert training_curves.run_scalars(tmp_path / "p") == ({TAG: [(0, 4.0), (1, 4.0), (2, 4.0)]}, [])
    (tmp_path / "a" / "config.yaml").unlink()  # a's folder no longer a run
    assert training_curves.run_scalars(tmp_path / "b") == ({TAG: [(10, 2.0), (11, 2.0)]}, [])


def test_a_folder_without_scalars_is_a_one_line_error(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    assert training_curves.main([str(tmp_path / "empty")]) == 2
    assert capsys.readouterr().err.strip() == (
        f"error: {str(tmp_path / 'empty')!r} holds no TensorBoard scalars and no rsl_rl report in a train.log"
    )


def test_a_broken_config_or_a_missing_folder_is_a_one_line_error_before_any_figure(tmp_path, capsys):
    make_run(tmp_path / "good", range(0, 3), 1.0)
    make_run(tmp_path / "bad", range(0, 3), 1.0)
    (tmp_path / "bad" / "config.yaml").write_text("env: [unclosed\n")
    assert training_curves.main([str(tmp_path / "bad")]) == 2
    config_file = str(tmp_path / "bad" / "config.yaml")
    assert capsys.readouterr().err.strip() == f"error: {config_file!r} is not valid YAML (line 2)"
    (tmp_path / "bad" / "config.yaml").write_text("- a list\n")
    assert training_curves.main([str(tmp_path / "bad")]) == 2
    assert "holds no run config" in capsys.readouterr().err
    assert training_curves.main([str(tmp_path / "good"), str(tmp_path / "nowhere")]) == 2
    assert capsys.readouterr().err.strip() == f"error: not a run folder: {tmp_path / 'nowhere'}"
    assert not (tmp_path / "good" / "good_curves.png").exists()


REPORT = """\x1b[1m                           Learning iteration {iteration}/300                            \x1b[0m

                            Mean reward: {reward}
                     Mean behavior loss: 0.2755
                    Mean episode length: 716.24
               curriculum/terrain_level: 1.3923
                         Iteration time: 3.33s
"""


def test_a_run_without_event_files_is_read_from_the_report_in_its_train_log(tmp_path):
    run = tmp_path / "teacher"
    run.mkdir()
    # Iteration 11 printed twice: the run was resumed from a checkpoint at 11; the later report is the run's.
    log = "".join(REPORT.format(iteration=k, reward=r) for k, r in ((10, 7.5), (11, 7.0), (11, 8.25), (12, "nan?")))
    (run / "train.log").write_text("resuming\n" + log)
    scalars = training_curves.read_scalars(run)
    assert scalars[TAG] == [(10, 7.5), (11, 8.25)]
    assert scalars["Loss/behavior"] == [(10, 0.2755), (11, 0.2755), (12, 0.2755)]
    assert scalars["Train/mean_episode_length"][0] == (10, 716.24)
    assert "Iteration time" not in scalars and "Loss/latent" not in scalars
    assert training_curves.main([str(run), "--out", str(tmp_path / "out"), "--name-with-parent"]) == 0
    assert points(tmp_path / "out" / f"{tmp_path.name}_teacher_curves.csv") == [(10, 7.5), (11, 8.25)]


@pytest.mark.slow
def test_the_train_log_gives_the_event_files_curves_to_their_printed_precision(tmp_path):
    from training.pipeline import main as pipeline

    out = tmp_path / "line"
    arguments = ["--variant", "paloco", "--seed", "3", "--preset", "smoke", "--out", str(out), "--no-progress"]
    assert pipeline(arguments) == 0
    for stage in ("teacher", "student"):
        events = training_curves.read_scalars(out / stage)
        logged = training_curves.read_scalars(out / stage, from_log=True)
        assert logged, stage
        for tag, points_logged in logged.items():
            steps, values = zip(*points_logged)
            event_steps, event_values = zip(*events[tag])
            assert steps == event_steps, (stage, tag)
            # rsl_rl prints 2 decimals for the reward and episode length and 4 for the rest.
            assert np.allclose(values, event_values, rtol=0, atol=0.006), (stage, tag)


def test_from_log_without_a_train_log_is_a_one_line_error(tmp_path, capsys):
    make_run(tmp_path / "a", range(0, 3), 1.0)  # event files, no train.log
    assert training_curves.main([str(tmp_path / "a"), "--from-log"]) == 2
    assert capsys.readouterr().err.strip() == f"error: {str(tmp_path / 'a')!r} holds no train.log to read (--from-log)"
