"""The per-algorithm seam of distributed training (:class:`Program`), and the program of ``algo: modular``.

The learner (:mod:`trainers.distributed.learner`) and the workers (:mod:`trainers.distributed.workers`)
know no algorithm. An algorithm that can be trained by them registers a :class:`Program` next to itself,
``register_algo(name, ..., distributed=PROGRAM)`` (:mod:`trainers.registry`; :func:`program_for` looks it
up), which answers:

- ``setup(config, run_dir)``: once, in the driver, before anything is played: what every worker needs
  besides the config (``shared``; the gate: its pretrained behaviour modules). The learner hands it to
  each worker actor's constructor, inlined when small, else ``ray.put`` once (a restarted actor gets it again):
  workers on other cluster nodes share no disk with the driver. It may write files the run folder needs.
- ``make_env(config, playing=)``: the env of a player (``playing=True``) or of the master.
- ``master(config, env, shared)``: the master tables, an object with ``export() -> tables`` (a plain
  picklable snapshot: what checkpoints and ``save`` take) and ``load(tables)``;
  ``apply(master, experience)`` learns one trial's experience into it; ``apply_batch(master, experiences)``
  a batch's, in trial order (what the learner calls; default ``apply`` on each in turn).
- ``publish(master)``: what the workers get of a master version, pickled once by the learner; the
  player's ``load`` takes it. Default ``master.export()``; the modular program publishes the live
  learner objects, which a worker unpickles ready to play in ~1 ms (into the memory of the tables they
  replace, ``RecordingTeam.loads``), where rebuilding them from the plain snapshot (``from_snapshot``)
  cost ~9 ms (3-on-1 tables, 1440 states x 27 actions, two modules).
- ``player(config, env, shared)``: what a worker hosts: ``load(tables)`` and ``play(env, trial) ->
  (trial, record, experience)``; it learns from its own trials as the single-process run does, and draws
  trial ``trial``'s action noise from a stream of that trial's own (independent of which worker plays it).
  ``record`` is the metrics record of the algorithm's single-process run, ``wall_s`` included. It may
  have ``loads(blob)``, to unpickle a published version its own way (the modular player: into the
  memory of the tables it replaces); else the worker uses ``pickle.loads``.
- ``local(config, env, shared)``: the in-process run (``--workers 0``): a player that also has
  ``export()`` and the :class:`Local` hooks (``rng_state`` of a continuing action stream to checkpoint,
  ``finish`` for end-of-run scalars). Default: ``player(...)``, when the per-trial streams make the
  player the single-process run already.
- ``trial_log(config)``: the per-trial logging of the single-process run beyond ``metrics.jsonl``
  (a :class:`TrialLog`; TensorBoard windows, images), fed in trial order after each record is written;
  its ``state()`` travels in checkpoints.
- ``save(run_dir, config, tables, shared)``: ``tables.mas`` in the single-process run's format
  (``mas eval RUN_DIR`` reads it).

The modular program (:data:`MODULAR`): a *trial result* is ``(trial, record, transitions)``, the metrics
record of the trial and, per learning agent, the semi-Markov transitions ``(s, a, r, s2, tau, done)``
its ``ModularAgent`` observed during the episode, in order (:class:`RecordingTeam`, from ``mas.play.Play``'s log).
:func:`apply_trials` feeds a batch of them to the master team exactly as ``TabularTeam.play_episode`` feeds
a live agent (``new_episode`` -> ``observe`` each transition -> ``replan(episode_backups)``, per trial). A ``ModularAgent``'s
state depends only on that call sequence (``act`` reads the tables, never writes them), so a master that
starts from the tables a worker started from ends in exactly the worker's state; in general the master
is the single-process learner fed every trial's experience in trial order, the experience having been
gathered with tables up to ``max_staleness`` trials old (see :mod:`trainers.distributed.learner`). Its
in-process run (:class:`ModularLocal`) is exactly the single-process ``modular`` run (one team, one
continuing action stream, checkpointed).
"""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from pathlib import Path
from typing import Any

