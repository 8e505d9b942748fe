"""The top layer of the two-layer system (paper §4, Fig. 11): a gate that learns which behaviour module to use.

State: the lower modules' state values, binarized. With the receivers' estimators the values are,
in this order, V_pass(receiver 1..4), V_shoot, V_receive(receiver 1..4) (9 values, 2^4·2·2^4 = 512
states); without them V_pass(1..4), V_shoot (2^4·2 = 32 states). ``Binarizer(thresholds)`` maps the
value vector to ``sum_k [v_k >= thresholds[k]] · 2^k`` (value k is bit k), a bijection of the 2^n bit
patterns onto 0 .. 2^n - 1.

Gate: tabular Q-learning over those states with the behaviour modules as actions, semi-Markov:

    Q(s,a) += alpha · (r + gamma ** tau · max_a' Q(s',a') - Q(s,a))     (target r at an episode end)

with tau the decision's elapsed time (seconds: frames × dt) and gamma the discount per second.
``visits`` counts updates per (s,a). The step size is ``alpha`` (``schedule="constant"``) or, with
``schedule="visits"``, ``max(alpha, 1 / n)`` for the entry's n-th update: the sample average of its
targets until n reaches 1/alpha, then a constant step. Why the second: a goal pays +10 and comes
after ~1 in 7 shots, so a constant step of 0.1 leaves an entry's Q at the mercy of its last ~10
outcomes; the greedy policy then stops trying entries that had a bad run. Action selection is
epsilon-greedy (epsilon 0.2 = the paper's "80 % greedy / 20 % random"), ties broken at random.

Snapshots: ``export()`` gives a plain dict (``mas.save`` writes it); ``merge_deltas`` (see
``mas.circulation``) combines teammates' per-episode changes.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from mas._snapshot import expect
from mas.planner import greedy_index


class Binarizer:
    """Value vector -> gate state: bit k is ``values[k] >= thresholds[k]``."""

    def __init__(self, thresholds: Sequence[float]):
        self.thresholds = tuple(float(t) for t in thresholds)
        if not self.thresholds:
            raise ValueError("need at least one threshold")
        self.n_states = 2 ** len(self.thresholds)

    def bits(self, values: Sequence[float]) -> list[int]:
        if len(values) != len(self.thresholds):
            raise ValueError(f"expected {len(self.thresholds)} values, got {len(values)}")
        return [1 if v >= t else 0 for v, t in zip(values, self.thresholds)]

    def __call__(self, values: Sequence[float]) -> int:
        s = 0
        for k, b in enumerate(self.bits(values)):
            s |= b << k
        return s

    def decode(self, state: int) -> list[int]:
        return [(state >> k) & 1 for k in range(len(self.thresholds))]


class Gate:
    """Semi-Markov tabular Q-learning over binarized module values."""

    KIND = "Gate"

    SCHEDULES = ("constant", "visits")

    def __init__(self, n_states: int, n_actions: int, *, alpha: float = 0.1, gamma: float = 0.95,
                 q_init: float = 0.0, schedule: str = "constant"):
        if n_states < 1 or n_actions < 1:
            raise ValueError(f"need n_states >= 1 and n_actions >= 1, got {n_states}, {n_actions}")
        if not 0.0 < alpha <= 1.0 or not 0.0 <= gamma <= 1.0:
            raise ValueError(f"need alpha in (0, 1] and gamma in [0, 1], got {alpha}, {gamma}")
        if schedule not in self.SCHEDULES:
            raise ValueError(f"schedule must be one of {self.SCHEDULES}, got {schedule!r}")
        self.n_states, self.n_actions = int(n_states), int(n_actions)
        self.alpha, self.gamma, self.q_init = float(alpha), float(gamma), float(q_init)
        self.schedule = schedule
        self.Q = np.full((self.n_states, self.n_actions), self.q_init)
        self.visits = np.zeros((self.n_states, self.n_actions))
        self._shared = False   # Q and visits are another's arrays (``load(share=True)``): copy before writing

    def act(self, s: int, epsilon: float = 0.0, rng=None) -> int:
        if epsilon > 0 and rng.random() < epsilon:
            return int(rng.integers(self.n_actions))
        return greedy_index(self.Q[s].tolist(), rng)

    def update(self, s: int, a: int, r: float, tau: float, s2: int | None, done: bool) -> float:
        """One SMDP Q-learning backup; returns the TD error. ``s2`` is ignored when ``done``."""
        if self._shared:
            self.Q, self.visits, self._shared = self.Q.copy(), self.visits.copy(), False
        target = self.target(r, tau, None if done else float(self.Q[s2].max()))
        td = target - float(self.Q[s, a])
        self.Q[s, a] += self.step_size(float(self.visits[s, a])) * td
        self.visits[s, a] += 1.0
        return td

    def step_size(self, visits: float) -> float:
        """The step of an entry's next update, ``visits`` its updates so far (see the module docstring)."""
        return self.alpha if self.schedule == "constant" else max(self.alpha, 1.0 / (visits + 1.0))

    def target(self, r: float, tau: float, next_max: float | None) -> float:
        """The SMDP backup target: ``r`` at an episode end (``next_max`` None), else
        ``r + gamma ** tau * next_max`` (``next_max``: max_a' Q(s',a'))."""
        return float(r) if next_max is None else float(r) + self.gamma ** float(tau) * next_max

    # ------------------------------------------------------------ snapshots
    def export(self) -> dict:
        return {"kind": self.KIND, "n_states": self.n_states, "n_actions": self.n_actions,
                "alpha": self.alpha, "gamma": self.gamma, "q_init": self.q_init, "schedule": self.schedule,
                "Q": self.Q.copy(), "visits": self.visits.copy()}

    @classmethod
    def from_snapshot(cls, snapshot: dict) -> "Gate":
        expect(snapshot, cls.KIND)
        gate = cls(snapshot["n_states"], snapshot["n_actions"], alpha=snapshot["alpha"],
                   gamma=snapshot["gamma"], q_init=snapshot["q_init"],
                   schedule=snapshot.get("schedule", "constant"))   # snapshots before the schedule: constant
        gate.load(snapshot)
        return gate

    def load(self, snapshot: dict, share: bool = False) -> None:
        """Take over the tables of a snapshot of the same shape (hyper-parameters stay).

        ``share``: hold the snapshot's arrays themselves, copied only before this gate's next update
        (the circulated team table is then held once, not once per player); the caller must not
        modify them in place."""
        expect(snapshot, self.KIND, n_states=self.n_states, n_actions=self.n_actions)
        take = np.asarray if share else np.array
        self.Q = take(snapshot["Q"], dtype=float).reshape(self.n_states, self.n_actions)
        self.visits = take(snapshot["visits"], dtype=float).reshape(self.n_states, self.n_actions)
        self._shared = share

    def hold(self, Q: np.ndarray, visits: np.ndarray) -> None:
        """``load(share=True)`` of a team table already in this gate's shape and dtype (float64
        ``(n_states, n_actions)`` arrays, as ``circulate_episode`` makes them), without re-checking."""
        if Q.shape != self.Q.shape or visits.shape != self.visits.shape:
            raise ValueError(f"gate table shape {Q.shape} differs from this gate's {self.Q.shape}")
        self.Q, self.visits, self._shared = Q, visits, True
