"""One agent's decisions within an episode: one compiled call per decision, the agent synced at the end.

The play loop decides ~25 times a trial between env steps that leave the CPU caches cold, where each
Python attribute look-up of ``observe`` then ``act`` costs; a ``Play`` binds the agent's arrays
once (``open``) and makes each decision one call of ``decide(s2, done, act)`` (a ``functools.partial``
of the kernel ``_decide``), which, for the agent's ``Holder``:

1. observes the held transition (state, action, summed reward, duration) ending in s2 (terminal with
   ``done``): the hard-selection step of ``mas._agent_kernel`` (score, select, learn, re-plan);
2. logs it with its prediction error in ``rows`` (s, a, r, s2 (-1 terminal), tau, done, error) and
   counts the selected module;
3. with ``act``: picks the next action epsilon-greedily at the exploration rate of the selected
   module's experience, drawing from the PCG64 state ``rng_state`` (``mas._rng``), and starts holding it.

It returns the action (-1 without ``act``), or ``RESOLVE`` where Python must finish the step (module
assignment, entry-table growth, a sweep that needs a bigger heap or a rebuilt queue), which
``resolve`` does; ``close`` writes the agent's counters back. Between ``open`` and ``close`` only
``decide``/``resolve`` may touch the agent. Soft selection (or ``compiled = False``) runs the same
protocol on ``ModularAgent.observe_act``; tests check both against observe + act, bit for bit.
"""
from __future__ import annotations

import math
from functools import partial

import numpy as np
from numba import njit

from mas._agent_kernel import PYTHON, TRAINED, _step, _window_sum, act_one, exploration_rate
from mas._rng import ArrayRNG
from mas.forward_model import Transition
from mas.holding import ACTION, DURATION, REWARD, STATE, STEPS, Holder
from mas.modular_agent import ModularAgent

RESOLVE, FULL = -3, -4
# Play.ints: the agent's scalars, then per module (max_modules each) entry counts, backups of this
# session, transitions used, the order of first use; Play.floats: per module its experience
SELECTED, LOCK, N_STEPS, LEARNING, SPAWN_OPEN, PENDING, CODE, MODULE, RESULT, N_ROWS, ORDER = range(11)
HEADER = 16


@njit(cache=True)
def _count_use(ints, M, k):
    used, first = HEADER + 2 * M, HEADER + 3 * M
    if ints[used + k] == 0:
        ints[first + k] = ints[ORDER]
        ints[ORDER] += 1
    ints[used + k] += 1


@njit(cache=True)
def _start_hold(hold_i, hold_f, s, action):
    hold_i[STATE], hold_i[ACTION], hold_i[STEPS] = s, action, 0
    hold_f[REWARD] = 0.0
    hold_f[DURATION] = 0.0


@njit(cache=True)
def _decide(mods, wt, wll, wknown, wpos, allowed, consts, ints, floats, rows, hold_i, hold_f, explore, st, s2, done,
            act):
    """The module docstring's steps 1-3 (returns the action, -1, ``RESOLVE`` or ``FULL``: ``rows`` has
    no room, nothing done)."""
    n = ints[N_ROWS]
    if n >= rows.shape[0]:
        return FULL
    M = floats.shape[0]
    n_ents, backups, totals = ints[HEADER:HEADER + M], ints[HEADER + M:HEADER + 2 * M], floats
    K = len(mods)
    S, A = mods[0][6].shape[1], mods[0][6].shape[2]
    s, a, r, tau = hold_i[STATE], hold_i[ACTION], hold_f[REWARD], hold_f[DURATION]
    if done:
        s2 = -1
    may_spawn = ints[SPAWN_OPEN] != 0 and totals[:K].min() >= consts[8]
    selected, lock, ll, code, k, result = _step(mods, n_ents, wt, wll, wknown, wpos, allowed, s, a, r, s2,
                                                S if done else s2, tau, done, ints[SELECTED], ints[LOCK],
                                                ints[LEARNING] != 0, may_spawn, ints[PENDING], consts)
    ints[SELECTED], ints[LOCK] = selected, lock
    rows[n, 0], rows[n, 1], rows[n, 2], rows[n, 3] = s, a, r, s2
    rows[n, 4], rows[n, 5], rows[n, 6] = tau, 1.0 if done else 0.0, 1.0 - math.exp(ll)
    ints[N_ROWS] = n + 1
    if code == TRAINED:
        totals[k] += 1.0
    if code == PYTHON or (code == TRAINED and result < 0):
        ints[CODE], ints[MODULE], ints[RESULT] = code, k, result
        return RESOLVE
    if code == TRAINED:
        backups[k] += result
    ints[N_STEPS] += 1
    _count_use(ints, M, selected)
    if not act or done:
        return -1
    action = act_one(mods[selected][0], s2, A, exploration_rate(explore, totals[selected]), st)
    _start_hold(hold_i, hold_f, s2, action)
    return action


