"""Dynamic programming on a ``ForwardModel``: Q(s,a) and V(s) by value iteration and prioritized sweeping.

This is the "action planner" of a learning module (paper §2.2): it computes action values from the
*estimated* model rather than from sampled returns.

Backup (semi-Markov):  Q(s,a) = R(s,a) + gamma ** tau(s,a) * sum_s' P(s'|s,a) V(s')
with R the mean reward, tau the model's mean duration and P the maximum-likelihood (counts-only)
transition estimate.  gamma ** mean(tau) stands in for E[gamma ** tau] (exact when the duration
of (s,a) is fixed; Jensen-low otherwise).  The Dirichlet prior of the model is *not* planned with:
its uniform mass would couple every state to every other one and destroy the locality that makes
prioritized sweeping cheap.  Unvisited (s,a) keep ``Q = q_init`` (raise it for optimism).  The
terminal state (index S) has value 0.

Prioritized sweeping (Moore & Atkeson 1993) in the "small backup" form (van Seijen & Sutton 2013):
U(x) is the value of x last propagated to its predecessors and the invariant

    Q(p,b) = R(p,b) + gamma ** tau(p,b) * sum_x P(x|p,b) U(x)

holds exactly at all times.  A state's priority is |V(x) - U(x)|; popping x adds
``gamma ** tau * P(x|p,b) * (V(x) - U(x))`` to each predecessor's Q, so a backup costs
O(#predecessors) instead of O(#actions x #successors).  With an empty queue, V is the fixed point.
``update`` recomputes the changed (s,a) and then sweeps with a budget of ``n_backups`` Q-entry
updates ("small backups"): a popped state always updates all its predecessors (the invariant
needs it), so a call may exceed the budget by one state's predecessor count; the budget bounds the
time per call whatever the density of the transition graph.  ``sweep()`` without a budget drains
the queue (e.g. between episodes).

The incremental backup and the sweep are compiled (``mas._sweep``, one call per ``update``); the
tables are numpy arrays in the flat layout those kernels share with the model's entry table.  The
results are bit-for-bit those of the pure-Python reference in ``tests/test_mas_planner.py`` (same
operations in the same order; the queue pops in heapq's ``(-priority, state)`` order).  ``export`` and
the properties hand out copies.
"""
from __future__ import annotations

import warnings

import numpy as np
from scipy import sparse

from mas import _sweep
from mas._pickling import empty, pack, unpack
from mas._snapshot import check_index, expect
from mas.forward_model import ForwardModel


def greedy_index(row, rng=None) -> int:
    """Index of the largest entry of ``row``; exact ties broken uniformly by ``rng`` (first if None).

    Exact equality is what matters in practice (untried actions all hold ``q_init``), and it keeps
    the common no-tie case to two C-level scans of the row.
    """
    m = max(row)
    if rng is None or row.count(m) == 1:
        return row.index(m)
    ties = [i for i, q in enumerate(row) if q == m]
    return ties[int(rng.integers(len(ties)))]


