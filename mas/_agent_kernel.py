"""The hard-selection ``ModularAgent.observe`` step compiled (numba): score the transition under every
module, push it into the reliability window, select the module, train the selected one.

It is the Python step of ``mas.modular_agent`` and ``mas.selection`` (same arithmetic in the same
order: the sums run oldest to newest, the selection keeps the current module on ties), written for
one compiled call per transition (``observe_one``, the play loop) or per sequence of whole episodes
(``replay_seq``: a learner replaying a batch of trials, their between-episode sweeps included), since
the gate steps on every transition of every episode. The rare cases go back to Python (``PYTHON``):
module assignment (an unexplained transition, or held transitions waiting), a new model entry with no
room left in the entry table; so does a sweep that needs a bigger heap or a rebuilt queue (``update``
or the sweep < 0: ``Planner._finish``). The Python step stays
the reference and the general path (soft selection); tests check that both agree bit for bit.

Arguments: ``mods`` is a tuple with one tuple per module, ``LearningModule.arrays()`` (the layout of
``mas._sweep``); ``n_ents`` their entry counts (updated in place); the window is
``mas.selection.ReliabilityWindow``'s ring buffers; ``consts`` = (min_visits, log(spawn_threshold),
min_known, gamma, theta, n_backups, prior / (S + 1), prior, min_experience, 1 if learning by episode else 0,
1 if acting on the mixture (hard selection) else 0, temperature).
Learning by episode, a transition the selected module would learn with several modules and no lock is not
learned but handed back as ``HELD`` (``ModularAgent._train``); ``replay_seq`` marks such rows in ``held``.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from mas import _rng
from mas._sweep import _count, _drain, _find, greedy, nth_best, update

TRAINED, NOT_TRAINED, PYTHON, HELD = 0, 1, 2, 3   # HELD: learning by episode, the caller holds it
DONE, ROW, SWEEP, ENDED = 0, 1, 2, 3   # replay_seq: finished; a row, or a module's sweep, needs Python;
# learning by episode, an episode's rows are done and Python learns the held ones (then the sweeps)


@njit(cache=True)
def _window_sum(wll, k, first, length, W):
    sc = 0.0
    for age in range(length):
        sc += wll[k, (first + age) % W]
    return sc


@njit(cache=True)
def _step(mods, n_ents, wt, wll, wknown, wpos, allowed, s, a, r, s2, x, tau, done, selected, lock, learning,
          may_spawn, pending, consts):
    """One transition; returns (selected, lock, log P of it under the module selected before, code,
    the trained module, its planner ``update`` result). ``x`` is the model's outcome index (the terminal
    for a done transition), ``s2`` the transition's own (stored in the window)."""
    min_visits, log_threshold, min_known, prior_each, prior = consts[0], consts[1], int(consts[2]), consts[6], consts[7]
    K = len(mods)
    W = wt.shape[0]
    i = wpos[0]
    ll_prev = 0.0
    for k in range(K):
        ent, cnt, heads, stats = mods[k][3], mods[k][4], mods[k][5], mods[k][6]
        n = stats[0, s, a]
        e = _find(ent, heads, s * stats.shape[2] + a, x)
        c = 0.0 if e < 0 else cnt[e]
        ll = math.log((c + prior_each) / (n + prior))
        wll[k, i] = ll
        wknown[k, i] = n >= min_visits
        if k == selected:
            ll_prev = ll
    wt[i, 0], wt[i, 1], wt[i, 2], wt[i, 3], wt[i, 4], wt[i, 5] = s, a, r, s2, tau, 1.0 if done else 0.0
    wpos[0] = (i + 1) % W
    if wpos[1] < W:
        wpos[1] += 1
    length = wpos[1]
    first = (wpos[0] - length) % W
    if lock > 0:                     # ModularAgent._select with hard choose()
        lock -= 1
    elif K > 1:
        best = -math.inf
        current = math.nan
        for j in range(allowed.shape[0]):
            sc = _window_sum(wll, allowed[j], first, length, W)
            if j == 0 or sc > best:
                best = sc
            if allowed[j] == selected:
                current = sc
        if not current >= best:      # (nan: the current module is not allowed)
            for j in range(allowed.shape[0]):
                if _window_sum(wll, allowed[j], first, length, W) >= best:
                    selected = allowed[j]
                    break
    if not learning:
        return selected, lock, ll_prev, NOT_TRAINED, selected, 0
    if pending > 0:
        return selected, lock, ll_prev, PYTHON, selected, 0
    if may_spawn:                    # ReliabilityWindow.fit on the known entries
        total, known = 0.0, 0
        for age in range(length):
            slot = (first + age) % W
            if wknown[selected, slot]:
                total += wll[selected, slot]
                known += 1
        if known >= max(1, min_known) and total / known < log_threshold:
            return selected, lock, ll_prev, PYTHON, selected, 0
    if consts[9] != 0.0 and K > 1 and lock == 0:
        return selected, lock, ll_prev, HELD, selected, 0
    F, I, heap, ent, cnt, heads, stats = mods[selected]
    sa = s * stats.shape[2] + a
    if n_ents[selected] == cnt.shape[0] and _find(ent, heads, sa, x) < 0:
        return selected, lock, ll_prev, PYTHON, selected, 0     # no room for a new entry: Python grows the table
    n_ents[selected] = _count(ent, cnt, heads, stats, n_ents[selected], s, a, x, r, tau, 1.0)
    return selected, lock, ll_prev, TRAINED, selected, update(F, I, heap, ent, cnt, heads, stats, consts[3],
                                                               consts[4], sa, int(consts[5]))


