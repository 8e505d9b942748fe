"""A learning module: one forward model plus the planner that plans on it (paper §2.2, Fig. 4).

Each module is meant to capture one situation (e.g. "the interceptor blocks left") in which the
state transition probabilities are roughly constant; ``mas.modular_agent`` decides which module
explains the current experience and therefore learns from it and acts.
"""
from __future__ import annotations

from mas._snapshot import expect
from mas.forward_model import ForwardModel
from mas.planner import Planner


class LearningModule:
    """ForwardModel + Planner; ``observe`` updates the model and re-plans incrementally."""

    KIND = "LearningModule"

    def __init__(self, n_states: int, n_actions: int, *, prior: float = 1.0, gamma: float = 0.9,
                 q_init: float = 0.0, n_backups: int = 30, theta: float = 1e-5):
        self.model = ForwardModel(n_states, n_actions, prior=prior)
        self.planner = Planner(self.model, gamma=gamma, q_init=q_init, n_backups=n_backups, theta=theta)

    @property
    def n_states(self) -> int:
        return self.model.n_states

    @property
    def n_actions(self) -> int:
        return self.model.n_actions

    @property
    def experience(self) -> float:
        """Total (weighted) number of transitions this module has learned from."""
        return self.model.total

    def observe(self, transition, weight: float = 1.0) -> int:
        """Learn from ``(s, a, r, s2, tau, done)``; returns the number of sweep backups done."""
        return self.planner.learn(*self.model.checked(*transition, weight))

    def arrays(self) -> tuple:
        """The planner's and the model's arrays, as the compiled agent step takes them."""
        p, m = self.planner, self.model
        return p._F, p._I, p._heap, m._ent, m._cnt, m._heads, m._stats

    def buffers(self) -> tuple:
        """The large arrays it owns (the memory ``mas._pickling.reusing`` may lend an unpickled copy)."""
        return self.model.buffers() + self.planner.buffers()

    def params(self) -> tuple[float, float, int, float]:
        """(gamma, theta, n_backups, prior): the module's planning and prior settings."""
        return self.planner.gamma, self.planner.theta, self.planner.n_backups, self.model.prior

    def act(self, s: int, epsilon: float = 0.0, rng=None) -> int:
        return self.planner.epsilon_greedy(s, epsilon, rng)

    def log_prob(self, s: int, a: int, s2: int, done: bool = False) -> float:
        return self.model.log_prob(s, a, s2, done)

    def replan(self, full: bool = False, max_backups: int | None = None) -> int:
        """Drain the sweep queue (``max_backups`` pops at most) or, with ``full``, run value iteration."""
        return self.planner.value_iteration() if full else self.planner.sweep(max_backups)

    # ------------------------------------------------------------ snapshots
    def export(self) -> dict:
        return {"kind": self.KIND, "n_states": self.n_states, "n_actions": self.n_actions,
                "model": self.model.export(), "planner": self.planner.export()}

    @classmethod
    def from_snapshot(cls, snapshot: dict) -> "LearningModule":
        expect(snapshot, cls.KIND)
        module = cls.__new__(cls)
        module.model = ForwardModel.from_snapshot(snapshot["model"])
        module.planner = Planner.from_snapshot(snapshot["planner"], module.model)
        return module

    def merge(self, other_snapshot: dict) -> None:
        """Add the other module's model counts, then re-plan the merged model (see ``Planner.merge``)."""
        snap = expect(other_snapshot, self.KIND, n_states=self.n_states, n_actions=self.n_actions)
        expect(snap["planner"], Planner.KIND, n_states=self.n_states, n_actions=self.n_actions)
        changed = self.model.merge(snap["model"])
        self.planner.merge(snap["planner"], changed)