class Planner:
    """Q/V tables planned on one forward model (kept by reference)."""

    KIND = "Planner"

    def __init__(self, model: ForwardModel, gamma: float = 0.9, q_init: float = 0.0,
                 n_backups: int = 30, theta: float = 1e-5):
        if not 0.0 <= gamma < 1.0:
            raise ValueError(f"gamma must be in [0, 1), got {gamma}")
        if n_backups < 0 or not theta > 0:
            raise ValueError(f"need n_backups >= 0 and theta > 0, got {n_backups}, {theta}")
        self.model = model
        self.gamma, self.q_init = float(gamma), float(q_init)
        self.n_backups, self.theta = int(n_backups), float(theta)
        self._allocate()
        self._Q[...] = self.q_init
        self._V[:-1] = self.q_init
        self._U[:-1] = self.q_init
        self.backups = 0                            # Q-entry backups done by sweeps (a statistic)
        if model.total > 0:
            self.value_iteration()

    def _allocate(self) -> None:
        """Zeroed tables (layout: ``mas._sweep``) and their views; an empty queue."""
        S, A = self.model.n_states, self.model.n_actions
        SA = S * A
        self._F = np.zeros(2 * SA + 3 * (S + 1))
        self._I = np.zeros(3 * S + 4, dtype=np.int64)
        self._heap = np.zeros((8 * (S + 1), 2))   # (priority, state); a state may be queued stale
        self._views()

    def _views(self) -> None:
        S, A = self.model.n_states, self.model.n_actions
        SA = S * A
        F, I = self._F, self._I
        self._Q = F[:SA].reshape(S, A)
        self._coef = F[SA:2 * SA]                   # gamma ** tau(s,a) / n(s,a): weight of one count
        self._V, self._U = F[2 * SA:2 * SA + S + 1], F[2 * SA + S + 1:2 * SA + 2 * S + 2]
        self._queued = F[2 * SA + 2 * S + 2:]       # highest priority a state is queued at (0 = not)
        self._best = I[:S]                          # argmax_a Q(s, a), kept with V
        self._ctl = I[3 * S + 2:]                   # heap size, backups of the running sweep

    def __getstate__(self) -> dict:
        keep = ("_Q", "_coef", "_V", "_U", "_queued", "_best", "_ctl")   # views: a pickle would copy them apart
        state = {k: v for k, v in self.__dict__.items() if k not in keep}
        # compact (mas._pickling): F is mostly unvisited (s,a); heap rows past its size are never read
        state["_F"], state["_heap"] = pack(self._F, 0.0), (self._heap[:int(self._ctl[0])], len(self._heap))
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        rows, capacity = self._heap
        self._F, self._heap = unpack(self._F), empty((capacity, 2))
        self._heap[:len(rows)] = rows
        self._heap[len(rows):] = 0.0
        self._views()

    def buffers(self) -> tuple[np.ndarray, ...]:
        """The large arrays it owns (its model's are the model's), for ``mas._pickling.reusing``."""
        return self._F, self._heap

    # ------------------------------------------------------------------ queries
    @property
    def Q(self) -> np.ndarray:
        return self._Q.copy()

    @property
    def V(self) -> np.ndarray:
        """V(s) = max_a Q(s,a) for s < S, and V(terminal) = 0."""
        return self._V.copy()

    def q_values(self, s: int) -> list[float]:
        """The row Q(s, .) as a new list."""
        return self._Q[s].tolist()

    def pending(self) -> int:
        """Number of queued (possibly stale) sweep entries."""
        return int(self._ctl[0])

    def greedy(self, s: int, rng=None) -> int:
        """``greedy_index`` of the row Q(s, .) (same result and the same draw from ``rng``), compiled."""
        A = self.model.n_actions
        best, ties = _sweep.greedy(self._F, check_index(s, self.model.n_states, "s"), A)
        if rng is None or ties == 1:
            return best
        return _sweep.nth_best(self._F, s, A, int(rng.integers(ties)))

    def epsilon_greedy(self, s: int, epsilon: float, rng) -> int:
        if epsilon > 0 and rng.random() < epsilon:
            return int(rng.integers(self.model.n_actions))
        return self.greedy(s, rng)

    # ---------------------------------------------------- incremental planning
    def update(self, s: int, a: int, max_backups: int | None = None) -> int:
        """Re-plan after the model changed at (s,a); returns the number of sweep backups done."""
        return self.update_index(int(s) * self.model.n_actions + int(a), max_backups)

    def update_index(self, sa: int, max_backups: int | None = None) -> int:
        """``update`` by the flat index ``sa = s * A + a``: recompute the visited (s,a) exactly from U,
        refresh V(s), then sweep with the budget (``n_backups`` unless ``max_backups``)."""
        m = self.model
        limit = self.n_backups if max_backups is None else int(max_backups)
        return self._finish(_sweep.update(self._F, self._I, self._heap, m._ent, m._cnt, m._heads,
                                          m._stats, self.gamma, self.theta, sa, limit), limit)

    def learn(self, s: int, a: int, x: int, r: float, tau: float, weight: float) -> int:
        """``model.update`` then ``update_index`` in one compiled call (a learning module's per-transition
        step), for arguments validated by ``model.checked``; returns the sweep backups done."""
        m = self.model
        m._reserve()
        m._n_ent, result = _sweep.learn(self._F, self._I, self._heap, m._ent, m._cnt, m._heads, m._stats,
                                        self.gamma, self.theta, self.n_backups, m._n_ent, s, a, x, r, tau, weight)
        m.total += weight
        return self._finish(result, self.n_backups)

    def learn_rows(self, T: np.ndarray) -> int:
        """``learn`` (weight 1) of each checked row (s, a, r, x, tau) of ``T`` in order, in compiled calls
        (the same result); returns the sweep backups done."""
        m = self.model
        m._reserve(len(T))
        i = backups = 0
        while i < len(T):
            m._n_ent, i, done, result = _sweep.learn_rows(self._F, self._I, self._heap, m._ent, m._cnt, m._heads,
                                                          m._stats, self.gamma, self.theta, self.n_backups,
                                                          m._n_ent, T, i)
            self.backups += done
            backups += done
            if result < 0:
                backups += self._finish(result, self.n_backups)
        for _ in range(len(T)):
            m.total += 1.0                # (one addition per row, as learn's: the total may be fractional)
        return backups

    def sweep(self, max_backups: int | None = None) -> int:
        """Propagate queued value changes until ``max_backups`` Q entries were updated (None: converge).

        Returns the number of Q-entry backups done.  V(p) = max Q(p, .) is kept incrementally with
        the argmax table: a full row max is needed only when the greedy action's value drops.
        """
        limit = len(self._V) * 1_000_000 if max_backups is None else int(max_backups)
        self._ctl[1] = 0
        return self._finish(self._drain(limit), limit)

    def _drain(self, limit: int) -> int:
        m = self.model
        return _sweep.sweep(self._F, self._I, self._heap, m._ent, m._cnt, m._heads, m._stats,
                            self.theta, limit)

    def _finish(self, r: int, limit: int) -> int:
        """Finish a kernel call: grow the heap and continue while it asks to, rebuild a queue that
        holds too many stale duplicates; returns the backups done."""
        while r == -1:
            self._reserve(len(self._heap))
            r = self._drain(limit)
        if r < 0:
            r = -2 - r
            self._rebuild_queue()
        self.backups += r
        return r

    def _reserve(self, extra: int) -> None:
        """Room for ``extra`` more heap entries beyond one state's pushes."""
        size, need = int(self._ctl[0]), int(self._ctl[0]) + extra + len(self._V) + 1
        if need > len(self._heap):
            heap = np.zeros((max(need, 2 * len(self._heap)), 2))
            heap[:size] = self._heap[:size]
            self._heap = heap

    def _rebuild_weights(self) -> None:
        """Count weights gamma ** tau(s,a) / n(s,a) of the whole model (0 where unvisited)."""
        m = self.model
        n = m.n.ravel()
        safe_n = np.where(n > 0, n, 1.0)
        self._coef[:] = np.where(n > 0, self.gamma ** (m.tau_sum.ravel() / safe_n) / safe_n, 0.0)

    def _rebuild_queue(self) -> None:
        """Re-derive the argmax table and the queue (one entry per state above theta) from Q, V, U."""
        self._best[:] = self._Q.argmax(axis=1)
        prio = np.abs(self._V - self._U)
        prio[prio <= self.theta] = 0.0
        self._queued[:] = prio
        idx = np.flatnonzero(prio)
        idx = idx[np.lexsort((idx, -prio[idx]))]   # sorted by (-priority, state): a valid heap
        self._ctl[0] = 0
        self._reserve(len(idx))
        self._heap[:len(idx), 0] = prio[idx]
        self._heap[:len(idx), 1] = idx
        self._ctl[0] = len(idx)

    # --------------------------------------------------------- full planning
    def value_iteration(self, tol: float | None = None, max_iter: int = 100_000) -> int:
        """Synchronous value iteration on the whole model (vectorised); returns the iteration count.

        Leaves the sweep invariant intact (U = the V that the final Q was computed from), so
        prioritized sweeping can continue from the result.
        """
        tol = self.theta * 1e-3 if tol is None else float(tol)
        m = self.model
        S, A = m.n_states, m.n_actions
        n = m.n.ravel()
        visited = n > 0
        safe_n = np.where(visited, n, 1.0)
        sa, s2, c = m.triplets()
        P = sparse.csr_matrix((c / safe_n[sa], (sa, s2)), shape=(S * A, S + 1))
        R = np.where(visited, m.r_sum.ravel() / safe_n, self.q_init)
        disc = np.where(visited, self.gamma ** (m.tau_sum.ravel() / safe_n), 0.0)
        V = self._V.copy()
        for it in range(1, max_iter + 1):
            Q = R + disc * (P @ V)
            Q[~visited] = self.q_init
            V_new = np.append(Q.reshape(S, A).max(axis=1), 0.0)
            diff = float(np.max(np.abs(V_new - V)))
            U, V = V, V_new
            if diff < tol:
                break
        else:
            warnings.warn(f"value iteration did not converge in {max_iter} iterations (diff {diff:g})")
        self._Q[...] = Q.reshape(S, A)
        self._V[:], self._U[:] = V, U
        self._rebuild_weights()
        self._rebuild_queue()
        return it

    # ------------------------------------------------------------- snapshots
    def export(self) -> dict:
        """Q, V, U, and the sweep state as it is (count weights, argmax table, queue, backups), so that
        ``from_snapshot`` continues exactly as this planner would: a checkpoint does not perturb a run."""
        return {"kind": self.KIND, "n_states": self.model.n_states, "n_actions": self.model.n_actions,
                "gamma": self.gamma, "q_init": self.q_init, "n_backups": self.n_backups,
                "theta": self.theta, "Q": self.Q, "V": self.V, "U": np.array(self._U),
                "coef": np.array(self._coef), "best": np.array(self._best), "queued": np.array(self._queued),
                "queue": self._heap[:self.pending()].copy(), "backups": int(self.backups)}

    @classmethod
    def from_snapshot(cls, snapshot: dict, model: ForwardModel) -> "Planner":
        """Rebuild on ``model`` (the model the snapshot was planned on) without re-planning."""
        snap = expect(snapshot, cls.KIND, n_states=model.n_states, n_actions=model.n_actions)
        planner = cls.__new__(cls)
        planner.model = model
        planner.gamma, planner.q_init = float(snap["gamma"]), float(snap["q_init"])
        planner.n_backups, planner.theta = int(snap["n_backups"]), float(snap["theta"])
        V, U = np.asarray(snap["V"], dtype=float), np.asarray(snap["U"], dtype=float)
        if not len(V) == len(U) == model.n_states + 1:
            raise ValueError(f"{cls.KIND} snapshot V/U must have n_states + 1 entries")
        planner._allocate()
        planner._Q[...] = np.asarray(snap["Q"], dtype=float).reshape(model.n_states, model.n_actions)
        planner._V[:], planner._U[:] = V, U
        if "queue" in snap:             # the sweep state as exported
            S, SA = model.n_states, model.n_states * model.n_actions
            coef, best = np.asarray(snap["coef"], dtype=float), np.asarray(snap["best"], dtype=np.int64)
            queued, queue = np.asarray(snap["queued"], dtype=float), np.asarray(snap["queue"], dtype=float)
            if coef.shape != (SA,) or best.shape != (S,) or queued.shape != (S + 1,) or queue.shape[1:] != (2,):
                raise ValueError(f"{cls.KIND} snapshot: coef, best, queued or queue has the wrong shape")
            states = queue[:, 1]                # queued states: 0..S (S, the terminal)
            if np.any((states < 0) | (states > S)) or np.any((best < 0) | (best >= model.n_actions)):
                raise ValueError(f"{cls.KIND} snapshot: queue or best indices out of range")
            planner._coef[:], planner._best[:], planner._queued[:] = coef, best, queued
            planner._reserve(len(queue))
            planner._heap[:len(queue)] = queue
            planner._ctl[0] = len(queue)
            planner.backups = int(snap["backups"])
        else:                           # snapshots from before the sweep state was kept: re-derived
            planner.backups = 0
            planner._rebuild_weights()
            planner._rebuild_queue()
        return planner

    def merge(self, other_snapshot: dict, changed=None) -> int:
        """Re-plan after this planner's model has been merged with the other's.

        Q is a function of the model, so nothing of the other's table needs combining.  When the
        merge changed few (s,a) (``changed``, from ``ForwardModel.merge``: at most 10 % of the visited
        ones, e.g. one episode's delta) those are recomputed and the queue is swept to convergence;
        otherwise value iteration solves the merged model from the average of both V tables.
        Either way the result is the merged model's fixed point (to ``theta``).  Returns the number
        of sweep backups or VI iterations.
        """
        snap = expect(other_snapshot, self.KIND, n_states=self.model.n_states,
                      n_actions=self.model.n_actions)
        if changed is not None and len(changed) <= 0.1 * np.count_nonzero(self.model.n):
            m = self.model
            self._reserve(len(self._V))
            _sweep.recompute(self._F, self._I, self._heap, m._ent, m._cnt, m._heads, m._stats,
                             self.gamma, self.theta, np.array(changed, dtype=np.int64).ravel())
            return self.sweep()
        self._V[:] = (self._V + np.asarray(snap["V"], dtype=float)) / 2.0
        return self.value_iteration()