@njit(cache=True)
def observe_one(mods, n_ents, wt, wll, wknown, wpos, allowed, s, a, r, s2, x, tau, done, selected, lock, learning,
                may_spawn, pending, consts):
    """``_step`` as one call from Python (the play loop's transition)."""
    return _step(mods, n_ents, wt, wll, wknown, wpos, allowed, s, a, r, s2, x, tau, done, selected, lock, learning,
                 may_spawn, pending, consts)


@njit(cache=True)
def exploration_rate(explore, n):
    """``explore`` = (epsilon, epsilon_min, halflife): epsilon_min + (epsilon - epsilon_min) * h / (h + n)
    for a module of experience n, or epsilon itself when epsilon_min is nan (a constant rate)."""
    e0, e_min, h = explore[0], explore[1], explore[2]
    if math.isnan(e_min):
        return e0
    return e_min + (e0 - e_min) * h / (h + n)


@njit(cache=True)
def act_one(F, s, A, e, st):
    """``ModularAgent.act`` of hard selection on the module's Q (``F``), drawing from the PCG64 state ``st``
    (``mas._rng``) as the Python act draws from the Generator: random() < e explores, integers(A); else the
    greedy action, ties broken by integers(ties)."""
    if e > 0 and _rng.random(st) < e:
        return _rng.integers(st, A)
    best, ties = greedy(F, s, A)
    if ties == 1:
        return best
    return nth_best(F, s, A, _rng.integers(st, ties))


@njit(cache=True)
def act_mixture(mods, allowed, wll, wpos, s, A, e, st, temperature):
    """``ModularAgent.act`` with ``act_on="mixture"``: explores as ``act_one``; else ``act_one``'s greedy
    choice on the Q rows of the modules ``allowed`` weighted by ``mas.selection.mixture_weights`` of their
    window scores, in the same order (the modules with weight 0 left out)."""
    if e > 0 and _rng.random(st) < e:
        return _rng.integers(st, A)
    W, length, n = wll.shape[1], wpos[1], allowed.shape[0]
    first = (wpos[0] - length) % W
    w = np.empty(n)
    best = -math.inf
    for j in range(n):
        w[j] = _window_sum(wll, allowed[j], first, length, W)
        if j == 0 or w[j] > best:
            best = w[j]
    z = 0.0
    for j in range(n):
        w[j] = math.exp((w[j] - best) / temperature)
        z += w[j]
    mixed = np.zeros(A)
    r = s * A
    for j in range(n):
        wj = w[j] / z
        if wj > 0:
            F = mods[allowed[j]][0]
            for b in range(A):
                mixed[b] += wj * F[r + b]
    return act_one(mixed, 0, A, 0.0, st)   # (explored above: no second draw)


