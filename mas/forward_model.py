"""Tabular forward model: counts-based estimate of P(s'|s,a), R(s,a) and the mean duration tau(s,a).

This is the "learning component that models the world" of a learning module (paper §2.2).

Storage.  n(s,a), the reward sum and the duration sum are dense ``[S, A]`` float arrays (a few
thousand states x 27 actions is ~1 MB each; views of one ``[3, S, A]`` array that the compiled
planner reads).  Next-state counts are *sparse*: a dense ``[S, A, S]`` table would be ~3 GB at 5000
states x 27 actions, while each (s,a) of a discretised game reaches only a handful of successors.
They are an *entry table*, one entry per distinct (sa, s') ever counted (``sa = s * A + a``), in
arrays that grow by doubling: the count, and two linked lists through the entries, per sa (its
successors, in first-count order) and per s' (its predecessors, for prioritized sweeping).  An entry
is found by walking its sa's successor list (a handful of entries in these games), so everything lives
in arrays the compiled kernels share: ``update``, ``prob`` and ``merge`` are compiled calls.  Counts are
floats so that soft (responsibility-weighted) updates and merges add exactly.  See ``mas._sweep`` for
the layout.

Terminal transitions.  ``done=True`` sends the transition to one extra absorbing state with index
``terminal == n_states`` (its value is 0 in the planner); the s' given with a terminal transition
is ignored.  P(terminal|s,a) is therefore the estimated episode-end probability.

Prior.  ``prob`` is the posterior mean under a symmetric Dirichlet prior with total pseudo-count
``prior`` spread uniformly over the S + 1 outcomes:

    P(s'|s,a) = (c(s,a,s') + prior / (S + 1)) / (n(s,a) + prior)

so an unvisited (s,a) predicts uniformly.  Uniform rather than self-loop: module selection compares
likelihoods, and a self-loop prior would hand a high likelihood to the "nothing changed" transitions
that dominate 33 ms steps, letting an untrained module win the gate.  A uniform prior penalises
every ignorant module equally (log 1/(S+1)), so the gate is decided by evidence, and a module that
has seen (s,a) often but never s' is (correctly) penalised more than an ignorant one.
The planner uses the counts only (maximum likelihood) - see ``mas.planner``.

Prediction error of one transition is ``1 - P(s'|s,a)`` (in [0, 1], readable in logs); the
selection signal is the log-likelihood.
"""
from __future__ import annotations

import math
from typing import Iterable, NamedTuple

import numpy as np

from mas import _sweep
from mas._pickling import pack, unpack
from mas._snapshot import check_index, expect


class Transition(NamedTuple):
    """One experienced transition; ``tau`` is its duration (frames or seconds, > 0)."""

    s: int
    a: int
    r: float = 0.0
    s2: int = 0
    tau: float = 1.0
    done: bool = False


