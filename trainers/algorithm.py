"""The plug-in interface of an algorithm: what the runner, in process or on Ray, knows of it.

An algorithm is one :class:`Algorithm` instance, registered with :func:`trainers.registry.register`.
The runner (:mod:`trainers.distributed`) drives every algorithm through the same loop: it cuts the
trials into batches, has *players* play them (in this process, or in Ray worker actors), applies each
trial's *experience* to the *master* strictly in trial order, publishes the master's new version to
the players, logs every trial, checkpoints and finally saves what was learned. The pieces:

- ``config``: the algorithm's ``AlgoConfig`` subclass (its ``name`` field a ``Literal`` of the name);
  ``check(config)`` validates across sections before a run folder is made (raise ``ConfigError``).
- ``setup(config, run_dir)``: once, in the driver: what every player needs besides the config
  (``shared``; the gate: its pretrained behaviour modules). It may write files into the run folder.
- ``make_env(config, playing=)``: the env of a player, or of the master (which never plays).
- ``master(config, env, shared)``: the learned state, an object with ``export()`` (a plain picklable
  snapshot: what checkpoints and ``save`` take) and ``load(snapshot)``. ``apply(master, experience)``
  learns one trial's experience into it; ``apply_batch`` a batch's, in trial order. Either may return
  the learner's scalars of each trial (``apply``: a dict or None; ``apply_batch``: a list of them, one
  per trial), which the runner logs as ``train/<key>`` at the trial's step when scalars are due.
- ``publish(master)``: what players get of a master version (pickled once per version by the runner;
  default ``master.export()``); a player's ``load`` takes it.
- ``player(config, env, shared)``: plays trials: ``load(published)``, then ``play(env, trial) ->
  (trial, record, experience)``. ``record`` is the trial's ``metrics.jsonl`` line (``trial``, ``outcome``,
  ``passes``, the algorithm's fields, ``wall_s``). A trial's randomness comes from streams of that
  trial's own, so who plays it does not matter. With ``learns_while_playing`` the player also learns
  from its own trials as they end, exactly as the master will when it applies them (so a batch's later
  trials see its earlier ones); without it, a player acts on the version it was given.
- ``local(config, env, shared)``: optionally, the in-process run (``--workers 0``): a player that is
  its own master (``export``/``load``), learning in place as it plays, with optional ``rng_state`` /
  ``set_rng_state`` (a continuing stream to checkpoint) and ``finish(logger, trials)`` (end-of-run
  scalars). Without one, the in-process run is a player and a master in this process, as on Ray.
- ``trial_log(config)``: the per-trial logging beyond ``metrics.jsonl`` (:class:`TrialLog`), fed in
  trial order; its ``state()`` travels in checkpoints.
- ``save(run_dir, config, learned, shared)``: ``tables.mas`` (or the algorithm's files) of a finished
  run, and ``load_learned(config, run_dir) -> (learned, shared)`` reads them back;
  ``play_evaluation(config, learned, shared, *, trials, epsilon, restrict, seed)`` plays evaluation
  trials with learning off and returns ``{"trials": [record, ...], ...}``, each record with at least
  ``outcome`` (``evaluate`` of a run folder: ``mas eval``, ``mas watch``; during training, of the
  master: the ``eval/`` curves).

So a run is a deterministic function of (config, batch, staleness): 0, 1 or N workers give the same run.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from pathlib import Path
from typing import Any, ClassVar, Optional

import mas
from trainers.errors import ConfigError
from trainers.games import make_env
from trainers.schema import AlgoConfig, ExperimentConfig, experiment_model

TrialResult = tuple  # (trial: int, record: dict, experience: the algorithm's)


class TrialLog:
    """Per-trial logging beyond ``metrics.jsonl`` (none here); subclass for an algorithm that has some."""

    def log(self, logger, trial: int, record: dict, experience: Any) -> None:
        """Called in trial order, right after ``logger.write(record)``."""

    def state(self) -> Any:
        """A plain picklable state for checkpoints (None: nothing to keep)."""
        return None

    def restore(self, state: Any) -> None:
        """Continue from ``state()`` of a checkpoint (None: as saved by a log without state)."""


class Local:
    """Defaults of an in-process player that is its own master: no RNG state, nothing logged at the end."""

    def rng_state(self) -> Any:
        return None

    def set_rng_state(self, state: Any) -> None:
        raise ValueError("this in-process run keeps no RNG state")

    def finish(self, logger, trials: int) -> None:
        """End-of-run scalars, before the learned state is saved."""


class Algorithm(ABC):
    """One algorithm as the runner knows it (see the module docstring)."""

    name: ClassVar[str]
    config: ClassVar[type[AlgoConfig]]
    learns_while_playing: ClassVar[bool] = True
    default_workers: ClassVar[Optional[int]] = None   # None: one Ray worker per core; 0: in process

    def parse_config(self, data: dict[str, Any]) -> ExperimentConfig:
        """A config of this algorithm from its ``model_dump`` (what a Ray worker is handed)."""
        return experiment_model((self.config,)).model_validate(data)

    def check(self, config: ExperimentConfig) -> None:
        """Cross-section validation before the run folder is made; raise ``ConfigError`` naming the key."""

    def setup(self, config: ExperimentConfig, run_dir: Path) -> Any:
        return None

    def make_env(self, config: ExperimentConfig, *, playing: bool):
        return make_env(config.game)

    @abstractmethod
    def master(self, config: ExperimentConfig, env, shared: Any):
        """The learned state (``export()``, ``load(snapshot)``); it never plays."""

    @abstractmethod
    def apply(self, master, experience: Any) -> Optional[dict]:
        """Learn one trial's experience into ``master``; optionally return its learner scalars."""

    def apply_batch(self, master, experiences: list) -> Optional[list]:
        """Consecutive trials' experience, in trial order: ``apply`` on each unless an algorithm does
        better; the trials' learner scalars (dicts or None), or None."""
        return [self.apply(master, experience) for experience in experiences]

    def publish(self, master) -> Any:
        """What players load of this master version."""
        return master.export()

    @abstractmethod
    def player(self, config: ExperimentConfig, env, shared: Any):
        """A player: ``load(published)``, ``play(env, trial) -> (trial, record, experience)``."""

    def local(self, config: ExperimentConfig, env, shared: Any):
        """The in-process run's player-and-master, or None (a player and a master, as on Ray)."""
        return None

    def trial_log(self, config: ExperimentConfig) -> TrialLog:
        return TrialLog()

    @abstractmethod
    def save(self, run_dir: Path, config: ExperimentConfig, learned: Any, shared: Any) -> None:
        """Write what a finished run learned (``learned``: the master's ``export()``) into ``run_dir``."""

    @abstractmethod
    def load_learned(self, config: ExperimentConfig, run_dir: Optional[Path]) -> tuple[Any, Any]:
        """``(learned, shared)`` of the finished run in ``run_dir`` (None: the config untrained, if that
        means anything for the algorithm, else ``ConfigError``)."""

    @abstractmethod
    def play_evaluation(self, config: ExperimentConfig, learned: Any, shared: Any, *, trials: int, epsilon: float,
                        restrict: dict[str, list[int]], seed: int, views=None) -> dict:
        """``trials`` evaluation episodes of ``learned`` (learning off) from ``eval_episode_seed(seed, k)``;
        with ``views`` (``views(env) -> EpisodeFrames``), each episode's labelled top views in ``"views"``."""

    def evaluate(self, config: ExperimentConfig, run_dir: Optional[Path], *, trials: int, epsilon: float,
                 restrict: dict[str, list[int]], seed: int, views=None) -> dict:
        """Evaluation trials of the finished run in ``run_dir`` (``mas eval``, ``mas watch``)."""
        learned, shared = self.load_learned(config, None if run_dir is None else Path(run_dir))
        return self.play_evaluation(config, learned, shared, trials=trials, epsilon=epsilon, restrict=restrict,
                                    seed=seed, views=views)


def evaluation_env(config: ExperimentConfig, views):
    """The env of an evaluation: drawn off-screen when its views are taken."""
    return make_env(config.game, **({"render_mode": "rgb_array"} if views is not None else {}))


def read_snapshot(path: Path) -> Any:
    """A run folder's ``mas.save`` file, or a one-line ``ConfigError`` naming it (missing, corrupt)."""
    if not path.is_file():
        raise ConfigError(f"{path}: missing (did the training run finish?)")
    try:
        return mas.load(path)
    except mas.CorruptSnapshotError as err:
        raise ConfigError(f"{path}: {err}") from None
