"""The preset files of the training configs: ``training/presets/<name>.yaml`` (or any YAML file) holds one
section per config (the env's in training.env.config, each stage's in training.stages.config), each loaded with
the project's strict loader (paloco_drake.typed_yaml: an unknown key, a wrong type or an impossible value is a
ConfigError that names it).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from paloco_drake.typed_yaml import ConfigError

PRESET_DIRECTORY = Path(__file__).resolve().parent / "presets"
PRESET_SECTIONS = ("env", "teacher", "student", "residual")
"""Top-level keys of a preset: the env config (training.env.config), the stages' (training.stages.config)."""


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
