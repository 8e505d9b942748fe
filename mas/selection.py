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
  under a uniform prior.

Each entry also records whether the module *knew* (s,a) (visited >= ``min_visits`` times); the
assignment rule in ``mas.modular_agent`` judges fit on known entries only, so novelty (an
unexplored (s,a)) is not mistaken for a change of the other agents' behaviour.
"""
from __future__ import annotations

import math
from collections import deque

from mas.forward_model import Transition


def score_transition(module, t, min_visits: float) -> tuple[float, bool]:
    """(log P(s'|s,a), knew (s,a)) of transition ``t`` under ``module``'s current model."""
    model = module.model
    s, a = t[0], t[1]
    return model.log_prob(s, a, t[3], t[5]), float(model.n[s, a]) >= min_visits


class ReliabilityWindow:
    """The last ``size`` transitions and, per module, their predictive log-likelihoods."""

    def __init__(self, size: int):
        if size < 1:
            raise ValueError(f"window must be >= 1, got {size}")
        self.size = int(size)
        self.transitions: deque = deque(maxlen=self.size)
        self._ll: list[deque] = []
        self._known: list[deque] = []

    def __len__(self) -> int:
        return len(self.transitions)

    def push(self, transition, entries: list[tuple[float, bool]]) -> None:
        """Append one transition with one ``(log_prob, known)`` entry per module."""
        self.transitions.append(transition)
        for k, (ll, known) in enumerate(entries):
            self._ll[k].append(ll)
            self._known[k].append(known)

    def rescore(self, k: int, module, min_visits: float) -> None:
        """(Re)compute module ``k``'s entries on the stored window (``k == n`` adds a module)."""
        entries = [score_transition(module, t, min_visits) for t in self.transitions]
        ll = deque((e[0] for e in entries), maxlen=self.size)
        known = deque((e[1] for e in entries), maxlen=self.size)
        if k == len(self._ll):
            self._ll.append(ll)
            self._known.append(known)
        else:
            self._ll[k], self._known[k] = ll, known

    def scores(self) -> list[float]:
        """Window log-likelihood per module."""
        return [sum(d) for d in self._ll]

    def reliabilities(self) -> list[float]:
        """Geometric-mean predictive likelihood per transition, exp(score / len), in (0, 1].

        0.0 while the window is empty (no evidence yet).
        """
        n = len(self.transitions)
        return [math.exp(sum(d) / n) if n else 0.0 for d in self._ll]

    def fit(self, k: int, min_known: int) -> float | None:
        """Mean log-likelihood of module ``k`` over the entries it knew; None if fewer than ``min_known``."""
        vals = [ll for ll, known in zip(self._ll[k], self._known[k]) if known]
        return sum(vals) / len(vals) if len(vals) >= max(1, min_known) else None

    def clear(self) -> None:
        self.transitions.clear()
        for d in self._ll + self._known:
            d.clear()

    def export(self) -> dict:
        return {"transitions": [[t[0], t[1], t[2], t[3], t[4], int(t[5])] for t in self.transitions],
                "ll": [list(d) for d in self._ll], "known": [[int(b) for b in d] for d in self._known]}

    def load(self, snap: dict) -> None:
        self.clear()
        self.transitions.extend(Transition(int(s), int(a), float(r), int(s2), float(tau), bool(done))
                                for s, a, r, s2, tau, done in snap["transitions"])
        self._ll = [deque(map(float, d), maxlen=self.size) for d in snap["ll"]]
        self._known = [deque(map(bool, d), maxlen=self.size) for d in snap["known"]]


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
    resp = [0.0] * len(scores)
    if mode == "hard":
        resp[selected] = 1.0
        return selected, resp
    weights = {k: math.exp((scores[k] - best_score) / temperature) for k in allowed}
    z = sum(weights.values())
    for k, w in weights.items():
        resp[k] = w / z
    return selected, resp
