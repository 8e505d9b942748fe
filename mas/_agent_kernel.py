"""The hard-selection ``ModularAgent.observe`` step compiled (numba): score the transition under every
module, push it into the reliability window, select the module, train the selected one.

It is the Python step of ``mas.modular_agent`` and ``mas.selection`` (same arithmetic in the same
order: the sums run oldest to newest, the selection keeps the current module on ties), written for
one compiled call per transition (``observe_one``, the play loop) or per sequence (``observe_seq``,
a learner replaying a whole episode), since the gate steps on every transition of every episode. The
rare cases go back to Python (``PYTHON``): module assignment (an unexplained transition, or held
transitions waiting), a new model entry with no room left in the entry table; so does a sweep that
needs a bigger heap or a rebuilt queue (``update`` < 0: ``Planner._finish``). The Python step stays
the reference and the general path (soft selection); tests check that both agree bit for bit.

Arguments: ``mods`` is a tuple with one tuple per module, ``LearningModule.arrays()`` (the layout of
``mas._sweep``); ``n_ents`` their entry counts (updated in place); the window is
``mas.selection.ReliabilityWindow``'s ring buffers; ``consts`` = (min_visits, log(spawn_threshold),
min_known, gamma, theta, n_backups, prior / (S + 1), prior, min_experience).
"""
from __future__ import annotations

import math

from numba import njit

from mas._sweep import _count, _find, update

TRAINED, NOT_TRAINED, PYTHON = 0, 1, 2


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
def observe_seq(mods, n_ents, totals, backups, wt, wll, wknown, wpos, allowed, T, start, selected, lock, learning,
                spawn_open, pending, consts):
    """``_step`` over rows start.. of ``T`` (s, a, r, s2, tau, done), until one needs Python.

    Keeps each module's experience (``totals``) and sweep backups in place; ``spawn_open`` is the part of
    ``ModularAgent._may_spawn`` that cannot change within the sequence. Returns (the index of the row
    that stopped, or len(T), selected, lock, log P of the last row, its code, module, update result)."""
    terminal = mods[0][6].shape[1]
    ll, code, k, result = 0.0, NOT_TRAINED, selected, 0
    for i in range(start, T.shape[0]):
        done = T[i, 5] != 0.0
        s2 = int(T[i, 3])
        may_spawn = spawn_open and totals.min() >= consts[8]
        selected, lock, ll, code, k, result = _step(
            mods, n_ents, wt, wll, wknown, wpos, allowed, int(T[i, 0]), int(T[i, 1]), T[i, 2], s2,
            terminal if done else s2, T[i, 4], done, selected, lock, learning, may_spawn, pending, consts)
        if code == PYTHON:
            return i, selected, lock, ll, code, k, result
        if code == TRAINED:
            totals[k] += 1.0
            if result < 0:
                return i, selected, lock, ll, code, k, result
            backups[k] += result
    return T.shape[0], selected, lock, ll, code, k, result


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
