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

Hot-path tables are Python lists (a row ``max`` over 27 floats is ~3x faster than numpy's);
``export`` and the properties hand out numpy arrays.
"""
from __future__ import annotations

import heapq
import warnings

import numpy as np
from scipy import sparse

from mas._snapshot import expect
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
        S, A = model.n_states, model.n_actions
        self._Q = [[self.q_init] * A for _ in range(S)]
        self._V = [self.q_init] * S + [0.0]
        self._U = list(self._V)
        self._pw: list[dict[int, dict[int, float]]] = [{} for _ in range(S + 1)]
        # pw[x][p][b] = gamma ** tau(p,b) * P(x|p,b): how a change of U(x) moves Q(p,b)
        self._heap: list[tuple[float, int]] = []   # (-priority, state), lazily deduplicated
        self._queued = [0.0] * (S + 1)             # highest priority a state is queued at (0 = not)
        self._best = [0] * S                        # argmax_a Q(s, a), kept with V
        self.backups = 0                            # Q-entry backups done by sweeps (a statistic)
        if model.total > 0:
            self.value_iteration()

    # ------------------------------------------------------------------ queries
    @property
    def Q(self) -> np.ndarray:
        return np.array(self._Q)

    @property
    def V(self) -> np.ndarray:
        """V(s) = max_a Q(s,a) for s < S, and V(terminal) = 0."""
        return np.array(self._V)

    def q_values(self, s: int) -> list[float]:
        """The live row Q(s, .) (do not modify)."""
        return self._Q[s]

    def pending(self) -> int:
        """Number of queued (possibly stale) sweep entries."""
        return len(self._heap)

    def greedy(self, s: int, rng=None) -> int:
        return greedy_index(self._Q[s], rng)

    def epsilon_greedy(self, s: int, epsilon: float, rng) -> int:
        if epsilon > 0 and rng.random() < epsilon:
            return int(rng.integers(self.model.n_actions))
        return greedy_index(self._Q[s], rng)

    # ---------------------------------------------------- incremental planning
    def _recompute(self, sa: int) -> None:
        """Exact backup of one visited (s,a) from U, refreshing its propagation weights."""
        m = self.model
        s, a = divmod(sa, m.n_actions)
        n = float(m.n[s, a])
        coef = self.gamma ** (float(m.tau_sum[s, a]) / n) / n
        U, pw, terminal = self._U, self._pw, m.terminal
        acc = 0.0
        for x, c in m.successors(sa).items():
            acc += c * U[x]
            if x != terminal:
                into = pw[x].get(s)
                if into is None:
                    into = pw[x][s] = {}
                into[a] = coef * c
        self._Q[s][a] = float(m.r_sum[s, a]) / n + coef * acc

    def _refresh_state(self, s: int) -> None:
        """Recompute V(s) = max_a Q(s,a) and queue s if its unpropagated change exceeds theta."""
        row = self._Q[s]
        v = max(row)
        self._V[s] = v
        self._best[s] = row.index(v)
        prio = abs(v - self._U[s])
        if prio > self.theta and prio > self._queued[s]:
            self._queued[s] = prio
            heapq.heappush(self._heap, (-prio, s))

    def update(self, s: int, a: int, max_backups: int | None = None) -> int:
        """Re-plan after the model changed at (s,a); returns the number of sweep backups done."""
        self._recompute(int(s) * self.model.n_actions + int(a))
        self._refresh_state(int(s))
        return self.sweep(self.n_backups if max_backups is None else max_backups)

    def sweep(self, max_backups: int | None = None) -> int:
        """Propagate queued value changes until ``max_backups`` Q entries were updated (None: converge).

        Returns the number of Q-entry backups done.  V(p) = max Q(p, .) is kept incrementally with
        ``_best`` (the argmax): a full row max is needed only when the greedy action's value drops.
        """
        heap, V, U, Q, pw = self._heap, self._V, self._U, self._Q, self._pw
        best, queued, theta = self._best, self._queued, self.theta
        pop, push = heapq.heappop, heapq.heappush
        limit = len(V) * 1_000_000 if max_backups is None else max_backups
        done = 0
        while heap and done < limit:
            x = pop(heap)[1]
            queued[x] = 0.0
            delta = V[x] - U[x]
            if -theta <= delta <= theta:
                continue                      # stale entry: x was propagated since it was queued
            U[x] = V[x]
            done += 1
            for p, into in pw[x].items():     # predecessor state p, {action b: weight}
                row, vp, bp, dropped = Q[p], V[p], best[p], False
                for b, w in into.items():
                    q = row[b] + w * delta
                    row[b] = q
                    if q >= vp:
                        vp, bp, dropped = q, b, False
                    elif b == bp:
                        dropped = True        # the greedy action got worse: full row max below
                if dropped:
                    vp = max(row)
                    bp = row.index(vp)
                V[p], best[p] = vp, bp
                done += len(into)
                prio = abs(vp - U[p])
                if prio > theta and prio > queued[p]:
                    queued[p] = prio
                    push(heap, (-prio, p))
        if len(heap) > 4 * len(V):            # too many stale duplicates: rebuild
            self._rebuild_queue()
        self.backups += done
        return done

    def _rebuild_weights(self) -> None:
        """Propagation weights pw[x][p][b] = gamma ** tau(p,b) * P(x|p,b) from the whole model."""
        m = self.model
        S, A = m.n_states, m.n_actions
        n = m.n.ravel()
        safe_n = np.where(n > 0, n, 1.0)
        coef = np.where(n > 0, self.gamma ** (m.tau_sum.ravel() / safe_n) / safe_n, 0.0)
        sa, s2, c = m.triplets()
        self._pw = pw = [{} for _ in range(S + 1)]
        for k, x, w in zip(sa.tolist(), s2.tolist(), (coef[sa] * c).tolist()):
            if x != S:
                p, b = divmod(k, A)
                pw[x].setdefault(p, {})[b] = w

    def _rebuild_queue(self) -> None:
        """Re-derive the argmax table and the queue (one entry per state above theta) from Q, V, U."""
        Q = np.array(self._Q)
        self._best = Q.argmax(axis=1).tolist()
        prio = np.abs(np.array(self._V) - np.array(self._U))
        prio[prio <= self.theta] = 0.0
        self._queued = prio.tolist()
        idx = np.flatnonzero(prio)
        self._heap = [(-float(prio[i]), int(i)) for i in idx]
        heapq.heapify(self._heap)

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
        V = np.array(self._V)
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
        self._Q = Q.reshape(S, A).tolist()
        self._V, self._U = V.tolist(), U.tolist()
        self._rebuild_weights()
        self._rebuild_queue()
        return it

    # ------------------------------------------------------------- snapshots
    def export(self) -> dict:
        return {"kind": self.KIND, "n_states": self.model.n_states, "n_actions": self.model.n_actions,
                "gamma": self.gamma, "q_init": self.q_init, "n_backups": self.n_backups,
                "theta": self.theta, "Q": self.Q, "V": self.V, "U": np.array(self._U)}

    @classmethod
    def from_snapshot(cls, snapshot: dict, model: ForwardModel) -> "Planner":
        """Rebuild on ``model`` (the model the snapshot was planned on) without re-planning."""
        snap = expect(snapshot, cls.KIND, n_states=model.n_states, n_actions=model.n_actions)
        planner = cls.__new__(cls)
        planner.model = model
        planner.gamma, planner.q_init = float(snap["gamma"]), float(snap["q_init"])
        planner.n_backups, planner.theta = int(snap["n_backups"]), float(snap["theta"])
        planner._Q = np.asarray(snap["Q"], dtype=float).reshape(model.n_states, model.n_actions).tolist()
        planner._V = np.asarray(snap["V"], dtype=float).tolist()
        planner._U = np.asarray(snap["U"], dtype=float).tolist()
        if not len(planner._V) == len(planner._U) == model.n_states + 1:
            raise ValueError(f"{cls.KIND} snapshot V/U must have n_states + 1 entries")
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
            A = self.model.n_actions
            for sa in np.asarray(changed).tolist():
                self._recompute(sa)
            for s in {sa // A for sa in np.asarray(changed).tolist()}:
                self._refresh_state(s)
            return self.sweep()
        V = (np.array(self._V) + np.asarray(snap["V"], dtype=float)) / 2.0
        self._V = V.tolist()
        return self.value_iteration()
