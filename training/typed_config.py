"""Typed configs from YAML: strict loading of frozen dataclasses, and the preset files that hold them.

Every config of the project (the env's in training.env.config, the stages' in training.stages.config)
is a frozen dataclass; ``config_from_dict`` builds one from a (nested) mapping and rejects an unknown key,
a value of the wrong type or (through the dataclass's own checks) an impossible value with a ConfigError
that names it. A preset (``training/presets/<name>.yaml`` or any YAML file) holds one section per config.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from pathlib import Path
from typing import Any

import yaml

PRESET_DIRECTORY = Path(__file__).resolve().parent / "presets"
PRESET_SECTIONS = ("env", "teacher", "student", "residual")
"""Top-level keys of a preset: the env config (training.env.config), the stages' (training.stages.config)."""


class ConfigError(ValueError):
    """A config file or dict that does not match the dataclasses: names the offending key."""


def _check_value(value: Any, expected: Any, where: str) -> Any:
    if expected is Any:
        return value  # free-form plain values (e.g. a policy's keyword arguments, checked where they are used)
    origin = typing.get_origin(expected)
    if dataclasses.is_dataclass(expected):
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: expected a mapping for {expected.__name__}, got {type(value).__name__}")
        return config_from_dict(expected, value, where)
    if origin in (typing.Union, types.UnionType):
        errors = []
        for option in typing.get_args(expected):
            if option is type(None) and value is None:
                return None
            try:
                return _check_value(value, option, where)
            except ConfigError as error:
                errors.append(str(error))
        raise ConfigError(f"{where}: {value!r} matches none of {expected}")
    if origin is tuple:
        arguments = typing.get_args(expected)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{where}: expected a list, got {type(value).__name__} {value!r}")
        if len(arguments) == 2 and arguments[1] is Ellipsis:
            return tuple(_check_value(item, arguments[0], f"{where}[{k}]") for k, item in enumerate(value))
        if len(value) != len(arguments):
            raise ConfigError(f"{where}: expected {len(arguments)} values, got {len(value)}")
        return tuple(_check_value(item, kind, f"{where}[{k}]") for k, (item, kind) in enumerate(zip(value, arguments)))
    if origin is dict:
        key_type, value_type = typing.get_args(expected)
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: expected a mapping, got {type(value).__name__}")
        return {
            _check_value(key, key_type, f"{where} key"): _check_value(item, value_type, f"{where}.{key}")
            for key, item in value.items()
        }
    # bool is an int in Python: never let true/false stand in for a number, nor a number for a flag.
    if expected is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true or false, got {type(value).__name__} {value!r}")
        return value
    if expected is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where}: expected a number, got {type(value).__name__} {value!r}")
        if not math.isfinite(value):
            raise ConfigError(f"{where}: expected a finite number, got {value!r}")
        return float(value)
    if expected is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {type(value).__name__} {value!r}")
        return value
    if expected is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {type(value).__name__} {value!r}")
        return value
    raise ConfigError(f"{where}: unsupported field type {expected}")


def require(condition: bool, name: str, value: Any, expectation: str) -> None:
    """A dataclass's own check (in __post_init__): ConfigError 'name: expectation, got value' unless condition."""
    if not condition:
        raise ConfigError(f"{name}: {expectation}, got {value!r}")


def require_positive(config: Any, *names: str) -> None:
    for name in names:
        value = getattr(config, name)
        require(value > 0, name, value, "must be positive")


def require_non_negative(config: Any, *names: str) -> None:
    for name in names:
        value = getattr(config, name)
        values = value if isinstance(value, tuple) else (value,)
        require(all(item >= 0 for item in values), name, value, "must be at least 0")


def require_fraction(config: Any, *names: str) -> None:
    """Each named value in [0, 1]."""
    for name in names:
        value = getattr(config, name)
        require(0.0 <= value <= 1.0, name, value, "must be in [0, 1]")


def require_ordered(config: Any, *names: str) -> None:
    """Each named (low, high) range with low <= high."""
    for name in names:
        low, high = getattr(config, name)
        require(low <= high, name, [low, high], "must be a range [low, high] with low <= high")


def require_layers(config: Any, *names: str) -> None:
    """Each named hidden-layer list: at least one layer, every width at least 1."""
    for name in names:
        value = getattr(config, name)
        require(len(value) > 0 and all(width >= 1 for width in value), name, list(value), "needs widths >= 1")


def require_one_of(config: Any, name: str, choices: tuple[str, ...]) -> None:
    value = getattr(config, name)
    require(value in choices, name, value, f"must be one of {', '.join(choices)}")


def config_from_dict(cls: type, data: dict[str, Any], where: str = "") -> Any:
    """An instance of the dataclass cls from a (nested) dict; unknown keys and wrong types raise ConfigError."""
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        prefix = f"{where}." if where else ""
        raise ConfigError(f"unknown key {prefix}{unknown[0]} in {cls.__name__} (known: {', '.join(sorted(names))})")
    values = {}
    for name, value in data.items():
        values[name] = _check_value(value, hints[name], f"{where}.{name}" if where else name)
    try:
        return cls(**values)
    except ConfigError as error:
        # A dataclass's own check (__post_init__) names its field; give it the full path.
        raise ConfigError(f"{where}.{error}" if where else str(error)) from None


def config_to_dict(config: Any) -> dict[str, Any]:
    """Plain nested dict of a config (tuples as lists), e.g. to log or to write back as YAML."""

    def convert(value: Any) -> Any:
        if dataclasses.is_dataclass(value):
            return {f.name: convert(getattr(value, f.name)) for f in dataclasses.fields(value)}
        if isinstance(value, tuple):
            return [convert(item) for item in value]
        if isinstance(value, dict):
            return {key: convert(item) for key, item in value.items()}
        return value

    return convert(config)


def merge_overrides(base: dict[str, Any], overrides: dict[str, Any]) -> dict[str, Any]:
    merged = dict(base)
    for key, value in overrides.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict) and key != "weights":
            merged[key] = merge_overrides(merged[key], value)
        else:
            merged[key] = value
    return merged


def preset_path(name: str) -> Path:
    path = PRESET_DIRECTORY / f"{name}.yaml"
    if not path.is_file():
        available = sorted(p.stem for p in PRESET_DIRECTORY.glob("*.yaml"))
        raise ConfigError(f"no preset named {name!r}; available: {', '.join(available)}")
    return path


def read_preset(preset_or_path: str | Path) -> tuple[Path, dict[str, Any]]:
    """(path, document) of a preset name or a YAML file; the document's top-level keys are checked."""
    path = Path(preset_or_path)
    if path.suffix not in (".yaml", ".yml"):
        path = preset_path(str(preset_or_path))
    if not path.is_file():
        raise ConfigError(f"config file {str(path)!r} not found")
    try:
        document = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as error:
        raise ConfigError(f"{path}: not valid YAML ({error})") from None
    if not isinstance(document, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level")
    unknown = sorted(set(document) - set(PRESET_SECTIONS))
    if unknown:
        raise ConfigError(f"{path}: unknown top-level key {unknown[0]} (expected one of {', '.join(PRESET_SECTIONS)})")
    return path, document
