"""State-change transitions: an agent keeps its action while its abstract state stays the same.

Asada et al.'s remedy for the state-action deviation problem of coarse states (the Fig. 7 and Table 1
configs' ``hold``): the agent acts when its discretised state changes, or after ``hold`` env steps
in the same state, and observes one semi-Markov transition per such decision, with the reward summed
and the duration (simulated seconds) accumulated over the env steps it spans.

``Holder`` is one agent's held transition in two small arrays, advanced per env step by the kernel
``_advance`` (accumulate, discretise, decide whether the hold ends): ``mas.play``'s compiled step runs
it inside its one call per env step, and ``Holder.advance`` is it called from Python (the Python play
path). ``Discretizer`` is the reference of the state.
"""
from __future__ import annotations

from functools import partial

import numpy as np
from numba import njit

from mas.abstraction import Discretizer, state_of

STATE, ACTION, STEPS = 0, 1, 2     # Holder.ints: the held transition; then env steps per action
COUNTS = 3
REWARD, DURATION = 0, 1            # Holder.floats


@njit(cache=True)
def _advance(meta, edges, n_obs, hold, ints, floats, obs, reward, tau, ended):
    """One env step of the held action: count it, add its reward and duration, discretise ``obs``.
    Returns the new state when the hold ends (the state changed, ``ended``, or ``hold`` steps), else -1."""
    if obs.shape[0] != n_obs:
        raise ValueError("observation of the wrong length for this Discretizer")
    ints[COUNTS + ints[ACTION]] += 1
    floats[REWARD] += reward
    floats[DURATION] += tau
    ints[STEPS] += 1
    s2 = state_of(obs, meta, edges)
    if s2 == ints[STATE] and not ended and ints[STEPS] < hold:
        return -1
    return s2


class Holder:
    """One agent's held transition within an episode: ``start(state, action)``, then per env step
    ``advance(obs, reward, tau, ended)``: -1 while the action is kept, else the state s2 the transition
    (``state``, ``action``, ``reward``, ``duration``) ends in; ``acted`` counts env steps per action."""

    def __init__(self, discretizer: Discretizer, n_actions: int, hold: int = 1):
        if hold < 1 or n_actions < 1:
            raise ValueError(f"need hold >= 1 and n_actions >= 1, got {hold}, {n_actions}")
        self.discretizer, self.n_actions, self.hold = discretizer, int(n_actions), int(hold)
        self.ints = np.zeros(COUNTS + self.n_actions, dtype=np.int64)
        self.floats = np.zeros(2)
        self.params = np.array([len(discretizer.obs_names), self.hold], dtype=np.int64)   # for packed kernels
        self.advance = partial(_advance, discretizer._meta, discretizer._edges, len(discretizer.obs_names),
                               self.hold, self.ints, self.floats)

    def start(self, state: int, action: int) -> None:
        """Hold ``action`` from ``state`` (a fresh transition: no reward, no duration, no steps yet)."""
        if not (0 <= state < self.discretizer.n_states and 0 <= action < self.n_actions):
            raise ValueError(f"state {state} or action {action} out of range "
                             f"[0, {self.discretizer.n_states}) x [0, {self.n_actions})")
        ints, floats = self.ints, self.floats
        ints[STATE], ints[ACTION], ints[STEPS] = state, action, 0
        floats[REWARD] = floats[DURATION] = 0.0

    def clear_counts(self) -> None:
        self.ints[COUNTS:] = 0

    @property
    def state(self) -> int:
        return int(self.ints[STATE])

    @property
    def action(self) -> int:
        return int(self.ints[ACTION])

    @property
    def reward(self) -> float:
        return float(self.floats[REWARD])

    @property
    def duration(self) -> float:
        return float(self.floats[DURATION])

    @property
    def acted(self) -> list[int]:
        return self.ints[COUNTS:].tolist()
