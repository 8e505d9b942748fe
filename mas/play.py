"""One agent's decisions within an episode: one compiled call per env step, the agent synced at the end.

The play loop runs every env step of every learner between env steps that leave the CPU caches cold,
where each Python attribute look-up, and each array numba must type and unbox, costs. A ``Play`` packs
the agent's arrays once (``open``; ``mas._packed``) and makes each env step one call of
``step(obs, reward, tau, ended, done)`` (a ``functools.partial`` of the kernel for the agent's number of
modules), which advances the agent's ``Holder`` (discretise, accumulate, decide whether the hold ends)
and, when the held transition (state, action, summed reward, duration) ends in s2 (terminal with
``done``):

1. observes it: the hard-selection step of ``mas._agent_kernel`` (score, select, learn, re-plan);
2. logs it with its prediction error in ``rows`` (s, a, r, s2 (-1 terminal), tau, done, error, held: 1 when
   learning by episode held it, which ``close`` and ``resolve`` hand to the agent in order) and counts the
   selected module;
3. unless ``ended`` or ``done``: picks the next action epsilon-greedily (on the selected module's Q, or on
   the responsibility-mixed Q: ``act_on="mixture"``) at the exploration rate of the selected module's
   experience, drawing from the PCG64 state ``rng_state`` (``mas._rng``), and starts
   holding it.

It returns ``KEEP`` while the action is held, else the next action (-1 after the last transition), or a
code below ``KEEP`` where Python must finish the step, which ``resolve(code)`` does: ``RESOLVE`` (module
assignment, entry-table growth, a sweep that needs a bigger heap or a rebuilt queue) or ``FULL`` (the
log is full: it grows). ``close`` writes the agent's counters back. Between ``open`` and ``close`` only
``step``/``resolve`` may touch the agent. Soft selection (``compiled = False``, or more modules than
``_STEPS`` has kernels for) runs the same protocol on ``Holder.advance`` and ``ModularAgent.observe_act``;
tests check both against observe + act, bit for bit.
"""
from __future__ import annotations

import math
from functools import partial

import numpy as np
from numba import njit

from mas._agent_kernel import HELD, PYTHON, TRAINED, _step, _window_sum, act_mixture, act_one, exploration_rate
from mas._packed import Packed, b1_2, f8_1, f8_2, f8_3, i8_1, i8_2, u8_1
from mas._rng import ArrayRNG
from mas.forward_model import Transition
from mas.holding import ACTION, COUNTS, DURATION, REWARD, STATE, STEPS, Holder, _advance
from mas.modular_agent import ModularAgent, exploration

KEEP, RESOLVE, FULL = -2, -3, -4
# Play.ints: the agent's scalars, the step Python finishes (s2, done, act, the action decided), the log's
# rows before which the held ones were handed to the agent, then per module (max_modules each) entry
# counts, backups of this session, transitions used, the order of first use; Play.floats: per module its
# experience
(SELECTED, LOCK, N_STEPS, LEARNING, SPAWN_OPEN, PENDING, CODE, MODULE, RESULT, N_ROWS, ORDER,
 S2, DONE, ACT, NEXT, FLUSHED) = range(16)
HEADER = 16
# The packed slots (mas._packed): the Holder's and the gate's arrays, the Play's own, then per module
# LearningModule.arrays()
(META, EDGES, HOLD_PARAMS, HOLD_I, HOLD_F, WT, WLL, WKNOWN, WPOS, ALLOWED, CONSTS, INTS, FLOATS, ROWS, EXPLORE,
 RNG) = range(16)
FIXED_KINDS = ("i8_2", "f8_1", "i8_1", "i8_1", "f8_1", "f8_2", "f8_2", "b1_2", "i8_1", "i8_1", "f8_1", "i8_1",
               "f8_1", "f8_2", "f8_1", "u8_1")
MODULE_KINDS = ("f8_1", "i8_1", "f8_2", "i8_2", "f8_1", "i8_1", "f8_3")   # F, I, heap, ent, cnt, heads, stats
FIRST_MODULE, PER_MODULE = len(FIXED_KINDS), len(MODULE_KINDS)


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
    """The module docstring's steps 1-3 (returns the action, -1, ``RESOLVE``, or ``FULL``: done, the action
    in ``ints[NEXT]``, no room left in ``rows``); ``rows`` must have room for one more."""
    n = ints[N_ROWS]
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
    rows[n, 7] = 1.0 if code == HELD else 0.0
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
    action = -1
    if act and not done:
        e = exploration_rate(explore, totals[selected])
        if consts[10] != 0.0 and K > 1 and lock == 0:
            action = act_mixture(mods, allowed, wll, wpos, s2, A, e, st, consts[11])
        else:
            action = act_one(mods[selected][0], s2, A, e, st)
        _start_hold(hold_i, hold_f, s2, action)
    if n + 1 == rows.shape[0]:
        ints[NEXT] = action
        return FULL
    return action


