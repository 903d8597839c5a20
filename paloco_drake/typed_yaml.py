"""A strict loader from YAML (or plain dicts) into frozen dataclasses: every key and type checked.

Drake's ``yaml_load_typed`` does not read the ``tuple[...]`` fields that the project's frozen
dataclasses use, so this small loader does the same job for them: an unknown key, a missing
required key or a value of the wrong type is a ``TypedYamlError`` whose one-line message names
the field by its path (e.g. ``scenario.force_windows[0].frame``).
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


class TypedYamlError(ValueError):
    """YAML that does not fit its schema; the message names the field."""


def _describe(value: Any) -> str:
    return f"{value!r} ({type(value).__name__})"


def _convert(value: Any, hint: Any, where: str) -> Any:
    origin = typing.get_origin(hint)
    arguments = typing.get_args(hint)
    if hint is Any:
        return value
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in arguments:
            return None
        candidates = [argument for argument in arguments if argument is not type(None)]
        errors = []
        for candidate in candidates:
            try:
                return _convert(value, candidate, where)
            except TypedYamlError as error:
                errors.append(str(error))
        raise TypedYamlError(errors[0] if len(errors) == 1 else f"{where}: {_describe(value)} fits none of {hint}")
    if dataclasses.is_dataclass(hint):
        return from_plain(hint, value, where)
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise TypedYamlError(f"{where}: expected a list, got {_describe(value)}")
        if len(arguments) == 2 and arguments[1] is Ellipsis:
            return tuple(_convert(item, arguments[0], f"{where}[{k}]") for k, item in enumerate(value))
        if len(value) != len(arguments):
            raise TypedYamlError(f"{where}: expected a list of {len(arguments)} entries, got {len(value)}")
        return tuple(
            _convert(item, argument, f"{where}[{k}]") for k, (item, argument) in enumerate(zip(value, arguments))
        )
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise TypedYamlError(f"{where}: expected a number, got {_describe(value)}")
        if not math.isfinite(value):
            raise TypedYamlError(f"{where}: expected a finite number, got {value!r}")
        return float(value)
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise TypedYamlError(f"{where}: expected an integer, got {_describe(value)}")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise TypedYamlError(f"{where}: expected a string, got {_describe(value)}")
        return value
    if hint is bool:
        if not isinstance(value, bool):
            raise TypedYamlError(f"{where}: expected true or false, got {_describe(value)}")
        return value
    raise TypeError(f"{where}: the schema type {hint!r} is not supported by the strict loader")


def from_plain(schema: type[T], data: Any, where: str = "") -> T:
    """An instance of the dataclass `schema` from plain values (dicts, lists, numbers, strings)."""
    where = where or schema.__name__
    if not isinstance(data, dict):
        raise TypedYamlError(f"{where}: expected a mapping of {schema.__name__} fields, got {_describe(data)}")
    hints = typing.get_type_hints(schema)
    fields = {field.name: field for field in dataclasses.fields(schema) if field.init}
    unknown = [key for key in data if key not in fields]
    if unknown:
        raise TypedYamlError(f"{where}: unknown key {unknown[0]!r} (known: {', '.join(fields)})")
    missing = [
        name
        for name, field in fields.items()
        if name not in data and field.default is dataclasses.MISSING and field.default_factory is dataclasses.MISSING  # type: ignore[misc]
    ]
    if missing:
        raise TypedYamlError(f"{where}: missing key {missing[0]!r}")
    values = {name: _convert(value, hints[name], f"{where}.{name}") for name, value in data.items()}
    try:
        return schema(**values)
    except ValueError as error:  # a dataclass's own range checks (__post_init__)
        raise TypedYamlError(f"{where}: {error}") from None


def load_yaml(schema: type[T], text: str | None = None, path: str | Path | None = None) -> T:
    """Loads `text` (or the file at `path`) as an instance of `schema`."""
    if (text is None) == (path is None):
        raise ValueError("give exactly one of text and path")
    where = schema.__name__ if path is None else f"{path}"
    if path is not None:
        try:
            text = Path(path).read_text()
        except OSError as error:
            raise TypedYamlError(f"cannot read {str(path)!r}: {error.strerror}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise TypedYamlError(f"{where}: not valid YAML ({str(error).splitlines()[0]})") from None
    return from_plain(schema, data, where)


def to_plain(value: Any) -> Any:
    """Plain values (dicts, lists, numbers, strings) of a dataclass instance, the inverse of from_plain."""
    if dataclasses.is_dataclass(value):
        return {field.name: to_plain(getattr(value, field.name)) for field in dataclasses.fields(value) if field.init}
    if isinstance(value, (list, tuple)):
        return [to_plain(item) for item in value]
    return value
