"""What a worker runs and what the learner applies, for the tabular modular algorithm (``algo: modular``).

A *trial result* is ``(trial, record, transitions)``: the metrics record of the trial (the same dict the
single-process ``modular`` run writes, ``wall_s`` included) and, per learning agent, the semi-Markov
transitions ``(s, a, r, s2, tau, done)`` its ``ModularAgent.observe`` received during the episode, in order.

:func:`apply_trial` feeds them to the master team exactly as ``TabularTeam.play_episode`` feeds a live
agent (``new_episode`` -> ``observe`` each transition -> ``replan(episode_backups)``). A ``ModularAgent``'s
state depends only on that call sequence (``act`` reads the tables, never writes them), so a master that
starts from the tables a worker started from ends in exactly the worker's state; in general the master
is the single-process learner fed every trial's experience in trial order, the experience having been
gathered with tables up to ``max_staleness`` trials old (see :mod:`trainers.distributed.learner`).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from trainers.tabular import TabularTeam, episode_seed

Transition = tuple  # (s: int, a: int, r: float, s2: int | None, tau: float, done: bool)
TrialResult = tuple  # (trial: int, record: dict, transitions: {agent: [Transition, ...]})

RNG_STREAM = 0xD157  # per-trial action streams of distributed runs: SeedSequence((seed, 0x7AB, RNG_STREAM, k))


def trial_rng(seed: int, trial: int) -> np.random.Generator:
    """Action-noise generator of trial ``trial`` in a distributed run (independent of which worker plays it)."""
    return np.random.default_rng(np.random.SeedSequence((seed, 0x7AB, RNG_STREAM, trial)))


def record_fields(trial: int, stats) -> dict[str, Any]:
    from trainers.experiments.modular import record  # the single-process run's record layout

    return record(trial, stats)


class RecordingTeam:
    """A ``TabularTeam`` whose agents log every ``observe`` call (the experience shipped to the learner)."""

    def __init__(self, env, config):
        self.config = config
        self.team = TabularTeam(env, config.algo.learners, config.seed)
        self.log: dict[str, list[Transition]] = {}
        self._wrap()

    def _wrap(self) -> None:
        self.log = {name: [] for name in self.team.agents}
        for name, agent in self.team.agents.items():
            agent.observe = _recorder(agent, self.log[name])

    def load(self, snapshot: dict) -> None:
        self.team.load(snapshot)
        self._wrap()

    def play(self, env, trial: int, rng: np.random.Generator | None = None) -> TrialResult:
        """Play trial ``trial`` (learning locally as the single-process run does); returns its result."""
        if rng is not None:
            self.team.rng = rng
        for entries in self.log.values():
            entries.clear()
        start = time.perf_counter()
        stats = self.team.play_episode(env, episode_seed(self.config.seed, trial), options={"trial": trial})
        rec = {**record_fields(trial, stats), "wall_s": time.perf_counter() - start}
        return trial, rec, {name: list(entries) for name, entries in self.log.items()}


def _recorder(agent, log: list):
    observe = type(agent).observe

    def recording_observe(s, a, r, s2, tau: float = 1.0, done: bool = False) -> int:
        log.append((int(s), int(a), float(r), None if s2 is None else int(s2), float(tau), bool(done)))
        return observe(agent, s, a, r, s2, tau, done)

    return recording_observe


def apply_trial(team: TabularTeam, transitions: dict[str, list[Transition]]) -> None:
    """Learn one trial's experience into ``team`` (the master) as ``play_episode`` would have."""
    for name, agent in team.agents.items():
        cfg = team.configs[name]
        agent.new_episode(clear_window=cfg.clear_window_each_episode)
        for t in transitions.get(name, ()):
            agent.observe(*t)
        if agent.learning:
            agent.replan(cfg.episode_backups)
