"""Circulation of the learned gate tables among team members after each episode (paper §4.1).

Every offence player hosts its own ``Gate`` copy. During an episode nothing is communicated: each
player learns only from the decisions it took as the passer, into its own copy. After the episode
every player sends its *delta*: its table minus the team table all copies started the episode from
(``base``), for Q and for the visit counts. The merged team table is

    Q_team      = Q_base      + sum_p (Q_p      - Q_base)
    visits_team = visits_base + sum_p (visits_p - visits_base)

and every teammate's copy is replaced by it, so whichever player becomes the passer next uses the
team's knowledge. A player that did not decide sends a zero delta. When only one player updated an
entry (the common case: a player rarely decides twice from the same gate state in one episode) the
merged entry is exactly its update; entries updated by several players get the sum of their
increments (each computed against the same start value), which is what the same updates applied in
turn to one table would give to first order in alpha. The sum is order-free, so the merge does not
depend on which player reports first.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from mas.gate import Gate


def merge_deltas(base: dict, snapshots: Sequence[dict]) -> dict:
    """The team table from the episode's start table ``base`` and each player's end-of-episode snapshot."""
    Q = np.array(base["Q"], dtype=float)
    visits = np.array(base["visits"], dtype=float)
    dQ = np.zeros_like(Q)
    dN = np.zeros_like(visits)
    for snap in snapshots:
        if snap["Q"].shape != Q.shape:
            raise ValueError(f"gate table shape {snap['Q'].shape} differs from the team's {Q.shape}")
        dQ += np.asarray(snap["Q"], dtype=float) - Q
        dN += np.asarray(snap["visits"], dtype=float) - visits
    merged = dict(base)
    merged["Q"] = Q + dQ
    merged["visits"] = visits + dN
    return merged


def circulate(gates: Sequence[Gate], base: dict, updated: Sequence[bool] | None = None) -> dict:
    """Merge the players' deltas against ``base`` and load the result into every gate; returns it.

    ``updated`` (one flag per gate; default all True) marks the gates that learned since ``base``: the
    others' deltas are exactly zero and are not summed (adding +0.0 changes no sum, so the result is
    the same to the bit), which spares most of the work when two of five players decided.
    """
    if updated is not None and len(updated) != len(gates):
        raise ValueError(f"updated has {len(updated)} flags for {len(gates)} gates")
    movers = [g for k, g in enumerate(gates) if updated is None or updated[k]]
    merged = merge_deltas(base, [{"Q": g.Q, "visits": g.visits} for g in movers])   # read only: no copies
    for g in gates:
        g.load(merged, share=True)   # one team table; a player copies it when it next learns
    return merged