@njit("Tuple((float64[::1], int64[::1], float64[:, ::1], int64[:, ::1], float64[::1], int64[::1], "
      "float64[:, :, ::1]))(int64[::1], int64)", cache=True)   # (one signature: see mas._packed's views)
def _module(ctx, k):
    """Module k's packed arrays, as ``LearningModule.arrays()``."""
    j = FIRST_MODULE + PER_MODULE * k
    return (f8_1(ctx, j), i8_1(ctx, j + 1), f8_2(ctx, j + 2), i8_2(ctx, j + 3), f8_1(ctx, j + 4), i8_1(ctx, j + 5),
            f8_3(ctx, j + 6))


@njit(cache=True)
def _hold(ctx, obs, reward, tau, ended):
    """The first half of an env step (the module docstring's ``step``): advance the hold; s2, or -1 while held."""
    params = i8_1(ctx, HOLD_PARAMS)
    return _advance(i8_2(ctx, META), f8_1(ctx, EDGES), params[0], params[1], i8_1(ctx, HOLD_I), f8_1(ctx, HOLD_F),
                    obs, reward, tau, ended)


@njit(cache=True)
def _on_decision(ctx, mods, s2, ended, done):
    """The second half, when the hold ended in s2: steps 1-3 with the modules ``mods``."""
    ints, act = i8_1(ctx, INTS), not ended
    ints[S2], ints[DONE], ints[ACT] = s2, done, act
    return _decide(mods, f8_2(ctx, WT), f8_2(ctx, WLL), b1_2(ctx, WKNOWN), i8_1(ctx, WPOS), i8_1(ctx, ALLOWED),
                   f8_1(ctx, CONSTS), ints, f8_1(ctx, FLOATS), f8_2(ctx, ROWS), i8_1(ctx, HOLD_I), f8_1(ctx, HOLD_F),
                   f8_1(ctx, EXPLORE), u8_1(ctx, RNG), s2, done, act)


# One kernel per number of modules (numba's tuples have a fixed length); more modules play in Python. The
# modules' views are made only when the hold ended: most steps only hold, and each view reads the packed
# array, cold after the env's step.
@njit(cache=True)
def _step1(ctx, obs, reward, tau, ended, done):
    s2 = _hold(ctx, obs, reward, tau, ended)
    if s2 < 0:
        return KEEP
    return _on_decision(ctx, (_module(ctx, 0),), s2, ended, done)


@njit(cache=True)
def _step2(ctx, obs, reward, tau, ended, done):
    s2 = _hold(ctx, obs, reward, tau, ended)
    if s2 < 0:
        return KEEP
    return _on_decision(ctx, (_module(ctx, 0), _module(ctx, 1)), s2, ended, done)


@njit(cache=True)
def _step3(ctx, obs, reward, tau, ended, done):
    s2 = _hold(ctx, obs, reward, tau, ended)
    if s2 < 0:
        return KEEP
    return _on_decision(ctx, (_module(ctx, 0), _module(ctx, 1), _module(ctx, 2)), s2, ended, done)


@njit(cache=True)
def _step4(ctx, obs, reward, tau, ended, done):
    s2 = _hold(ctx, obs, reward, tau, ended)
    if s2 < 0:
        return KEEP
    return _on_decision(ctx, (_module(ctx, 0), _module(ctx, 1), _module(ctx, 2), _module(ctx, 3)), s2, ended, done)


_STEPS = (_step1, _step2, _step3, _step4)


@njit(cache=True)
def _reliabilities(wll, wpos, K, out):
    """``ReliabilityWindow.reliabilities``: exp(window score / length) per module, 0 while empty."""
    W, length = wll.shape[1], wpos[1]
    first = (wpos[0] - length) % W
    for k in range(K):
        out[k] = math.exp(_window_sum(wll, k, first, length, W) / length) if length else 0.0
    return out


@njit(cache=True)
def _most_used(ints, M):
    """The module that observed most transitions (ties: the first used), -1 if none."""
    used, first = HEADER + 2 * M, HEADER + 3 * M
    best = -1
    for k in range(M):
        if ints[used + k] > 0 and (best < 0 or ints[used + k] > ints[used + best]
                                   or (ints[used + k] == ints[used + best] and ints[first + k] < ints[first + best])):
            best = k
    return best


