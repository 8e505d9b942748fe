"""The "100 % random" baseline: every deciding agent picks uniformly random actions.

Trial k is played from ``env.reset(seed=episode_seed(config.seed, k))`` (the stream every algorithm uses:
runs with neighbouring seeds share no episodes) with actions seeded from ``(config.seed, k)``, so the same
seed gives the same ``metrics.jsonl`` (but for ``wall_s``) wherever trials are played. It learns nothing:
the master is empty and runs are in process unless ``--workers`` asks for Ray.

The smallest algorithm, and the template of a new one: a config class, a player, a master, ``save`` and
``evaluate``, listed in ``ALGORITHMS``.
"""

from __future__ import annotations

import time
from typing import Literal

from trainers.algorithm import Algorithm, Local, evaluation_env
from trainers.evaluation import check_restrict
from trainers.rollout import RandomPolicy, run_episode
from trainers.schema import AlgoConfig
from trainers.seeding import episode_seed, eval_episode_seed


class RandomAlgoConfig(AlgoConfig):
    """Uniformly random policy for every deciding agent (no parameters)."""

    name: Literal["random"] = "random"


class Nothing:
    """What a random run learns."""

    def export(self) -> dict:
        return {}

    def load(self, snapshot: dict) -> None:
        pass


class RandomPlayer(Local, Nothing):
    def __init__(self, seed: int):
        self.seed = seed

    def play(self, env, trial: int) -> tuple:
        start = time.perf_counter()
        result = run_episode(env, RandomPolicy(env, self.seed, trial), seed=episode_seed(self.seed, trial))
        return trial, {"trial": trial, **result.record(), "wall_s": time.perf_counter() - start}, None


class RandomAlgorithm(Algorithm):
    name = "random"
    config = RandomAlgoConfig
    default_workers = 0   # nothing to circulate: Ray only when asked

    def master(self, config, env, shared) -> Nothing:
        return Nothing()

    def apply(self, master, experience) -> None:
        pass

    def player(self, config, env, shared) -> RandomPlayer:
        return RandomPlayer(config.seed)

    def local(self, config, env, shared) -> RandomPlayer:
        return RandomPlayer(config.seed)

    def save(self, run_dir, config, learned, shared) -> None:
        pass

    def load_learned(self, config, run_dir) -> tuple[dict, None]:
        return {}, None   # a run folder or a bare config: nothing learned either way

    def play_evaluation(self, config, learned, shared, *, trials: int, epsilon: float, restrict: dict,
                        seed: int, views=None) -> dict:
        """More random episodes (``mas eval`` of a random run, ``mas watch`` of a config)."""
        check_restrict(restrict, {})
        env = evaluation_env(config, views)
        try:
            out, shots = [], []
            for k in range(trials):
                shots.append(views(env) if views is not None else None)
                result = run_episode(env, RandomPolicy(env, seed, config.trials + k), seed=eval_episode_seed(seed, k),
                                     views=shots[-1])
                out.append({"trial": k, **result.record()})
        finally:
            env.close()
        return {"trials": out, "views": shots}


ALGORITHMS = [RandomAlgorithm()]