@njit(cache=True)
def _reliabilities(wll, wpos, K, out):
    """``ReliabilityWindow.reliabilities``: exp(window score / length) per module, 0 while empty."""
    W, length = wll.shape[1], wpos[1]
    first = (wpos[0] - length) % W
    for k in range(K):
        out[k] = math.exp(_window_sum(wll, k, first, length, W) / length) if length else 0.0
    return out


@njit(cache=True)
def _act(mods, ints, floats, hold_i, hold_f, explore, st, s):
    """The first action of an episode, at state s, held from s."""
    selected = ints[SELECTED]
    action = act_one(mods[selected][0], s, mods[0][6].shape[2], exploration_rate(explore, floats[selected]), st)
    _start_hold(hold_i, hold_f, s, action)
    return action


class Play:
    """``agent``'s decisions over ``holder``'s transitions, exploring by ``explore`` (``exploration``)
    and drawing from ``rng_state``; see the module docstring."""

    def __init__(self, agent: ModularAgent, holder: Holder, explore: np.ndarray, rng_state: np.ndarray,
                 capacity: int = 256):
        self.agent, self.holder, self.explore, self.rng_state = agent, holder, explore, rng_state
        M = agent.max_modules
        self.ints = np.zeros(HEADER + 4 * M, dtype=np.int64)
        self.floats = np.zeros(M)
        self._reliability = np.zeros(M)  # summary's scratch
        self.rows = np.zeros((capacity, 7))
        self.compiled = False             # set by open: the agent's hard, compiled step
        self.decide = self._decide_python

    # ------------------------------------------------------------------ the session
    def explore_with(self, epsilon: float, epsilon_min: float | None = None, halflife: float = 1.0) -> None:
        """Set the exploration (``mas.modular_agent.exploration``'s parameters), in place."""
        e = self.explore
        e[0], e[1], e[2] = epsilon, math.nan if epsilon_min is None else epsilon_min, halflife

    def open(self, state: int) -> int:
        """Start an episode in ``state``: clear the log and counts, bind the agent; returns the first
        action (held from ``state``)."""
        self.ints[:] = 0
        self.holder.clear_counts()
        self.compiled = self.agent.compiled and self.agent.selection == "hard"
        if not self.compiled:
            action = self.agent.act(state, self._rate(), ArrayRNG(self.rng_state))
            self.holder.start(state, action)
            return action
        if not 0 <= state < self.agent.n_states:
            raise ValueError(f"state {state} out of range [0, {self.agent.n_states})")
        self._load()
        return int(_act(self._mods, self.ints, self.floats, self.holder.ints, self.holder.floats, self.explore,
                        self.rng_state, state))

    def resolve(self, code: int, s2: int, done: bool, act: bool) -> int:
        """Finish a decision ``decide`` handed back (``RESOLVE``), or redo one it had no room for (``FULL``)."""
        if code == FULL:
            self.rows = np.concatenate([self.rows, np.zeros_like(self.rows)])
            if self.compiled:
                self._bind()
            action = self.decide(s2, done, act)
            return self.resolve(action, s2, done, act) if action < -1 else action
        self._store()
        agent, ints = self.agent, self.ints
        if ints[CODE] == PYTHON:
            s, a, r, s2_, tau, done_f, _ = self.rows[ints[N_ROWS] - 1].tolist()
            agent._learn(Transition(int(s), int(a), r, int(s2_), tau, bool(done_f)))   # may assign a module
        else:
            planner = agent.modules[int(ints[MODULE])].planner
            planner._finish(int(ints[RESULT]), planner.n_backups)
        agent.steps += 1
        self._load()
        _count_use(self.ints, self.agent.max_modules, agent.selected)
        if not act or done:
            return -1
        return int(_act(self._mods, self.ints, self.floats, self.holder.ints, self.holder.floats, self.explore,
                        self.rng_state, s2))

    def close(self) -> None:
        """End the episode: the agent's counters, selection and tables' bookkeeping as plain observe + act
        would have left them."""
        if self.compiled:
            self._store()
        self.decide = self._decide_python

    # --------------------------------------------------------------- what it logged
    def transitions(self) -> np.ndarray:
        """This episode's observed transitions, rows (s, a, r, s2 (-1 terminal), tau, done), in order."""
        return self.rows[:self.ints[N_ROWS], :6].copy()

    def errors(self) -> np.ndarray:
        """Their prediction errors (1 - P(s'|s,a) under the module that acted), nan ones left out."""
        e = self.rows[:self.ints[N_ROWS], 6]
        return e[e == e]

    def used(self) -> list[int]:
        """Transitions observed per module (the module selected after each)."""
        M = self.agent.max_modules
        return self.ints[HEADER + 2 * M:HEADER + 3 * M].tolist()

    def most_used(self) -> int | None:
        """The module that observed most transitions (ties: the first used), None if none."""
        return self._most_used(self.ints[HEADER + 2 * self.agent.max_modules:].tolist())

    @staticmethod
    def _most_used(counts: list[int]) -> int | None:
        M = len(counts) // 2
        used, first = counts[:M], counts[M:]
        if not any(used):
            return None
        return max(range(M), key=lambda k: (used[k], -first[k]))

    def summary(self) -> dict:
        """The episode's per-learner record: the module used most (the selected one if none), the
        transitions per module, each module's reliability (``ModularAgent.reliabilities``, compiled:
        the same sums in the same order) rounded to 6 places, the mean prediction error (None if none)."""
        agent = self.agent
        K, w = len(agent.modules), agent._window
        counts = self.ints[HEADER + 2 * agent.max_modules:].tolist()    # transitions per module, first uses
        most = self._most_used(counts)
        reliability = _reliabilities(w._ll, w._pos, K, self._reliability).tolist()[:K]
        errors = self.errors()
        return {"module": agent.selected if most is None else most, "module_steps": counts[:K],
                "n_modules": K, "reliability": [round(r, 6) for r in reliability],
                "prediction_error": round(float(np.add.reduce(errors) / errors.size), 6) if errors.size else None}

    # -------------------------------------------------------------------- internals
    def _rate(self) -> float:
        return float(exploration_rate(self.explore, self.agent.modules[self.agent.selected].experience))

    def _load(self) -> None:
        """Agent -> arrays (its scalars, each module's entry count and experience), then bind the kernel
        (slice assignments: each numpy item access costs, with the caches cold between episodes)."""
        agent, ints, M = self.agent, self.ints, self.agent.max_modules
        modules = agent.modules
        K = len(modules)
        ints[SELECTED:PENDING + 1] = (agent.selected, agent.lock, agent.steps, agent.learning,
                                      agent.assign_modules and K < M and agent.allowed is None, len(agent._pending))
        ints[HEADER:HEADER + K] = [m.model._n_ent for m in modules]
        ints[HEADER + M:HEADER + 2 * M] = 0
        self.floats[:K] = [m.model.total for m in modules]
        self._mods = tuple([m.arrays() for m in modules])
        self._bind()

    def _bind(self) -> None:
        w, h = self.agent._window, self.holder
        self.decide = partial(_decide, self._mods, w._t, w._ll, w._known, w._pos, self.agent._allowed_or_all(),
                              self.agent._consts, self.ints, self.floats, self.rows, h.ints, h.floats, self.explore,
                              self.rng_state)

    def _store(self) -> None:
        """Arrays -> agent."""
        agent, M = self.agent, self.agent.max_modules
        K = len(agent.modules)
        head = self.ints[:N_ROWS + 1].tolist()
        n_ents, backups = self.ints[HEADER:HEADER + K].tolist(), self.ints[HEADER + M:HEADER + M + K].tolist()
        agent._set_selected(head[SELECTED])
        agent.lock, agent.steps = head[LOCK], head[N_STEPS]
        n = head[N_ROWS]
        if n:                                   # the last observed transition's (as observe leaves it)
            agent.last_prediction_error = float(self.rows[n - 1, 6])
        for m, n_ent, total, done in zip(agent.modules, n_ents, self.floats[:K].tolist(), backups):
            m.model._n_ent, m.model.total = n_ent, total
            m.planner.backups += done
        self.ints[HEADER + M:HEADER + 2 * M] = 0

    def _decide_python(self, s2: int, done: bool, act: bool) -> int:
        """``decide`` on ``ModularAgent.observe_act`` (soft selection, or the compiled step off)."""
        agent, h, n = self.agent, self.holder, int(self.ints[N_ROWS])
        if n >= len(self.rows):
            return FULL
        s, a, r, tau = h.state, h.action, h.reward, h.duration
        selected, action = agent.observe_act(s, a, r, None if done else s2, tau, done, act and not done,
                                             self.explore, self.rng_state)
        self.rows[n] = (s, a, r, -1 if done else s2, tau, float(done), agent.last_prediction_error)
        self.ints[N_ROWS] = n + 1
        _count_use(self.ints, agent.max_modules, selected)
        if not act or done:
            return -1
        h.start(s2, action)
        return action
