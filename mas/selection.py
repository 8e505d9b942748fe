"""Module selection from the recent transition window (the paper's gate signal, §2.2).

Each module's score is the sum of *predictive* log-likelihoods log P_k(s'|s,a) of the last
``size`` transitions, each computed with the module's model as it was before that transition was
learned (prequential scoring: a module that has just learned a transition gets no credit for
having "predicted" it).  Storing the per-transition terms makes a step O(#modules), with no
re-evaluation of the window.

* hard selection: the module with the highest score among the allowed ones (ties keep the
  current module, which avoids flicker);
* soft selection (MOSAIC-style, Doya et al. 2000): responsibilities softmax(score / temperature).
  With temperature 1 this is the Bayesian posterior over "which module generated the window"
  under a uniform prior. Hard selection may act on them too (``ModularAgent``'s ``act_on``).

Each entry also records whether the module *knew* (s,a) (visited >= ``min_visits`` times); the
assignment rule in ``mas.modular_agent`` judges fit on known entries only, so novelty (an
unexplored (s,a)) is not mistaken for a change of the other agents' behaviour.
"""
from __future__ import annotations

import math

import numpy as np

from mas.forward_model import Transition


def score_transition(module, t, min_visits: float) -> tuple[float, bool]:
    """(log P(s'|s,a), knew (s,a)) of transition ``t`` under ``module``'s current model."""
    model = module.model
    p, n = model.prob_visits(t[0], t[1], model.terminal if t[5] else t[3])
    return math.log(p), n >= min_visits


class ReliabilityWindow:
    """The last ``size`` transitions and, per module, their predictive log-likelihoods.

    Stored as ring buffers (numpy): ``_pos`` holds the next slot to write and the number of entries, so
    the compiled observe step (``mas._agent_kernel``) reads and writes the same window as these methods.
    Sums run oldest to newest, as over a ``deque``.
    """

    def __init__(self, size: int, modules: int = 1):
        if size < 1:
            raise ValueError(f"window must be >= 1, got {size}")
        self.size = int(size)
        self.n_modules = 0                                   # rows in use (one per module)
        self._t = np.zeros((self.size, 6))                   # (s, a, r, s2, tau, done) per slot
        self._ll = np.zeros((max(1, modules), self.size))
        self._known = np.zeros((max(1, modules), self.size), dtype=np.bool_)
        self._pos = np.zeros(2, dtype=np.int64)             # next slot to write, number of entries

    def __len__(self) -> int:
        return int(self._pos[1])

    def _ages(self) -> list[int]:
        """Slots oldest to newest."""
        nxt, n = int(self._pos[0]), int(self._pos[1])
        return [(nxt - n + i) % self.size for i in range(n)]

    @property
    def transitions(self) -> list[Transition]:
        return [Transition(int(s), int(a), float(r), int(s2), float(tau), bool(done))
                for s, a, r, s2, tau, done in self._t[self._ages()].tolist()]

    def push(self, transition, entries: list[tuple[float, bool]]) -> None:
        """Append one transition with one ``(log_prob, known)`` entry per module."""
        i = int(self._pos[0])
        s, a, r, s2, tau, done = transition
        self._t[i] = (s, a, r, s2, tau, done)
        for k, (ll, known) in enumerate(entries):
            self._ll[k, i] = ll
            self._known[k, i] = known
        self._pos[0] = (i + 1) % self.size
        self._pos[1] = min(int(self._pos[1]) + 1, self.size)

    def rescore(self, k: int, module, min_visits: float) -> None:
        """(Re)compute module ``k``'s entries on the stored window (``k == n_modules`` adds a module)."""
        if k == self.n_modules:
            if k == len(self._ll):
                self._ll = np.vstack([self._ll, np.zeros((len(self._ll), self.size))])
                self._known = np.vstack([self._known, np.zeros((len(self._known), self.size), dtype=np.bool_)])
            self.n_modules += 1
        for i, t in zip(self._ages(), self.transitions):
            self._ll[k, i], self._known[k, i] = score_transition(module, t, min_visits)

    def scores(self) -> list[float]:
        """Window log-likelihood per module."""
        ages = self._ages()
        return [sum(row) for row in self._ll[:self.n_modules, ages].tolist()] if ages else [0.0] * self.n_modules

    def reliabilities(self) -> list[float]:
        """Geometric-mean predictive likelihood per transition, exp(score / len), in (0, 1].

        0.0 while the window is empty (no evidence yet).
        """
        n = len(self)
        return [math.exp(score / n) if n else 0.0 for score in self.scores()]

    def fit(self, k: int, min_known: int) -> float | None:
        """Mean log-likelihood of module ``k`` over the entries it knew; None if fewer than ``min_known``."""
        ages = self._ages()
        vals = [ll for ll, known in zip(self._ll[k, ages].tolist(), self._known[k, ages].tolist()) if known]
        return sum(vals) / len(vals) if len(vals) >= max(1, min_known) else None

    def clear(self) -> None:
        self._pos[:] = 0

    def export(self) -> dict:
        ages = self._ages()
        return {"transitions": [[t[0], t[1], t[2], t[3], t[4], int(t[5])] for t in self.transitions],
                "ll": self._ll[:self.n_modules, ages].tolist(),
                "known": self._known[:self.n_modules, ages].astype(int).tolist()}

    def load(self, snap: dict) -> None:
        rows = [list(map(float, d)) for d in snap["ll"]]
        known = [list(map(bool, d)) for d in snap["known"]]
        n = len(snap["transitions"])
        if n > self.size or any(len(d) != n for d in rows + known) or len(rows) != len(known):
            raise ValueError(f"window snapshot: {n} transitions (size {self.size}) and per-module entries disagree")
        self.__init__(self.size, max(1, len(rows)))
        self.n_modules = len(rows)
        for i, t in enumerate(snap["transitions"]):
            self._t[i] = [float(v) for v in t]
        if n:
            self._ll[:len(rows), :n] = rows
            self._known[:len(rows), :n] = known
        self._pos[:] = (n % self.size, n)


def choose(scores: list[float], allowed: list[int], current: int, mode: str,
           temperature: float) -> tuple[int, list[float]]:
    """(selected module, responsibilities) among ``allowed``; disallowed modules get 0."""
    if len(scores) == 1:
        return 0, [1.0]
    best_score = max(scores[k] for k in allowed)
    if current in allowed and scores[current] >= best_score:
        selected = current
    else:
        selected = next(k for k in allowed if scores[k] >= best_score)
    if mode == "hard":
        resp = [0.0] * len(scores)
        resp[selected] = 1.0
        return selected, resp
    return selected, mixture_weights(scores, allowed, temperature)


def mixture_weights(scores: list[float], allowed: list[int], temperature: float) -> list[float]:
    """softmax(score / temperature) over ``allowed`` (sorted), 0 for the others: the responsibilities.

    ``mas._agent_kernel.act_mixture`` computes the same, in the same order."""
    best_score = max(scores[k] for k in allowed)
    resp = [0.0] * len(scores)
    weights = {k: math.exp((scores[k] - best_score) / temperature) for k in allowed}
    z = sum(weights.values())
    for k, w in weights.items():
        resp[k] = w / z
    return resp