import numpy as np

from trainers.tabular import TabularTeam, episode_seed

TrialResult = tuple  # (trial: int, record: dict, experience: the program's; modular: {agent: rows (s, a, r, s2, tau,
#                       done) as a float array, s2 = -1 for a terminal row: ModularAgent.observe_many's input})

RNG_STREAM = 0xD157  # per-trial action streams of distributed runs: SeedSequence((seed, 0x7AB, RNG_STREAM, k))


# ------------------------------------------------------------------------------------------ the seam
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
    """Defaults of an in-process run: per-trial action streams (no RNG state), nothing logged at the end."""

    def rng_state(self) -> Any:
        return None

    def set_rng_state(self, state: Any) -> None:
        raise ValueError("this in-process run keeps no RNG state")

    def finish(self, logger, trials: int) -> None:
        """End-of-run scalars, before the tables are saved."""


class Program(ABC):
    """How the distributed runner trains one algorithm (see the module docstring)."""

    def setup(self, config, run_dir: Path) -> Any:
        return None

    def make_env(self, config, *, playing: bool):
        from trainers.games import make_env

        return make_env(config.game)

    @abstractmethod
    def master(self, config, env, shared):
        """See the module docstring."""

    @abstractmethod
    def apply(self, master, experience) -> None:
        """See the module docstring."""

    def apply_batch(self, master, experiences: list) -> None:
        """Consecutive trials' experience, in trial order: ``apply`` on each unless a program does better."""
        for experience in experiences:
            self.apply(master, experience)

    def publish(self, master) -> Any:
        """What workers load of this master version (see the module docstring)."""
        return master.export()

    @abstractmethod
    def player(self, config, env, shared):
        """See the module docstring."""

    def local(self, config, env, shared):
        return self.player(config, env, shared)

    def trial_log(self, config) -> TrialLog:
        return TrialLog()

    @abstractmethod
    def save(self, run_dir: Path, config, tables: dict, shared) -> None:
        """See the module docstring."""


def program_for(config) -> Program:
    """The registered program of ``config.algo.name`` (``ConfigError`` if it has none)."""
    from trainers.config import ConfigError
    from trainers.registry import get_algo

    program = get_algo(config.algo.name).distributed
    if program is None:
        raise ConfigError(f"algo.name: {config.algo.name!r} has no distributed program (it runs in one process)")
    return program


# --------------------------------------------------------------------------------------------- modular
def trial_rng(seed: int, trial: int) -> np.random.Generator:
    """Action-noise generator of trial ``trial`` in a distributed run (independent of which worker plays it)."""
    return np.random.default_rng(np.random.SeedSequence((seed, 0x7AB, RNG_STREAM, trial)))


def record_fields(trial: int, stats) -> dict[str, Any]:
    from trainers.experiments.modular import record  # the single-process run's record layout

    return record(trial, stats)


class RecordingTeam:
    """A ``TabularTeam`` that keeps each episode's observed transitions (the experience shipped to the learner)."""

    def __init__(self, env, config):
        self.config = config
        self.team = TabularTeam(env, config.algo.learners, config.seed)
        self.team.record = True   # each episode's observed transitions (TabularTeam.last_transitions)
        self._leave_assignment_to_the_learner()

    def _leave_assignment_to_the_learner(self) -> None:
        for agent in self.team.agents.values():
            agent.assign_modules = False  # the learner assigns modules, on the complete experience

    def load(self, tables: dict) -> None:
        """Play on ``tables``: a plain snapshot or the master's own learner objects (``TabularTeam.load``)."""
        self.team.load(tables)
        self._leave_assignment_to_the_learner()

    def loads(self, blob: bytes):
        """Unpickle a published master version into the memory of the tables it replaces (warm, where
        fresh arrays cost a page fault per page: ~1.3 ms of a ~1.8 ms load of the Fig. 7 tables); the
        caller then ``load``s it, which drops the old tables."""
        import pickle

        from mas._pickling import reusing

        with reusing([b for agent in self.team.agents.values() for b in agent.buffers()]):
            return pickle.loads(blob)

    def play(self, env, trial: int, rng: np.random.Generator | None = None) -> TrialResult:
        """Play trial ``trial`` (learning locally as the single-process run does); returns its result.

        Action noise from ``rng``, by default the trial's own stream ``trial_rng(seed, trial)``."""
        if rng is None:
            self.team.use_rng(trial_rng(self.config.seed, trial))
        else:
            self.team.rng = rng
        start = time.perf_counter()
        stats = self.team.play_episode(env, episode_seed(self.config.seed, trial), options={"trial": trial})
        rec = {**record_fields(trial, stats), "wall_s": time.perf_counter() - start}
        return trial, rec, self.team.last_transitions


