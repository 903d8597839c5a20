"""The update benchmark runs both algorithms on a small preset and refuses one without mirror augmentation."""

import json

import yaml

from training import bench_update
from training.typed_config import read_preset


def test_the_update_benchmark_times_both_algorithms(tmp_path, capsys):
    _, document = read_preset("smoke")
    document["teacher"]["ppo"].update(mirror_augmentation=True, mirror_loss_coefficient=0.1)
    preset = tmp_path / "mirrored.yaml"
    preset.write_text(yaml.safe_dump(document))
    assert bench_update.main(["--preset", str(preset), "--num-envs", "4", "--rounds", "1", "--json"]) == 0
    figures = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert set(figures["update_s"]) == {"rsl_rl PPO", "MirrorPPO"}
    assert all(seconds > 0.0 for seconds in figures["update_s"].values())
    assert figures["speedup"] == figures["update_s"]["rsl_rl PPO"] / figures["update_s"]["MirrorPPO"]


def test_the_update_benchmark_refuses_a_preset_without_mirror_augmentation(capsys):
    assert bench_update.main(["--preset", "smoke", "--num-envs", "4"]) == 2
    assert "mirror_augmentation is off" in capsys.readouterr().err
