"""The algorithm registry: ``algo.name`` → (config class, run function).

An algorithm lives in a module of :mod:`trainers.experiments` that calls :func:`register_algo` once at
import time; the registry imports every module of that package the first time it is asked, so adding
an algorithm is adding one file with one ``register_algo(...)`` call::

    class MyAlgoConfig(AlgoConfig):
        name: Literal["mine"] = "mine"
        lr: float = Field(0.1, description="...")

    def run(config: ExperimentConfig, ctx: RunContext) -> None:
        ...  # run config.trials episodes; ctx.logger.write(record) once per finished trial

    register_algo("mine", MyAlgoConfig, run)

An algorithm that the distributed runner (``mas train --workers N``, ``--resume``; Ray workers, the
trial-order learner, checkpoints) can train also passes ``distributed=PROGRAM``, a
:class:`trainers.distributed.program.Program` saying how to build its master tables, what a worker
plays and ships per trial, how the master applies it, and its per-trial logging (``modular``:
``trainers.distributed.program.MODULAR``; ``gate``: ``trainers.experiments.gate.GATE``), and is listed in
``trainers.distributed.cli.DISTRIBUTED_ALGOS``.

Keep heavy imports (ray, torchrl) inside the run function: every ``mas`` call imports all experiments.
"""

from __future__ import annotations

import importlib
import pkgutil
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Optional

if TYPE_CHECKING:  # pragma: no cover
    from trainers.config import AlgoConfig, ExperimentConfig
    from trainers.distributed.program import Program
    from trainers.run_dir import MetricsLogger


@dataclass(frozen=True)
class RunContext:
    """What ``mas train`` hands a run function besides the config."""

    run_dir: Path                 # the run folder (config.yaml is already in it)
    logger: MetricsLogger         # write(record) once per finished trial; scalar(tag, value, step)
    workers: Optional[int] = None   # --workers: Ray workers wanted (None: the algorithm's default)
    address: Optional[str] = None   # --address: Ray cluster to join (None: local ray.init())


RunFn = Callable[["ExperimentConfig", RunContext], None]
CheckFn = Callable[["ExperimentConfig"], None]
EvaluateFn = Callable[..., dict]
"""``evaluate(config, run_dir, trials=, epsilon=, restrict=, seed=) -> dict`` (see trainers.evaluate)."""


@dataclass(frozen=True)
class AlgoEntry:
    config: type[AlgoConfig]
    run: RunFn
    check: Optional[CheckFn] = None
    evaluate: Optional[EvaluateFn] = None
    distributed: Optional[Program] = None


_ALGOS: dict[str, AlgoEntry] = {}
_discovered = False


def register_algo(name: str, config: type[AlgoConfig], run: RunFn, check: Optional[CheckFn] = None,
                  evaluate: Optional[EvaluateFn] = None, distributed: Optional[Program] = None) -> None:
    """Register algorithm ``name``.

    ``config``: an ``AlgoConfig`` subclass whose ``name`` field is ``Literal[name]`` with default ``name``.
    ``run(config, ctx)``: runs ``config.trials`` episodes of ``config.game`` and calls
    ``ctx.logger.write(record)`` as each trial finishes, ``record`` holding at least ``trial`` (0-based),
    ``outcome`` (success | failure | draw) and ``passes``; only deterministic fields, except ``wall_s``.
    ``check(config)``: optional; cross-section validation run before the run folder is made; raises
    ``ConfigError`` (or ``ValueError``) naming the key.
    ``evaluate(config, run_dir, *, trials, epsilon, restrict, seed)``: optional; plays ``trials``
    evaluation episodes of a finished run without learning (``mas eval``) and returns
    ``{"trials": [per-trial dict with at least "outcome"], ...}`` (see :mod:`trainers.evaluate`).
    ``distributed``: optional; the algorithm's :class:`trainers.distributed.program.Program` (the
    distributed runner trains only algorithms that have one).
    """
    if name in _ALGOS and _ALGOS[name].config is not config:
        raise ValueError(f"algorithm {name!r} is already registered by {_ALGOS[name].config.__module__}")
    if config.model_fields["name"].default != name:
        raise ValueError(f"{config.__name__}.name must default to {name!r}")
    _ALGOS[name] = AlgoEntry(config, run, check, evaluate, distributed)


def _discover() -> None:
    global _discovered
    if not _discovered:
        _discovered = True
        import trainers.experiments as package

        for module in pkgutil.iter_modules(package.__path__, package.__name__ + "."):
            importlib.import_module(module.name)


def algo_names() -> list[str]:
    """Names of the registered algorithms, sorted."""
    _discover()
    return sorted(_ALGOS)


def get_algo(name: str) -> AlgoEntry:
    """The entry of algorithm ``name`` (``KeyError`` if none)."""
    _discover()
    return _ALGOS[name]
