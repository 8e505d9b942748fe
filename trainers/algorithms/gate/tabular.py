"""The paper's gate learner: each attacker's ``mas.gate.Gate`` table, circulated after every episode.

SMDP Q-learning (tau = frames x dt s) over the binarized values (``Features.state``: 512 states with
the receivers' estimators, 32 without), epsilon-greedy. Each attacker updates its own copy with the
decisions it took as passer (the next decision's state s' is the next passer's, which travels with the
episode's decisions after the episode: nothing is communicated during it); after the episode the copies
are merged by summing their deltas (``mas.circulation.circulate_episode``) and every copy becomes the
team table.
"""

from __future__ import annotations

from typing import Sequence

from mas.circulation import circulate_episode
from mas.gate import Gate
from trainers.algorithms.gate.config import TabularGateConfig
from trainers.algorithms.gate.learner import Decision, Features, GateSpec


class TabularGate:
    """:class:`~trainers.algorithms.gate.learner.GateLearner` over the binarized state."""

    def __init__(self, algo: TabularGateConfig, spec: GateSpec):
        self.gates = {a: Gate(spec.n_states, spec.n_actions, alpha=algo.alpha, gamma=algo.gamma,
                              q_init=algo.q_init, schedule=algo.alpha_schedule) for a in spec.agents}
        self.team = self.gates[spec.agents[0]].export()

    def act(self, agent: str, features: Features, epsilon: float, rng) -> int:
        return self.gates[agent].act(features.state, epsilon, rng)

    def learn_episode(self, decisions: Sequence[Decision]) -> None:
        """Each decider's copy learns its own decisions, then the team circulates (``circulate_episode``:
        the same tables as ``Gate.update`` per decision and ``circulate``, on the touched entries only)."""
        self.team = circulate_episode(self.gates, self.team, [(d.agent, d.features.state, d.action, d.reward,
                                                              d.tau, d.done) for d in decisions])

    def export(self) -> dict:
        return self.team

    def load(self, snapshot: dict) -> None:
        for g in self.gates.values():
            g.load(snapshot)
        self.team = next(iter(self.gates.values())).export()
