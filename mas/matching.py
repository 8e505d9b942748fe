"""Pairing the modules of two agents before their tables are merged.

Modules are assigned independently by each agent, so "LM0" of one teammate may be "LM1" of
another.  ``match_modules`` pairs them either by index (agents that descend from the same
circulated tables) or by cross-likelihood: how well our module i's model predicts the other's
module j's recorded transitions, mean log P_i(s'|s,a) over j's counts, maximised jointly by the
Hungarian algorithm.  The same "unexplained" test as module assignment applies: a matched pair
whose cross-likelihood is below ``log(threshold)`` becomes a new module when there is room.
Other modules left over (the other agent has more) are appended while there is room and merged
into their best-predicting module otherwise.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import linear_sum_assignment


def match_modules(models, other_models: list[dict], how: str, capacity: int,
                  threshold: float) -> list[tuple[int | None, int]]:
    """Pairs ``(own index or None = append as a new module, other index)`` for each other module.

    ``models`` are our ForwardModels, ``other_models`` the other agent's ForwardModel snapshots,
    ``capacity`` how many modules may still be added.  Other modules without data are left out.
    """
    if how not in ("index", "likelihood"):
        raise ValueError(f"match must be 'index' or 'likelihood', got {how!r}")
    n_own, n_other = len(models), len(other_models)
    M = np.array([[m.cross_log_likelihood(o) for o in other_models] for m in models]).reshape(n_own, n_other)
    has_data = [bool(np.isfinite(M[:, j]).any()) for j in range(n_other)]
    if how == "index":
        partner = {j: (j if j < n_own else None) for j in range(n_other) if has_data[j]}
    else:
        cols = [j for j in range(n_other) if has_data[j]]
        rows, picked = linear_sum_assignment(M[:, cols], maximize=True) if cols else ((), ())
        assigned = {cols[c]: int(i) for i, c in zip(rows, picked)}
        partner = {j: assigned.get(j) for j in cols}
        spare = capacity - sum(i is None for i in partner.values())
        log_thr = math.log(threshold)
        for j in sorted(assigned, key=lambda j: M[assigned[j], j]):   # worst match first
            if spare <= 0 or M[assigned[j], j] >= log_thr:
                break
            partner[j] = None              # no own module explains it: a new situation
            spare -= 1
    pairs = []
    for j in sorted(partner):
        i = partner[j]
        if i is None and capacity <= 0:
            i = int(np.argmax(M[:, j]))
        if i is None:
            capacity -= 1
        pairs.append((i, j))
    return pairs
