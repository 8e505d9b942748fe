"""The hard-selection ``ModularAgent.observe`` step compiled (numba): score the transition under every
module, push it into the reliability window, select the module, train the selected one.

It is the Python step of ``mas.modular_agent`` and ``mas.selection`` (same arithmetic in the same
order: the sums run oldest to newest, the selection keeps the current module on ties), written for
one compiled call per transition, since the gate steps on every transition of every episode. The rare
cases go back to Python (``PYTHON``): module assignment (an unexplained transition, or held
transitions waiting), a new model entry with no room left in the entry table. The Python step stays
the reference and the general path (soft selection); tests check that both agree bit for bit.

Arguments: ``mods`` is a tuple with one tuple per module, ``LearningModule.arrays()``: its planner's
and model's arrays (the layout of ``mas._sweep``) and its entry count; the window is
``mas.selection.ReliabilityWindow``'s ring buffers.
"""
from __future__ import annotations

import math

from numba import njit

from mas._sweep import _count, _find, update

TRAINED, NOT_TRAINED, PYTHON = 0, 1, 2


@njit(cache=True)
def observe_hard(mods, wt, wll, wknown, wpos, allowed, s, a, r, s2, x, tau, done, selected, lock, learning,
                 may_spawn, pending, min_visits, log_threshold, min_known, gamma, theta, limit, prior_each, prior):
    """Returns (selected, lock, log P of the transition under the module selected before it, code,
    the trained module's entry count, its planner ``update`` result).

    ``x`` is the model's outcome index (the terminal for a done transition), ``s2`` the transition's own
    (stored in the window). ``allowed``: the modules the gate may choose, ascending."""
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
    # select
    if lock > 0:
        lock -= 1
    elif K > 1:
        best = -math.inf
        cur_ok = False
        cur_score = 0.0
        for j in range(allowed.shape[0]):
            k = allowed[j]
            sc = 0.0
            for age in range(length):
                sc += wll[k, (first + age) % W]
            if j == 0 or sc > best:
                best = sc
            if k == selected:
                cur_ok, cur_score = True, sc
        if not (cur_ok and cur_score >= best):
            for j in range(allowed.shape[0]):
                k = allowed[j]
                sc = 0.0
                for age in range(length):
                    sc += wll[k, (first + age) % W]
                if sc >= best:
                    selected = k
                    break
    if not learning:
        return selected, lock, ll_prev, NOT_TRAINED, 0, 0
    if pending > 0:
        return selected, lock, ll_prev, PYTHON, 0, 0
    if may_spawn:
        total, known = 0.0, 0
        for age in range(length):
            slot = (first + age) % W
            if wknown[selected, slot]:
                total += wll[selected, slot]
                known += 1
        if known >= max(1, min_known) and total / known < log_threshold:
            return selected, lock, ll_prev, PYTHON, 0, 0
    F, I, heap, ent, cnt, heads, stats, n_ent = mods[selected]
    if n_ent == cnt.shape[0] and _find(ent, heads, s * stats.shape[2] + a, x) < 0:
        return selected, lock, ll_prev, PYTHON, 0, 0      # a new entry and no room: Python grows the table
    n_ent = _count(ent, cnt, heads, stats, n_ent, s, a, x, r, tau, 1.0)
    return selected, lock, ll_prev, TRAINED, n_ent, update(F, I, heap, ent, cnt, heads, stats, gamma, theta,
                                                           s * stats.shape[2] + a, limit)