def apply_trial(team: TabularTeam, transitions: dict[str, np.ndarray]) -> None:
    """Learn one trial's experience into ``team`` (the master) as ``play_episode`` would have."""
    apply_trials(team, [transitions])


def apply_trials(team: TabularTeam, trials: list[dict[str, np.ndarray]]) -> None:
    """Learn consecutive trials' experience into ``team`` in order, as ``play_episode`` would have: each
    agent replays every trial (``new_episode``, ``observe`` each transition, ``replan``) in compiled
    calls (``ModularAgent.replay``; the agents share nothing, so agent by agent is trial by trial)."""
    for name, agent in team.agents.items():
        cfg = team.configs[name]
        agent.replay([transitions.get(name, ()) for transitions in trials],
                     clear_window=cfg.clear_window_each_episode, episode_backups=cfg.episode_backups)


class ModularLocal(Local):
    """``--workers 0``: exactly the single-process ``modular`` run (one team, one continuing action stream)."""

    def __init__(self, config, env):
        self.config = config
        self.team = TabularTeam(env, config.algo.learners, config.seed)
        self.env_s = self.learner_s = 0.0

    def play(self, env, trial: int) -> TrialResult:
        start = time.perf_counter()
        stats = self.team.play_episode(env, episode_seed(self.config.seed, trial), options={"trial": trial})
        self.env_s, self.learner_s = self.env_s + stats.env_s, self.learner_s + stats.learner_s
        return trial, {**record_fields(trial, stats), "wall_s": time.perf_counter() - start}, None

    def export(self) -> dict:
        return self.team.export()

    def load(self, tables: dict) -> None:
        self.team.load(tables)

    def rng_state(self) -> Any:
        return self.team.rng_state()

    def set_rng_state(self, state: Any) -> None:
        self.team.set_rng_state(state)

    def finish(self, logger, trials: int) -> None:
        logger.scalar("perf/learner_fraction", self.learner_s / max(self.env_s, 1e-9), trials)


class ModularProgram(Program):
    """``algo: modular``: workers ship each trial's observed transitions, the master replays them."""

    def master(self, config, env, shared) -> TabularTeam:
        return TabularTeam(env, config.algo.learners, config.seed)  # the master tables (never plays)

    def apply(self, master: TabularTeam, experience) -> None:
        apply_trial(master, experience)

    def apply_batch(self, master: TabularTeam, experiences: list) -> None:
        apply_trials(master, experiences)

    def publish(self, master: TabularTeam) -> dict:
        """The master's ``ModularAgent`` objects themselves: the learner pickles them (in-band, so a
        worker's unpickled arrays are its own and writable): exact copies of the master, as a snapshot
        round trip is too, but ready to play without rebuilding the entry table."""
        return master.agents

    def player(self, config, env, shared) -> RecordingTeam:
        return RecordingTeam(env, config)

    def local(self, config, env, shared) -> ModularLocal:
        return ModularLocal(config, env)

    def save(self, run_dir: Path, config, tables: dict, shared) -> None:
        from trainers.experiments.modular import save_tables

        save_tables(run_dir, config, tables)


MODULAR = ModularProgram()
