"""The modular learning system of the paper (§2–3): tabular forward-model modules with a reliability gate.

Every agent listed under `algo.learners` hosts a `mas.ModularAgent`; the others follow their script.
Trial k is played from `env.reset(seed=episode_seed(seed, k), options={"trial": k})` (the trial number
drives the 3-on-1 interceptor schedule). Each transition is observed with its duration in simulated
seconds (semi-Markov discount). After the run the learned tables are saved to `tables.mas` in the
run folder (versioned, atomic; `mas eval RUN_DIR` reads them).

Logged per trial (metrics.jsonl and TensorBoard `train/...`): outcome, passes, frames, the scripted
interceptor's side, and per learner the module used most in the trial, the steps per module, the
number of modules, each module's reliability and the mean model prediction error.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Literal

from pydantic import Field
from tqdm import tqdm

import mas
from trainers.config import AlgoConfig, ExperimentConfig
from trainers.games import make_env
from trainers.registry import RunContext, register_algo
from trainers.tabular import LearnerConfig, TabularTeam, episode_seed

TABLES = "tables.mas"


class ModularAlgoConfig(AlgoConfig):
    """Tabular modular learners for some of the game's agents."""

    name: Literal["modular"] = "modular"
    learners: dict[str, LearnerConfig] = Field(description="Agent name -> its learner; unlisted agents "
                                               "play action 0 (their script).")


def check(config: ExperimentConfig) -> None:
    env = make_env(config.game)
    try:
        TabularTeam(env, config.algo.learners, config.seed)
    finally:
        env.close()


def record(trial: int, stats, side_key: str = "side") -> dict:
    rec = {"trial": trial, "outcome": stats.outcome, "passes": stats.passes, "frames": stats.frames,
           "steps": stats.steps}
    if side_key in stats.info:
        rec["side"] = stats.info[side_key]
    rec["learners"] = stats.agents
    return rec


def run(config: ExperimentConfig, ctx: RunContext) -> None:
    env = make_env(config.game)
    team = TabularTeam(env, config.algo.learners, config.seed)
    env_s = learner_s = 0.0
    try:
        with tqdm(total=config.trials, desc=f"{config.game.name} {config.experiment}", unit="trial", disable=None) as bar:
            for k in range(config.trials):
                start = time.perf_counter()
                stats = team.play_episode(env, episode_seed(config.seed, k), options={"trial": k})
                env_s, learner_s = env_s + stats.env_s, learner_s + stats.learner_s
                ctx.logger.write({**record(k, stats), "wall_s": time.perf_counter() - start})
                bar.update()
                bar.set_postfix(success_50=f"{ctx.logger.recent_rate():.0%}")
        ctx.logger.scalar("perf/learner_fraction", learner_s / max(env_s, 1e-9), config.trials)
        mas.save({"learners": team.export(), "trials": config.trials}, Path(ctx.run_dir) / TABLES)
    finally:
        env.close()


register_algo("modular", ModularAlgoConfig, run, check)
