"""The seam of the 5-on-4 gate: what a gate learner sees of a decision, and what it must do.

The play loop (:mod:`trainers.algorithms.gate.team`) computes, at each decision of the passer, its
:class:`Features`: the behaviour modules' state values (the 9, or 5 without the receivers'
estimators), their binarization (the tabular gate's state) and the passer's raw observation. A
:class:`GateLearner` picks the behaviour from them and, after the episode, learns the episode's
:class:`Decision` s; so a new learner needs no change to the play loop, only a module that declares
its config and a :class:`GateLearner`, made into an algorithm by :func:`gate_algorithm`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, NamedTuple, Protocol, Sequence

import numpy as np


class Features(NamedTuple):
    """What a gate learner may decide on, at one decision of the passer."""

    values: tuple[float, ...]   # V_pass(1..4), V_shoot[, V_receive(1..4)]: the modules' state values
    state: int                  # their binarization: bit k is values[k] >= its threshold
    obs: np.ndarray             # the passer's observation (float32), no abstraction

    @property
    def bits(self) -> tuple[int, ...]:
        return tuple((self.state >> k) & 1 for k in range(len(self.values)))


class Decision(NamedTuple):
    """One decision of an episode, as the learner learns it (semi-Markov: it lasted ``tau`` seconds)."""

    agent: str          # the passer who decided
    features: Features
    action: int         # the behaviour (index into behaviours.ACTIONS)
    reward: float       # what the step paid the offence
    tau: float          # the step's simulated seconds (frames x dt): the discount is gamma ** tau
    done: bool          # the episode ended with this step; else the next decision is its successor


@dataclass(frozen=True)
class GateSpec:
    """The shape of the gate's problem, for a learner's constructor."""

    agents: tuple[str, ...]   # the attackers; each hosts its own copy of the learner's state
    n_values: int             # 9 with the receivers' estimators, 5 without
    n_states: int             # 2 ** n_values binarized states
    n_actions: int            # the five behaviours
    obs_size: int             # entries of the passer's observation
    seed: int = 0             # the run's seed: a learner's own streams (initial weights, sampling) derive from it


class GateLearner(Protocol):
    """A gate: picks a behaviour from a decision's features and learns from whole episodes.

    Each attacker hosts its own copy: ``act(agent, ...)`` decides with ``agent``'s copy. After an
    episode, ``learn_episode(decisions)`` lets each decider learn its own decisions (the successor of a
    decision is the next one in the list: the next passer's) and then circulates: every teammate's copy
    becomes the team's learner, built from all the episode's deciders' experience. Nothing is shared
    during an episode. ``export()`` is a plain picklable snapshot of the team's learner (what
    checkpoints, ``tables.mas`` and Ray workers get) and ``load(snapshot)`` takes one back into every
    copy. All randomness of acting comes from ``rng`` (the trial's own stream); learning is a
    deterministic function of the decisions (or of a stream the learner derives from them and
    ``GateSpec.seed``). ``learn_episode`` may return a dict of learner scalars (``{"loss": ...}``),
    which the run logs as ``train/<key>`` at the trial's step.

    Optionally: ``publish()``, a smaller snapshot that ``load`` also takes, what players acting on a
    master version need of it (default ``export()``); and a static ``check(config)`` that raises
    ``ConfigError`` for a config it cannot run here (before the run folder is made).
    """

    def act(self, agent: str, features: Features, epsilon: float, rng: np.random.Generator) -> int: ...

    def learn_episode(self, decisions: Sequence[Decision]) -> dict | None: ...

    def export(self) -> dict: ...

    def load(self, snapshot: dict) -> None: ...


LearnerFactory = Callable[[Any, GateSpec], GateLearner]
"""``factory(algo_config, spec) -> GateLearner``: e.g. the learner's class itself."""