@njit(cache=True)
def _block_sum(a, lo, n):
    """numpy's sum of a block of at most 128 float64: in order below 8, else in 8 running sums."""
    if n < 8:
        total = 0.0
        for i in range(lo, lo + n):
            total += a[i]
        return total
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = 8
    while i < n - n % 8:
        j = lo + i
        r0 += a[j]
        r1 += a[j + 1]
        r2 += a[j + 2]
        r3 += a[j + 3]
        r4 += a[j + 4]
        r5 += a[j + 5]
        r6 += a[j + 6]
        r7 += a[j + 7]
        i += 8
    total = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    for j in range(lo + i, lo + n):
        total += a[j]
    return total


@njit(cache=True)
def _pairwise_sum(a, lo, n):
    """The sum of a[lo:lo + n] in numpy's order, so that it equals ``np.add.reduce`` bit for bit: numpy
    halves a range of more than 128 (the half rounded down to a multiple of 8) and adds the two halves'
    sums. Walked with a stack, not recursion: numba's cache does not reload recursive functions safely."""
    if n <= 128:
        return _block_sum(a, lo, n)
    starts, sizes, phases = np.empty(64, np.int64), np.empty(64, np.int64), np.zeros(64, np.int64)
    sums = np.empty(64)
    starts[0], sizes[0], top, done = lo, n, 1, 0
    while top:
        k = top - 1
        m = sizes[k]
        half = m // 2 - (m // 2) % 8
        if m <= 128:                 # a block: its sum waits for its sibling's
            sums[done] = _block_sum(a, starts[k], m)
            done += 1
            top -= 1
        elif phases[k] < 2:          # the left half, then the right half
            right = phases[k]
            phases[k] += 1
            starts[top], sizes[top], phases[top] = starts[k] + right * half, half if right == 0 else m - half, 0
            top += 1
        else:                        # both halves summed
            done -= 1
            sums[done - 1] += sums[done]
            top -= 1
    return sums[0]


@njit(cache=True)
def _error_mean(rows, n):
    """``np.mean`` of the first n rows' prediction errors that are not nan (nan if none), bit for bit."""
    kept = np.empty(n)
    m = 0
    for i in range(n):
        e = rows[i, 6]
        if e == e:
            kept[m] = e
            m += 1
    return _pairwise_sum(kept, 0, m) / m if m else math.nan


@njit(cache=True)
def _summarize(wll, wpos, ints, K, M, reliability, rows):
    """``Play.summary``'s numbers: the reliabilities into ``reliability``; returns (``_most_used``, the
    mean prediction error of the log, nan if none)."""
    _reliabilities(wll, wpos, K, reliability)
    return _most_used(ints, M), _error_mean(rows, ints[N_ROWS])


@njit(cache=True)
def _act(ctx, s, K):
    """The first action of an episode, or after a step Python finished, at state s, held from s (K modules)."""
    ints, consts = i8_1(ctx, INTS), f8_1(ctx, CONSTS)
    selected = ints[SELECTED]
    j = FIRST_MODULE + PER_MODULE * selected
    A = f8_3(ctx, j + 6).shape[2]
    e, st = exploration_rate(f8_1(ctx, EXPLORE), f8_1(ctx, FLOATS)[selected]), u8_1(ctx, RNG)
    if consts[10] != 0.0 and K > 1 and ints[LOCK] == 0:      # acting on the mixture (one tuple size each)
        allowed, wll, wpos, temperature = i8_1(ctx, ALLOWED), f8_2(ctx, WLL), i8_1(ctx, WPOS), consts[11]
        if K == 2:
            action = act_mixture((_module(ctx, 0), _module(ctx, 1)), allowed, wll, wpos, s, A, e, st, temperature)
        elif K == 3:
            action = act_mixture((_module(ctx, 0), _module(ctx, 1), _module(ctx, 2)), allowed, wll, wpos, s, A, e,
                                 st, temperature)
        else:
            action = act_mixture((_module(ctx, 0), _module(ctx, 1), _module(ctx, 2), _module(ctx, 3)), allowed, wll,
                                 wpos, s, A, e, st, temperature)
    else:
        action = act_one(f8_1(ctx, j), s, A, e, st)
    _start_hold(i8_1(ctx, HOLD_I), f8_1(ctx, HOLD_F), s, action)
    return action


@njit(cache=True)
def _open_act(ctx, s, K):
    """An episode's first action (``_act``), the Holder's steps per action cleared first."""
    i8_1(ctx, HOLD_I)[COUNTS:] = 0
    return _act(ctx, s, K)


