"""The modular learning system of the paper (§2–3): tabular forward-model modules with a reliability gate.

Every agent listed under `algo.learners` hosts a `mas.ModularAgent`; the others follow their script.
Trial k is played from `env.reset(seed=episode_seed(seed, k), options={"trial": k})` (the trial number
drives the 3-on-1 interceptor schedule). Each transition is observed with its duration in simulated
seconds (semi-Markov discount). After the run the learned tables are saved to `tables.mas` in the
run folder (versioned, atomic; `mas eval RUN_DIR` reads them).

Logged per trial (metrics.jsonl and TensorBoard `train/...`): outcome, passes, frames, the scripted
interceptor's side, and per learner (a key named after the agent, e.g. ``"passer_0"``; TensorBoard
``train/passer_0/module``, ``train/passer_0/n_modules``, ``train/passer_0/reliability/0``, ...,
``train/passer_0/prediction_error``) the module used most in the trial, the steps per module, the
number of modules, each module's reliability at the end of the trial and the mean model
prediction error (1 - P(s'|s,a) under the module that acted).

``evaluate`` (``mas eval``) loads ``tables.mas``, turns learning off, applies the per-agent module
restriction and plays evaluation trials (see ``trainers.evaluate``).

Distributed (``mas train --workers N``): :data:`trainers.distributed.program.MODULAR`.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from typing import Literal

from pydantic import Field
from tqdm import tqdm

import mas
from trainers.config import AlgoConfig, ConfigError, ExperimentConfig
from trainers.distributed.program import MODULAR
from trainers.evaluate import EVAL_STREAM, check_restrict, eval_episode_seed, opponent_labels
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
    for name, fields in stats.agents.items():
        rec[name] = fields
    return rec


def save_tables(run_dir, config: ExperimentConfig, learners: dict) -> None:
    """``tables.mas`` of a finished run (single-process or distributed): what ``evaluate`` reads."""
    mas.save({"learners": learners, "trials": config.trials}, Path(run_dir) / TABLES)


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
        save_tables(ctx.run_dir, config, team.export())
    finally:
        env.close()


def evaluate(config: ExperimentConfig, run_dir, *, trials: int, epsilon: float, restrict: dict[str, list[int]],
             seed: int) -> dict:
    """Evaluation trials of a finished run: tables frozen, gate running, modules restricted."""
    path = Path(run_dir) / TABLES
    if not path.is_file():
        raise ConfigError(f"{run_dir}: no {TABLES} (did the training run finish?)")
    snapshot = mas.load(path)
    env = make_env(config.game)
    try:
        team = TabularTeam(env, config.algo.learners, seed)
        team.load(snapshot["learners"])
        check_restrict(restrict, {name: agent.n_modules for name, agent in team.agents.items()})
        for name, ids in restrict.items():
            team.agents[name].restrict(ids)
        team.set_learning(False)
        team.rng = np.random.default_rng(np.random.SeedSequence((seed, EVAL_STREAM)))
        eps = {name: epsilon for name in team.agents}
        out = []
        for k in tqdm(range(trials), desc="mas eval", unit="trial", disable=None, leave=False):
            stats = team.play_episode(env, eval_episode_seed(seed, k), options={"trial": config.trials + k},
                                      epsilon=eps)
            labels = opponent_labels(config.game.name, env, stats, team.agents)
            rec = record(k, stats)
            rec["learners"] = {name: {"module": stats.agents[name]["module"],
                                      "module_steps": stats.agents[name]["module_steps"],
                                      **({"opponent": labels[name]} if name in labels else {})}
                               for name in team.agents}
            for name in team.agents:
                rec.pop(name, None)
            out.append(rec)
        n_modules = {name: agent.n_modules for name, agent in team.agents.items()}
    finally:
        env.close()
    return {"trials": out, "n_modules": n_modules}


register_algo("modular", ModularAlgoConfig, run, check, evaluate, distributed=MODULAR)
