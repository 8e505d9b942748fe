"""The typed config schema: the sections every experiment has, and the base of an algorithm's config.

Every model forbids unknown keys. An algorithm brings its own ``AlgoConfig`` subclass (its ``name`` a
``Literal`` of the algorithm's name); :func:`experiment_model` makes the ``ExperimentConfig`` whose
``algo`` section is a union, discriminated on ``algo.name``, of the given algorithm configs.
:mod:`trainers.config` loads YAML into the model over every registered algorithm.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Annotated, Any, Union

import yaml
from pydantic import BaseModel, ConfigDict, Field, create_model

from trainers.games import GameName


class StrictModel(BaseModel):
    """Base of every config model: unknown keys are errors."""

    model_config = ConfigDict(extra="forbid")


class GameConfig(StrictModel):
    name: GameName = Field(description="Which game: a name of `envs.GAMES` (`pass3on1_v0`, `pass3on1_v1`, "
                           "`offense5on4_v0`, `offense5on4_v1`; a bare `pass3on1` or `offense5on4` is v0).")
    options: dict[str, Any] = Field(
        default_factory=dict,
        description="Keyword arguments of the game's `parallel_env(**options)`; the env rejects an unknown "
        "or bad option with an error naming it.",
    )


class LoggingConfig(StrictModel):
    tensorboard: bool = Field(True, description="Write TensorBoard events into the run folder.")
    log_every: int = Field(1, gt=0, description="Write TensorBoard scalars every N finished trials "
                           "(metrics.jsonl always gets every trial).")
    root: str = Field("runs", description="Folder under which run folders are made (unless --run-dir).")
    eval_every: int = Field(0, ge=0, description="Every N trials, evaluate the learned state greedily (learning "
                            "off, epsilon 0) on eval_trials episodes: TensorBoard eval/{success,failure,draw}_rate "
                            "and eval/passes, a curve without exploration noise; 0: never.")
    eval_trials: int = Field(50, gt=0, description="Episodes of each periodic evaluation (the same "
                             "evaluation episodes each time, mas eval's seeds).")


class AlgoConfig(StrictModel):
    """Base of the algorithm configs; ``name`` is the registry key and the union's discriminator."""

    name: str = Field(description="Registered algorithm name (see trainers.registry).")


class ExperimentConfig(StrictModel):
    experiment: str = Field(pattern=r"^[A-Za-z0-9._-]+$",
                            description="Run label; part of the run folder's name.")
    seed: int = Field(ge=0, description="Master seed; trial k is reset with a seed drawn from "
                      "SeedSequence((seed, k)) (trainers.seeding.episode_seed).")
    trials: int = Field(gt=0, description="Number of episodes (trials) to run.")
    game: GameConfig = Field(description="The game and its options.")
    algo: AlgoConfig = Field(description="The algorithm; `algo.name` selects its config class.")
    logging: LoggingConfig = Field(default_factory=LoggingConfig, description="Run-folder logging.")


@lru_cache(maxsize=None)
def experiment_model(algo_classes: tuple[type[AlgoConfig], ...]) -> type[ExperimentConfig]:
    """The ``ExperimentConfig`` subclass whose ``algo`` is one of ``algo_classes`` (by ``algo.name``)."""
    algo_union = Annotated[Union[algo_classes], Field(discriminator="name")]  # noqa: UP007
    return create_model("ExperimentConfig", __base__=ExperimentConfig,
                        algo=(algo_union, Field(description="The algorithm; `algo.name` selects it.")))


def dump_config(config: ExperimentConfig) -> str:
    """The config as YAML that ``trainers.config.load_config`` reads back to an equal config."""
    return yaml.safe_dump(config.model_dump(mode="json"), sort_keys=False)
