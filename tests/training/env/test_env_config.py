"""Config presets load; an unknown key or a wrong type is rejected with a message that names it."""

from pathlib import Path

import pytest

from paloco_drake.typed_yaml import ConfigError, from_plain, to_plain
from training.env.config import EnvConfig, load_env_config


@pytest.mark.parametrize("preset", ["paper", "cpu", "smoke"])
def test_presets_load(preset):
    config = load_env_config(preset)
    assert isinstance(config, EnvConfig)
    assert config.policy_time_step == pytest.approx(0.02)


def test_preset_sizes():
    assert load_env_config("paper").num_envs == 4096
    assert load_env_config("cpu").num_envs == 1024
    assert load_env_config("smoke").num_envs <= 32


def test_unknown_key_is_named():
    with pytest.raises(ConfigError, match="perturbation.max_forse"):
        from_plain(EnvConfig, {"perturbation": {"max_forse": 3.0}})


def test_wrong_type_is_named():
    with pytest.raises(ConfigError, match="num_envs"):
        from_plain(EnvConfig, {"num_envs": "many"})
    with pytest.raises(ConfigError, match="terrain.spawn_jitter"):
        from_plain(EnvConfig, {"terrain": {"spawn_jitter": True}})
    with pytest.raises(ConfigError, match="commands.lin_vel_x"):
        from_plain(EnvConfig, {"commands": {"lin_vel_x": [1.0]}})


def test_unknown_reward_weight_fails_at_env_start():
    from training.env.go1_env import Go1MujocoEnv

    config = load_env_config("smoke", {"rewards": {"weights": {"not_a_term": 1.0}}})
    with pytest.raises(ValueError, match="not_a_term"):
        Go1MujocoEnv(config)


def test_yaml_round_trip(tmp_path: Path):
    import yaml

    config = load_env_config("cpu")
    path = tmp_path / "config.yaml"
    path.write_text(yaml.safe_dump({"env": to_plain(config)}))
    assert load_env_config(path) == config
