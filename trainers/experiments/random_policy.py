"""The "100 % random" baseline: every deciding agent picks uniformly random actions.

Episode k is played from ``env.reset(seed=episode_seed(config.seed, k))`` (the stream every algorithm
uses: runs with neighbouring seeds share no episodes) with actions seeded from ``(config.seed, k)``, so
the same seed gives the same ``metrics.jsonl`` (but for ``wall_s``).
Runs in this process; ``--workers`` and ``--address`` are not used.
"""

from __future__ import annotations

import time
from typing import Literal

from tqdm import tqdm

from trainers.config import AlgoConfig, ExperimentConfig
from trainers.games import make_env
from trainers.registry import RunContext, register_algo
from trainers.rollout import RandomPolicy, run_episode
from trainers.tabular import episode_seed


class RandomAlgoConfig(AlgoConfig):
    """Uniformly random policy for every deciding agent (no parameters)."""

    name: Literal["random"] = "random"


def run(config: ExperimentConfig, ctx: RunContext) -> None:
    env = make_env(config.game)
    try:
        with tqdm(total=config.trials, desc=f"{config.game.name} random", unit="trial", disable=None) as bar:
            for k in range(config.trials):
                start = time.perf_counter()
                result = run_episode(env, RandomPolicy(env, config.seed, k), seed=episode_seed(config.seed, k))
                ctx.logger.write({"trial": k, **result.record(), "wall_s": time.perf_counter() - start})
                bar.update()
                bar.set_postfix(success_50=f"{ctx.logger.recent_rate():.0%}")  # rate = episodes/s
    finally:
        env.close()


def evaluate(config: ExperimentConfig, run_dir, *, trials: int, epsilon: float, restrict: dict, seed: int) -> dict:
    """``mas eval`` of a random run: more random episodes (from the evaluation seed stream)."""
    from trainers.evaluate import check_restrict, eval_episode_seed

    check_restrict(restrict, {})
    env = make_env(config.game)
    try:
        out = []
        for k in range(trials):
            result = run_episode(env, RandomPolicy(env, seed, config.trials + k), seed=eval_episode_seed(seed, k))
            out.append({"trial": k, **result.record()})
    finally:
        env.close()
    return {"trials": out}


register_algo("random", RandomAlgoConfig, run, evaluate=evaluate)