@njit(cache=True)
def replay_seq(mods, n_ents, totals, backups, swept, wt, wll, wknown, wpos, allowed, T, ends, pos, clear, sweep,
               limit, selected, lock, learning, spawn_open, pending, consts, held):
    """Whole episodes as the play loop learns them: episode e is rows ``ends[e-1]..ends[e]-1`` of ``T``
    (s, a, r, s2, tau, done); each is ``ModularAgent.new_episode`` (``clear``: empty the window), the
    hard-selection step (``_step``) over its rows, then, with ``sweep`` and ``learning``, every module's
    between-episode sweep with budget ``limit`` (``Planner.sweep``; its backups added to ``swept``).
    Keeps each module's experience (``totals``) and per-transition sweep backups (``backups``) in place;
    ``spawn_open`` is the part of ``ModularAgent._may_spawn`` that cannot change within the call. Runs
    from ``pos`` = (episode, row, phase: 0 the episode's start, 1 its rows, 2 + k module k's sweep) until
    the end or a step that needs Python, where ``pos`` is left. Returns (DONE, ROW (row pos[1] was scored
    and the module selected; ``code`` PYTHON: Python learns it, TRAINED: ``result`` < 0 for
    ``Planner._finish``) or SWEEP (module k's sweep returned ``result`` < 0: ``Planner._finish``),
    selected, lock, log P of the last row scored, rows scored (a stopping row included), code, k, result).
    ``observe_many`` is one episode of it without the sweeps. Learning by episode (``consts[9]``), a row
    ``_step`` held gets ``held[row] = 1``, and with ``sweep`` and ``learning`` each episode stops after its
    rows (ENDED, ``pos`` at its sweeps) for Python's ``end_episode``."""
    terminal = mods[0][6].shape[1]
    K = len(mods)
    ll, scored = 0.0, 0
    e, i, phase = pos[0], pos[1], pos[2]
    while e < ends.shape[0]:
        if phase == 0:
            if clear:
                wpos[0], wpos[1] = 0, 0
            i = 0 if e == 0 else ends[e - 1]
            phase = 1
        if phase == 1:
            while i < ends[e]:
                done = T[i, 5] != 0.0
                s2 = int(T[i, 3])
                may_spawn = spawn_open and totals.min() >= consts[8]
                selected, lock, ll, code, k, result = _step(
                    mods, n_ents, wt, wll, wknown, wpos, allowed, int(T[i, 0]), int(T[i, 1]), T[i, 2], s2,
                    terminal if done else s2, T[i, 4], done, selected, lock, learning, may_spawn, pending, consts)
                scored += 1
                if code == TRAINED:
                    totals[k] += 1.0
                elif code == HELD:
                    held[i] = 1.0
                if code == PYTHON or (code == TRAINED and result < 0):
                    pos[0], pos[1], pos[2] = e, i, 1
                    return ROW, selected, lock, ll, scored, code, k, result
                if code == TRAINED:
                    backups[k] += result
                i += 1
            if sweep and learning and consts[9] != 0.0:
                pos[0], pos[1], pos[2] = e, i, 2
                return ENDED, selected, lock, ll, scored, NOT_TRAINED, selected, 0
            phase = 2 if sweep and learning else 2 + K
        while phase < 2 + K:
            k = phase - 2
            F, I, heap, ent, cnt, heads, stats = mods[k]
            S, A = stats.shape[1], stats.shape[2]
            I[3 * S + 3] = 0             # the running sweep's backup count (Planner.sweep)
            r = _drain(F, I, heap, ent, cnt, heads, S, A, consts[4], limit)
            if r < 0:
                pos[0], pos[1], pos[2] = e, i, phase
                return SWEEP, selected, lock, ll, scored, NOT_TRAINED, k, r
            swept[k] += r
            phase += 1
        e += 1
        phase = 0
    pos[0], pos[1], pos[2] = e, i, 0
    return DONE, selected, lock, ll, scored, NOT_TRAINED, selected, 0


@njit(cache=True)
def first_bad_row(T, n_states, n_actions):
    """The first row of T (s, a, r, s2, tau, done) that ``observe`` would refuse (an index out of range or
    not an integer, s2 of a non-terminal row included; tau not > 0), or -1."""
    for i in range(T.shape[0]):
        s, a, s2, tau = T[i, 0], T[i, 1], T[i, 3], T[i, 4]
        if not (0 <= s < n_states and s == math.floor(s) and 0 <= a < n_actions and a == math.floor(a)
                and tau > 0):
            return i
        if T[i, 5] == 0.0 and not (0 <= s2 < n_states and s2 == math.floor(s2)):
            return i
    return -1