class ForwardModel:
    """Counts-based tabular model of one situation (one regime of the other agents' behaviour)."""

    KIND = "ForwardModel"

    def __init__(self, n_states: int, n_actions: int, prior: float = 1.0):
        if n_states < 1 or n_actions < 1:
            raise ValueError(f"need n_states >= 1 and n_actions >= 1, got {n_states}, {n_actions}")
        if not prior > 0:
            raise ValueError(f"prior must be > 0 (a zero prior gives log-likelihood -inf), got {prior}")
        self.n_states = int(n_states)
        self.n_actions = int(n_actions)
        self.terminal = self.n_states
        self.prior = float(prior)
        self._prior_each = self.prior / (self.n_states + 1)
        self._stats = np.zeros((3, self.n_states, self.n_actions))   # n, r_sum, tau_sum
        SA = self.n_states * self.n_actions
        self._heads = np.full(2 * SA + self.n_states + 1, -1, dtype=np.int64)
        self._ent = np.zeros((16, 4), dtype=np.int64)               # (sa, s', next of sa, next of s')
        self._cnt = np.zeros(16)
        self._n_ent = 0
        self.total = 0.0
        self._views()

    def _views(self) -> None:
        self.n, self.r_sum, self.tau_sum = self._stats

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        for name in ("n", "r_sum", "tau_sum"):   # views of _stats: a pickle would copy them apart
            del state[name]
        # compact (mas._pickling): the tables are mostly unvisited, the entry table has spare capacity
        state["_stats"], state["_heads"] = pack(self._stats, 0.0), pack(self._heads, -1)
        state["_ent"], state["_cnt"] = self._ent[:self._n_ent], self._cnt[:self._n_ent]
        return state

    def __setstate__(self, state: dict) -> None:
        state.pop("_index", None)   # the (sa, s') -> entry dict of pickles before the entries were walked
        self.__dict__.update(state)
        self._stats, self._heads = unpack(self._stats), unpack(self._heads)
        self._views()

    def buffers(self) -> tuple[np.ndarray, ...]:
        """The large arrays it owns, for ``mas._pickling.reusing``."""
        return self._stats, self._heads

    # ------------------------------------------------------------------ learning
    def update(self, s, a, r, s2, tau=1.0, done=False, weight=1.0) -> int:
        """Add one (weighted) transition; returns its flat index ``sa`` for the planner."""
        s, a, x, r, tau, weight = self.checked(s, a, r, s2, tau, done, weight)
        self._reserve()
        self._n_ent = _sweep.count(self._ent, self._cnt, self._heads, self._stats, self._n_ent, s, a, x, r, tau,
                                   weight)
        self.total += weight
        return s * self.n_actions + a

    def checked(self, s, a, r, s2, tau, done, weight) -> tuple[int, int, int, float, float, float]:
        """``update``'s arguments validated, with the terminal as ``s2`` of a done transition
        (the compiled kernels do not bounds-check)."""
        s = check_index(s, self.n_states, "s")
        a = check_index(a, self.n_actions, "a")
        x = self.terminal if done else check_index(s2, self.n_states, "s2")
        tau, weight = float(tau), float(weight)
        if not tau > 0 or not weight > 0:
            raise ValueError(f"tau and weight must be > 0, got tau={tau}, weight={weight}")
        return s, a, x, float(r), tau, weight

    def _reserve(self, k: int = 1) -> None:
        """Room for k more entries (growing the entry table by doubling)."""
        e = self._n_ent
        if e + k > len(self._cnt):
            cap = max(2 * len(self._cnt), e + k)
            ent, cnt = np.zeros((cap, 4), dtype=np.int64), np.zeros(cap)
            ent[:e], cnt[:e] = self._ent[:e], self._cnt[:e]
            self._ent, self._cnt = ent, cnt

    # ---------------------------------------------------------------- prediction
    def visits(self, s: int, a: int) -> float:
        return float(self.n[s, a])

    def prob(self, s: int, a: int, s2: int, done: bool = False) -> float:
        """Posterior-mean P(s'|s,a); ``done=True`` (or ``s2 == terminal``) asks for the terminal."""
        return self.prob_visits(check_index(s, self.n_states, "s"), check_index(a, self.n_actions, "a"),
                                self.terminal if done else int(s2))[0]   # (an s' out of range was never counted)

    def prob_visits(self, s: int, a: int, x: int) -> tuple[float, float]:
        """(P(x|s,a), n(s,a)) for checked indices s, a (x = terminal for a done transition) in one compiled
        call: the gate scores every module on every transition."""
        return _sweep.prob(self._ent, self._cnt, self._heads, self._stats, self._prior_each, self.prior, s, a, x)

    def log_prob(self, s: int, a: int, s2: int, done: bool = False) -> float:
        return math.log(self.prob(s, a, s2, done))

    def prediction_error(self, s: int, a: int, s2: int, done: bool = False) -> float:
        """``1 - P(s'|s,a)``: 0 for a certain prediction, near 1 for a surprising one."""
        return 1.0 - self.prob(s, a, s2, done)

    def log_likelihood(self, transitions: Iterable) -> float:
        """Sum of log P(s'|s,a) over (s, a, r, s2, tau, done) tuples or ``Transition``s."""
        return sum(self.log_prob(t[0], t[1], t[3], t[5]) for t in transitions)

    def log_likelihood_rows(self, T: np.ndarray) -> float:
        """``log_likelihood`` of checked rows (s, a, r, x, tau), x the outcome index (the terminal for a done
        transition), in one compiled call."""
        return _sweep.log_likelihood_rows(self._ent, self._cnt, self._heads, self._stats, self._prior_each,
                                          self.prior, T)

    def distribution(self, s: int, a: int) -> np.ndarray:
        """Dense posterior-mean vector over the S + 1 outcomes (index S = terminal)."""
        p = np.full(self.n_states + 1, self._prior_each)
        for s2, c in self.successors(s * self.n_actions + a).items():
            p[s2] += c
        return p / (float(self.n[s, a]) + self.prior)

    def reward(self, s: int, a: int) -> float:
        """Mean reward of (s,a); 0 when unvisited."""
        n = float(self.n[s, a])
        return float(self.r_sum[s, a]) / n if n > 0 else 0.0

    def duration(self, s: int, a: int) -> float:
        """Mean duration tau(s,a); 1 when unvisited."""
        n = float(self.n[s, a])
        return float(self.tau_sum[s, a]) / n if n > 0 else 1.0

    def successors(self, sa: int) -> dict[int, float]:
        """Next-state counts of flat index ``sa``, in first-count order (a new dict)."""
        ent, cnt, out = self._ent, self._cnt, {}
        e = int(self._heads[sa])
        while e >= 0:
            out[int(ent[e, 1])] = float(cnt[e])
            e = int(ent[e, 2])
        return out

    def predecessors(self, s2: int) -> set[int]:
        """Flat indices ``sa`` that have led to ``s2`` at least once (a new set)."""
        ent, out = self._ent, set()
        e = int(self._heads[2 * self._stats[0].size + s2])
        while e >= 0:
            out.add(int(ent[e, 0]))
            e = int(ent[e, 3])
        return out

    def triplets(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """All next-state counts as COO arrays ``(sa, s2, count)``, sorted by (sa, s2)."""
        k = self._n_ent
        sa, s2 = self._ent[:k, 0], self._ent[:k, 1]
        order = np.lexsort((s2, sa))
        return sa[order], s2[order], self._cnt[:k][order]

    def cross_log_likelihood(self, snapshot: dict) -> float:
        """Mean log P(s'|s,a) of another model's counts under this model (``-inf`` if it has none).

        Used to pair up modules of two agents whose modules were assigned independently.
        """
        expect(snapshot, self.KIND, n_states=self.n_states, n_actions=self.n_actions)
        counts = snapshot["next_count"]
        if counts.size == 0 or counts.sum() <= 0:
            return -math.inf
        total = 0.0
        for sa, s2, c in zip(snapshot["next_sa"].tolist(), snapshot["next_s2"].tolist(), counts.tolist()):
            total += c * self.log_prob(*divmod(sa, self.n_actions), s2)
        return total / float(counts.sum())

    # ----------------------------------------------------------------- snapshots
    def export(self) -> dict:
        """Counts and sums; the next-state counts in entry order (the order their (s, a, s') were first
        seen), from which ``from_snapshot`` rebuilds the entry table as it is."""
        k = self._n_ent
        sa, s2, c = self._ent[:k, 0].copy(), self._ent[:k, 1].copy(), self._cnt[:k].copy()
        return {"kind": self.KIND, "n_states": self.n_states, "n_actions": self.n_actions,
                "prior": self.prior, "total": self.total, "n": self.n.copy(),
                "r_sum": self.r_sum.copy(), "tau_sum": self.tau_sum.copy(),
                "next_sa": sa, "next_s2": s2, "next_count": c}

    @classmethod
    def from_snapshot(cls, snapshot: dict) -> "ForwardModel":
        expect(snapshot, cls.KIND)
        model = cls(snapshot["n_states"], snapshot["n_actions"], snapshot["prior"])
        model.merge(snapshot)
        return model

    def merge(self, other_snapshot: dict) -> np.ndarray:
        """Add another model's counts, reward sums and duration sums to this one.

        Counts are sufficient statistics, so the merge equals having seen both experience streams
        (up to float rounding of the sums).  This model keeps its own ``prior``.  Returns the flat
        indices ``sa`` whose estimates changed (for incremental re-planning).
        """
        snap = expect(other_snapshot, self.KIND, n_states=self.n_states, n_actions=self.n_actions)
        shape = (self.n_states, self.n_actions)
        for name in ("n", "r_sum", "tau_sum"):
            if np.shape(snap[name]) != shape:
                raise ValueError(f"{self.KIND} snapshot field {name} has shape {np.shape(snap[name])}")
        sas, s2s, cs = snap["next_sa"], snap["next_s2"], snap["next_count"]
        if not len(sas) == len(s2s) == len(cs):
            raise ValueError(f"{self.KIND} snapshot next_* arrays differ in length")
        if len(sas) and (sas.min() < 0 or sas.max() >= self.n.size or s2s.min() < 0 or s2s.max() > self.terminal):
            raise ValueError(f"{self.KIND} snapshot next_* indices out of range")
        self.n += snap["n"]
        self.r_sum += snap["r_sum"]
        self.tau_sum += snap["tau_sum"]
        self._add_counts(np.array(sas, dtype=np.int64), np.array(s2s, dtype=np.int64),
                         np.array(cs, dtype=np.float64))   # copies: snapshot arrays may be read-only
        self.total += float(snap["total"])
        return np.unique(sas)

    def _add_counts(self, sas: np.ndarray, s2s: np.ndarray, cs: np.ndarray) -> None:
        """Add every triplet's count, in order: new (sa, s') pairs become entries in the order they first occur."""
        self._reserve(len(sas))
        self._n_ent = _sweep.add_counts(self._ent, self._cnt, self._heads, self._stats, self._n_ent, sas, s2s, cs)
