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
turn to one table would give to first order in the step size. The sum is order-free, so the merge does not
depend on which player reports first.
"""
from __future__ import annotations

from typing import Mapping, Sequence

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


def circulate_episode(gates: Mapping[str, Gate], base: dict, decisions: Sequence[tuple]) -> dict:
    """One episode of learning and circulation: what ``Gate.update`` of every decision into its
    player's copy (all copies holding ``base``), then ``circulate`` of the players that decided, gives,
    bit for bit, computed on the touched (s, a) entries only.

    ``decisions``: ``(player, s, a, r, tau, done)`` in the order taken; s' of one is the next one's s
    (none after the last: an episode end). Each player's copy is ``base`` plus its own updates (an
    overlay of the entries it touched): a backup reads the player's own earlier updates, never a
    teammate's. The merge sums, per touched entry, the players' deltas in ``gates`` order (a player
    that did not touch an entry has an exactly zero delta there, and +0.0 changes no sum), so the
    result equals the dense ``merge_deltas``. The merged table is loaded into every gate (shared) and
    returned. The cost is a few microseconds per decision instead of whole-table arithmetic per player:
    the distributed master does this once per trial, serially (``benchmarks/scaling.py``).
    """
    Qb, Nb = base["Q"], base["visits"]
    own: dict[str, dict[tuple[int, int], list[float]]] = {}     # player -> (s, a) -> [Q, visits]
    for k, (player, s, a, r, tau, done) in enumerate(decisions):
        gate = gates[player]
        s2 = decisions[k + 1][1] if k + 1 < len(decisions) else None
        mine = own.setdefault(player, {})
        next_max = None
        if not (done or s2 is None):
            row = Qb[s2].tolist()
            for (ss, aa), entry in mine.items():
                if ss == s2:
                    row[aa] = entry[0]
            next_max = max(row)
        entry = mine.get((s, a))
        if entry is None:
            entry = mine[(s, a)] = [float(Qb[s, a]), float(Nb[s, a])]
        td = gate.target(r, tau, next_max) - entry[0]
        entry[0] += gate.step_size(entry[1]) * td
        entry[1] += 1.0
    Q, visits = np.array(Qb, dtype=float), np.array(Nb, dtype=float)
    deciders = [own[player] for player in gates if player in own]      # in gates order: the sum's order
    for e in sorted({e for mine in deciders for e in mine}):
        q0, n0 = float(Qb[e]), float(Nb[e])
        dq = dn = 0.0
        for mine in deciders:
            entry = mine.get(e)
            if entry is not None:
                dq += entry[0] - q0
                dn += entry[1] - n0
        Q[e], visits[e] = q0 + dq, n0 + dn
    merged = dict(base)
    merged["Q"], merged["visits"] = Q, visits
    for g in gates.values():
        g.hold(Q, visits)
    return merged