class Play:
    """``agent``'s decisions over ``holder``'s transitions, exploring by ``explore`` (``exploration``)
    and drawing from ``rng_state``; see the module docstring."""

    def __init__(self, agent: ModularAgent, holder: Holder, explore: np.ndarray, rng_state: np.ndarray,
                 capacity: int = 256):
        if capacity < 1:
            raise ValueError(f"capacity must be >= 1, got {capacity}")
        self.agent, self.holder, self.explore, self.rng_state = agent, holder, explore, rng_state
        M = agent.max_modules
        self.ints = np.zeros(HEADER + 4 * M, dtype=np.int64)
        self.floats = np.zeros(M)
        self._reliability = np.zeros(M)  # summary's scratch
        self.rows = np.zeros((capacity, 8))   # (the log's 7 columns, held: learning by episode)
        self._packed = Packed(FIRST_MODULE + PER_MODULE * min(M, len(_STEPS)))
        self.compiled = False             # set by open: the agent's hard, compiled step
        self.step = self._step_python

    # ------------------------------------------------------------------ the session
    def explore_with(self, epsilon: float, epsilon_min: float | None = None, halflife: float = 1.0) -> None:
        """Set the exploration (``mas.modular_agent.exploration``'s parameters), in place."""
        exploration(epsilon, epsilon_min, halflife, out=self.explore)

    def open(self, state: int) -> int:
        """Start an episode in ``state``: clear the log and counts, bind the agent; returns the first
        action (held from ``state``)."""
        if not 0 <= state < self.agent.n_states:
            raise ValueError(f"state {state} out of range [0, {self.agent.n_states})")
        self.compiled = self.agent.fast_step
        self.step = self._step_python
        if self.compiled:
            self._load(fresh=True)
        if self.compiled:             # (unless _load found more modules than kernels)
            return int(_open_act(self._packed.ctx, state, len(self.agent.modules)))
        self.ints[:] = 0
        self.holder.clear_counts()
        return self._first_action(state)

    def resolve(self, code: int) -> int:
        """Finish the step ``step`` handed back (``RESOLVE``, ``FULL``); returns its action."""
        ints = self.ints
        if code == FULL:
            self._grow()
            return int(ints[NEXT])
        self._store()
        agent = self.agent
        if ints[CODE] == PYTHON:
            s, a, r, s2_, tau, done_f, _, _ = self.rows[ints[N_ROWS] - 1].tolist()
            agent._learn(Transition(int(s), int(a), r, int(s2_), tau, bool(done_f)))   # may assign a module
        else:
            planner = agent.modules[int(ints[MODULE])].planner
            planner._finish(int(ints[RESULT]), planner.n_backups)
        agent.steps += 1
        self._load()
        _count_use(ints, agent.max_modules, agent.selected)
        if ints[N_ROWS] == len(self.rows):
            self._grow()
        if not ints[ACT] or ints[DONE]:
            return -1
        return self._first_action(int(ints[S2]))

    def close(self) -> None:
        """End the episode: the agent's counters, selection and tables' bookkeeping as plain observe + act
        would have left them."""
        if self.compiled:
            self._store()
        self.step = self._step_python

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

    @property
    def selected(self) -> int:
        """The module the agent's gate has selected now, during the episode."""
        return int(self.ints[SELECTED]) if self.compiled else self.agent.selected

    def most_used(self) -> int | None:
        """The module that observed most transitions (ties: the first used), None if none."""
        k = _most_used(self.ints, self.agent.max_modules)
        return None if k < 0 else int(k)

    def summary(self) -> dict:
        """The episode's per-learner record: the module used most (the selected one if none), the
        transitions per module, each module's reliability (``ModularAgent.reliabilities``, compiled:
        the same sums in the same order) rounded to 6 places, the mean prediction error (None if none;
        compiled in np.mean's order of summation), all in one compiled call: numpy calls cost most with
        the caches cold after an episode."""
        agent, ints = self.agent, self.ints
        K, M, w = len(agent.modules), agent.max_modules, agent._window
        most, mean = _summarize(w._ll, w._pos, ints, K, M, self._reliability, self.rows)
        return {"module": agent.selected if most < 0 else int(most),
                "module_steps": ints[HEADER + 2 * M:HEADER + 2 * M + K].tolist(), "n_modules": K,
                "reliability": [round(r, 6) for r in self._reliability[:K].tolist()],
                "prediction_error": round(mean, 6) if mean == mean else None}

    # -------------------------------------------------------------------- internals
    def _rate(self) -> float:
        return float(exploration_rate(self.explore, self.agent.modules[self.agent.selected].experience))

    def _first_action(self, state: int) -> int:
        if self.compiled:
            return int(_act(self._packed.ctx, state, len(self.agent.modules)))
        action = self.agent.act(state, self._rate(), ArrayRNG(self.rng_state))
        self.holder.start(state, action)
        return action

    def _load(self, fresh: bool = False) -> None:
        """Agent -> arrays (its scalars, each module's entry count and experience; ``fresh``: all of ``ints``,
        the session's log and counts at 0), then pack them for the kernel of its number of modules, or,
        past those, play on in Python (whole-slice assignments: each numpy call or item access costs, with
        the caches cold between episodes)."""
        agent, ints, M = self.agent, self.ints, self.agent.max_modules
        modules = agent.modules
        K = len(modules)
        head = [agent.selected, agent.lock, agent.steps, agent.learning,
                agent.assign_modules and K < M and agent.allowed is None, len(agent._pending)]
        n_ents = [m.model._n_ent for m in modules]
        if fresh:
            ints[:] = head + [0] * (HEADER - len(head)) + n_ents + [0] * (4 * M - K)
        else:
            ints[SELECTED:PENDING + 1] = head
            ints[HEADER:HEADER + K] = n_ents
            ints[HEADER + M:HEADER + 2 * M] = 0
        self.floats[:K] = [m.model.total for m in modules]
        if K > len(_STEPS):
            self.compiled, self.step = False, self._step_python
            return
        self._pack()
        self.step = partial(_STEPS[K - 1], self._packed.ctx)

    def _pack(self) -> None:
        w, h, packed = self.agent._window, self.holder, self._packed
        packed.put(0, (h.discretizer._meta, h.discretizer._edges, h.params, h.ints, h.floats, w._t, w._ll, w._known,
                       w._pos, self.agent._allowed_or_all(), self.agent._consts, self.ints, self.floats, self.rows,
                       self.explore, self.rng_state), FIXED_KINDS)
        for k, m in enumerate(self.agent.modules):
            packed.put(FIRST_MODULE + PER_MODULE * k, m.arrays(), MODULE_KINDS)

    def _grow(self) -> None:
        """Twice the room in the log (its arrays packed again)."""
        self.rows = np.concatenate([self.rows, np.zeros_like(self.rows)])
        if self.compiled:
            self._pack()

    def _store(self) -> None:
        """Arrays -> agent."""
        agent, M = self.agent, self.agent.max_modules
        K = len(agent.modules)
        head = self.ints.tolist()   # (one numpy call)
        n_ents, backups = head[HEADER:HEADER + K], head[HEADER + M:HEADER + M + K]
        n, flushed = head[N_ROWS], head[FLUSHED]
        if n > flushed and agent.learn_by == "episode":   # the rows the kernel held, in order, to the agent
            logged = self.rows[flushed:n]
            agent._hold_rows(logged[logged[:, 7] != 0, :6])
        self.ints[FLUSHED] = n
        agent._set_selected(head[SELECTED])
        agent.lock, agent.steps = head[LOCK], head[N_STEPS]
        if n:                                   # the last observed transition's (as observe leaves it)
            agent.last_prediction_error = float(self.rows[n - 1, 6])
        for m, n_ent, total, done in zip(agent.modules, n_ents, self.floats[:K].tolist(), backups):
            m.model._n_ent, m.model.total = n_ent, total
            m.planner.backups += done
        self.ints[HEADER + M:HEADER + 2 * M] = 0

    def _step_python(self, obs: np.ndarray, reward: float, tau: float, ended: bool, done: bool) -> int:
        """``step`` on ``Holder.advance`` and ``ModularAgent.observe_act`` (soft selection, or the compiled
        step off)."""
        s2 = self.holder.advance(obs, reward, tau, ended)
        if s2 < 0:
            return KEEP
        agent, h, ints = self.agent, self.holder, self.ints
        n, act = int(ints[N_ROWS]), not ended
        s, a, r, tau = h.state, h.action, h.reward, h.duration
        selected, action = agent.observe_act(s, a, r, None if done else s2, tau, done, act and not done,
                                             self.explore, self.rng_state)
        self.rows[n] = (s, a, r, -1 if done else s2, tau, float(done), agent.last_prediction_error, 0.0)
        ints[N_ROWS] = n + 1
        if n + 1 == len(self.rows):
            self._grow()
        _count_use(ints, agent.max_modules, selected)
        if not act or done:
            return -1
        h.start(s2, action)
        return action
