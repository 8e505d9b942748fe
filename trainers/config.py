"""Loading experiment configs: YAML, ``--set`` overrides, validation against the registered algorithms.

``load_config`` reads a YAML file, applies ``--set key.sub=value`` overrides (each value parsed as YAML,
so ``trials=10`` is an int) and validates the result against the schema of :mod:`trainers.schema` with
``algo`` over every algorithm of :mod:`trainers.registry`. Any problem raises :class:`ConfigError` with
a message that starts with the offending key path, e.g. ``game.optionz: unknown key`` or ``trials:
Input should be a valid integer``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from trainers import registry
from trainers.errors import ConfigError
from trainers.schema import ExperimentConfig, dump_config, experiment_model  # noqa: F401 (dump_config: API)


def experiment_schema() -> type[ExperimentConfig]:
    """The ``ExperimentConfig`` subclass whose ``algo`` is the union of every registered algorithm."""
    return experiment_model(tuple(registry.get_algo(name).config for name in registry.algo_names()))


def load_config(path: str | Path, overrides: list[str] | tuple[str, ...] = ()) -> ExperimentConfig:
    """Read ``path`` (YAML), apply ``key.sub=value`` overrides, validate; raise ``ConfigError``."""
    data = _read_yaml(Path(path))
    for override in overrides:
        _apply_override(data, override)
    return validate_config(data)


def validate_config(data: dict[str, Any]) -> ExperimentConfig:
    """Validate a plain dict against the schema; raise ``ConfigError`` naming each bad key."""
    try:
        return experiment_schema().model_validate(data)
    except ValidationError as err:
        raise ConfigError("; ".join(_describe(e) for e in err.errors())) from None


def _read_yaml(path: Path) -> dict[str, Any]:
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{path}: config file not found") from None
    except OSError as err:
        raise ConfigError(f"{path}: cannot read config file: {err.strerror}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise ConfigError(f"{path}: invalid YAML: {err}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: the top level must be a mapping of keys, got {type(data).__name__}")
    return data


def _apply_override(data: dict[str, Any], override: str) -> None:
    key, sep, text = override.partition("=")
    parts = key.strip().split(".")
    if not sep or not all(parts):
        raise ConfigError(f"--set {override!r}: expected key.sub=value")
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise ConfigError(f"{key}: invalid YAML value {text!r}: {err}") from None
    node = data
    for depth, part in enumerate(parts[:-1]):
        child = node.setdefault(part, {})
        if not isinstance(child, dict):
            raise ConfigError(f"{'.'.join(parts[:depth + 1])}: is not a mapping, cannot set {key}")
        node = child
    node[parts[-1]] = value


def _describe(error: dict[str, Any]) -> str:
    """One pydantic error as ``key.path: message``."""
    loc = [str(p) for p in error["loc"]]
    if len(loc) > 2 and loc[0] == "algo":  # drop the discriminator tag pydantic puts in the path
        loc.pop(1)
    kind, path = error["type"], ".".join(loc) or "<top level>"
    if kind == "extra_forbidden":
        return f"{path}: unknown key"
    if kind in ("union_tag_invalid", "union_tag_not_found"):
        known = ", ".join(registry.algo_names())
        got = error["input"].get("name") if isinstance(error["input"], dict) else None
        what = f"unknown algorithm {got!r}" if got is not None else "missing"
        return f"{path}.name: {what} (registered: {known})"
    if kind == "missing":
        return f"{path}: required key missing"
    return f"{path}: {error['msg']} (got {error['input']!r})"
