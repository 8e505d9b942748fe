"""Typed experiment configs: the schema, the YAML loader and ``--set`` overrides.

Every model forbids unknown keys. ``load_config`` reads a YAML file, applies ``--set key.sub=value``
overrides (each value parsed as YAML, so ``trials=10`` is an int) and validates the result against the
schema. Any problem raises :class:`ConfigError` with a message that starts with the offending key path,
e.g. ``game.optionz: unknown key`` or ``trials: Input should be a valid integer``.

The ``algo`` section is a union discriminated on ``algo.name`` over the algorithms registered in
:mod:`trainers.registry`; each algorithm brings its own config class (a subclass of :class:`AlgoConfig`).
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Annotated, Any, Union

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, create_model

from trainers.games import GameName


class ConfigError(Exception):
    """A config problem; the message names the offending key path. ``mas`` exits 2 on it."""


class StrictModel(BaseModel):
    """Base of every config model: unknown keys are errors."""

    model_config = ConfigDict(extra="forbid")


class GameConfig(StrictModel):
    name: GameName = Field(description="Which game: `envs.<name>_v0` (pass3on1 | offense5on4).")
    options: dict[str, Any] = Field(
        default_factory=dict,
        description="Keyword arguments of `envs.<name>_v0.parallel_env(**options)`; the env rejects "
        "an unknown or bad option with an error naming it.",
    )


class LoggingConfig(StrictModel):
    tensorboard: bool = Field(True, description="Write TensorBoard events into the run folder.")
    log_every: int = Field(1, gt=0, description="Write TensorBoard scalars every N finished trials "
                           "(metrics.jsonl always gets every trial).")
    root: str = Field("runs", description="Folder under which run folders are made (unless --run-dir).")


class AlgoConfig(StrictModel):
    """Base of the algorithm configs; ``name`` is the registry key and the union's discriminator."""

    name: str = Field(description="Registered algorithm name (see trainers.registry).")


class ExperimentConfig(StrictModel):
    experiment: str = Field(pattern=r"^[A-Za-z0-9._-]+$",
                            description="Experiment name; part of the run folder's name.")
    seed: int = Field(ge=0, description="Master seed; episode k is reset with a seed drawn from "
                      "SeedSequence((seed, k)) (trainers.tabular.episode_seed).")
    trials: int = Field(gt=0, description="Number of episodes (trials) to run.")
    game: GameConfig = Field(description="The game and its options.")
    algo: AlgoConfig = Field(description="The algorithm; `algo.name` selects its config class.")
    logging: LoggingConfig = Field(default_factory=LoggingConfig, description="Run-folder logging.")


@lru_cache(maxsize=None)
def _schema_for(algo_classes: tuple[type[AlgoConfig], ...]) -> type[ExperimentConfig]:
    algo_union = Annotated[Union[algo_classes], Field(discriminator="name")]  # noqa: UP007
    return create_model("ExperimentConfig", __base__=ExperimentConfig,
                        algo=(algo_union, Field(description="The algorithm; `algo.name` selects it.")))


def experiment_schema() -> type[ExperimentConfig]:
    """The ``ExperimentConfig`` subclass whose ``algo`` is the union of every registered algorithm."""
    from trainers import registry

    return _schema_for(tuple(registry.get_algo(name).config for name in registry.algo_names()))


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


def dump_config(config: ExperimentConfig) -> str:
    """The config as YAML that :func:`load_config` reads back to an equal config."""
    return yaml.safe_dump(config.model_dump(mode="json"), sort_keys=False)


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
        from trainers import registry

        known = ", ".join(registry.algo_names())
        got = error["input"].get("name") if isinstance(error["input"], dict) else None
        what = f"unknown algorithm {got!r}" if got is not None else "missing"
        return f"{path}.name: {what} (registered: {known})"
    if kind == "missing":
        return f"{path}: required key missing"
    return f"{path}: {error['msg']} (got {error['input']!r})"
