"""The project's one strict loader from YAML (or plain dicts) into frozen dataclasses: every key, type and value
checked, for the Drake scenarios and the training configs alike.

Drake's ``yaml_load_typed`` does not read the ``tuple[...]`` fields that the project's frozen dataclasses use,
so this small loader does the job for them. An unknown key, a missing required key, a value of the wrong type or
a non-finite number is a ``ConfigError`` whose one-line message names the field by its path (e.g.
``scenario.force_windows[0].frame`` or ``teacher.ppo.epochs``). A dataclass checks its own values in
``__post_init__`` with the ``require*`` helpers below, which name the field; the loader adds the path.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from pathlib import Path
from typing import Any, TypeVar

import yaml

T = TypeVar("T")


class ConfigError(ValueError):
    """A config or scenario (YAML or dict) that does not fit its dataclass; the message names the field."""


def _describe(value: Any) -> str:
    return f"{value!r} ({type(value).__name__})"


def _join(where: str, name: str) -> str:
    return f"{where}.{name}" if where else name


def _convert(value: Any, hint: Any, where: str) -> Any:
    origin = typing.get_origin(hint)
    arguments = typing.get_args(hint)
    if hint is Any:
        return value  # free-form plain values (e.g. a policy's keyword arguments, checked where they are used)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in arguments:
            return None
        candidates = [argument for argument in arguments if argument is not type(None)]
        errors = []
        for candidate in candidates:
            try:
                return _convert(value, candidate, where)
            except ConfigError as error:
                errors.append(str(error))
        raise ConfigError(errors[0] if len(errors) == 1 else f"{where}: {_describe(value)} fits none of {hint}")
    if dataclasses.is_dataclass(hint):
        return from_plain(hint, value, where)
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{where}: expected a list, got {_describe(value)}")
        if len(arguments) == 2 and arguments[1] is Ellipsis:
            return tuple(_convert(item, arguments[0], f"{where}[{k}]") for k, item in enumerate(value))
        if len(value) != len(arguments):
            raise ConfigError(f"{where}: expected a list of {len(arguments)} entries, got {len(value)}")
        return tuple(
            _convert(item, argument, f"{where}[{k}]") for k, (item, argument) in enumerate(zip(value, arguments))
        )
    if origin is dict:
        key_type, value_type = arguments
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: expected a mapping, got {_describe(value)}")
        return {
            _convert(key, key_type, f"{where} key"): _convert(item, value_type, _join(where, str(key)))
            for key, item in value.items()
        }
    # bool is an int in Python: never let true/false stand in for a number, nor a number for a flag.
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true or false, got {_describe(value)}")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where}: expected a number, got {_describe(value)}")
        if not math.isfinite(value):
            raise ConfigError(f"{where}: expected a finite number, got {value!r}")
        return float(value)
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {_describe(value)}")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {_describe(value)}")
        return value
    raise TypeError(f"{where}: the schema type {hint!r} is not supported by the strict loader")


def from_plain(schema: type[T], data: Any, where: str = "") -> T:
    """An instance of the dataclass `schema` from plain values (dicts, lists, numbers, strings).

    where: the path of `data` in its document, prefixed to every field named in an error ("" at the top)."""
    if not isinstance(data, dict):
        raise ConfigError(
            f"{where or schema.__name__}: expected a mapping of {schema.__name__} fields, got {_describe(data)}"
        )
    hints = typing.get_type_hints(schema)
    fields = {field.name: field for field in dataclasses.fields(schema) if field.init}
    unknown = [key for key in data if key not in fields]
    if unknown:
        raise ConfigError(
            f"unknown key {_join(where, str(unknown[0]))} in {schema.__name__} (known: {', '.join(fields)})"
        )
    missing = [
        name
        for name, field in fields.items()
        if name not in data and field.default is dataclasses.MISSING and field.default_factory is dataclasses.MISSING  # type: ignore[misc]
    ]
    if missing:
        raise ConfigError(f"missing key {_join(where, missing[0])} in {schema.__name__}")
    values = {name: _convert(value, hints[name], _join(where, name)) for name, value in data.items()}
    try:
        return schema(**values)
    except ConfigError as error:  # a require* check of __post_init__: it names its field, the path goes before it
        raise ConfigError(_join(where, str(error))) from None
    except ValueError as error:  # any other check of __post_init__
        raise ConfigError(f"{where}: {error}" if where else str(error)) from None


def to_plain(value: Any) -> Any:
    """Plain values (dicts, lists, numbers, strings) of a dataclass instance, the inverse of from_plain (e.g. to
    log a config or write it back as YAML)."""
    if dataclasses.is_dataclass(value):
        return {field.name: to_plain(getattr(value, field.name)) for field in dataclasses.fields(value) if field.init}
    if isinstance(value, (list, tuple)):
        return [to_plain(item) for item in value]
    if isinstance(value, dict):
        return {key: to_plain(item) for key, item in value.items()}
    return value


def load_yaml(schema: type[T], text: str | None = None, path: str | Path | None = None, where: str = "") -> T:
    """Loads `text` (or the file at `path`) as an instance of `schema`; errors start with the file's path."""
    if (text is None) == (path is None):
        raise ValueError("give exactly one of text and path")
    source = schema.__name__ if path is None else str(path)
    if path is not None:
        try:
            text = Path(path).read_text()
        except OSError as error:
            raise ConfigError(f"cannot read {str(path)!r}: {error.strerror}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise ConfigError(f"{source}: not valid YAML ({str(error).splitlines()[0]})") from None
    try:
        return from_plain(schema, data, where)
    except ConfigError as error:
        raise ConfigError(f"{source}: {error}") from None


def merge_overrides(base: dict[str, Any], overrides: dict[str, Any], replaced: tuple[str, ...] = ()) -> dict[str, Any]:
    """base with overrides merged key by key into nested mappings, except under the keys `replaced` (taken whole)."""
    merged = dict(base)
    for key, value in overrides.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict) and key not in replaced:
            merged[key] = merge_overrides(merged[key], value, replaced)
        else:
            merged[key] = value
    return merged


# Checks a dataclass makes of its own values (in __post_init__): each names the field, from_plain adds the path.


def require(condition: bool, name: str, value: Any, expectation: str) -> None:
    """ConfigError 'name: expectation, got value' unless condition."""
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
