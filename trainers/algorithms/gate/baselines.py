"""Gates that learn nothing, the floor a learned gate must clear: always one behaviour, or uniformly random.

:func:`evaluate_baseline` plays them over the behaviour modules of a gate config with the evaluation
protocol of ``mas eval`` (:func:`~.plugin.eval_trials`: the same env seeds and noise streams), so
their success rates stand beside a learned gate's greedy evaluation trial for trial.
"""

from __future__ import annotations

from trainers.algorithms.gate.behaviours import ACTIONS, SHOOT, load_or_pretrain
from trainers.algorithms.gate.plugin import eval_trials
from trainers.algorithms.gate.team import make_team
from trainers.games import make_env


class FixedGate:
    """A :class:`~.learner.GateLearner` that always picks ``action`` (``None``: uniformly at random)."""

    def __init__(self, action: int | None, n_actions: int = len(ACTIONS)):
        self.action, self.n_actions = action, n_actions

    def __call__(self, algo, spec) -> FixedGate:   # its own factory: one instance serves every attacker
        return self

    def act(self, agent, features, epsilon, rng) -> int:
        return int(rng.integers(self.n_actions)) if self.action is None else self.action

    def learn_episode(self, decisions) -> None:
        return None

    def export(self) -> dict:
        return {"kind": "FixedGate", "action": -1 if self.action is None else self.action}

    def load(self, snapshot: dict) -> None:
        raise ValueError("a fixed gate learns nothing to load")


BASELINES = {"always dribble-shoot": SHOOT, "random": None}


def evaluate_baseline(config, name: str, *, trials: int, seed: int) -> dict:
    """Success, failure and draw rates of baseline ``name`` (of :data:`BASELINES`) over ``trials``
    evaluation trials of ``config``'s game and modules (pretrained first if not cached)."""
    snap, _, _ = load_or_pretrain(config)
    env = make_env(config.game)
    try:
        recs = eval_trials(env, make_team(config.algo, env, snap, FixedGate(BASELINES[name]), seed=seed),
                           trials, 0.0, seed)
    finally:
        env.close()
    return {o: sum(r["outcome"] == o for r in recs) / trials for o in ("success", "failure", "draw")} | {"trials": trials}
