"""The modular algorithm as the runner knows it: players, the master's replay, files, evaluation.

In process (``--workers 0``, :class:`ModularLocal`): one team plays every trial from one continuing
action stream and learns as it plays, the single-process run of the paper's learners.

On Ray, a *trial result* is ``(trial, record, {"transitions": ..., "image": ...})``: the metrics record
of the trial and, per learning agent, the semi-Markov transitions ``(s, a, r, s2, tau, done)`` its
``ModularAgent`` observed during the episode, in order (:class:`RecordingTeam`, from ``mas.play.Play``'s
log), and its top views every ``algo.image_every`` trials. :func:`apply_trials`
feeds a batch of them to the master team exactly as ``TabularTeam.play_episode`` feeds a live agent
(``new_episode`` -> ``observe`` each transition -> ``replan(episode_backups)``, per trial). A
``ModularAgent``'s state depends only on that call sequence (``act`` reads the tables, never writes
them), so a master that starts from the tables a worker started from ends in exactly the worker's
state. Players learn from their own trials but leave module assignment to the master, whose replay
sees every trial: a player's copy lacks the others' latest trials, which would look like a new
situation to it. Each trial's action noise comes from its own stream (:func:`trial_rng`).
"""

from __future__ import annotations

import pickle
import time
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

import mas
from mas._pickling import reusing
from trainers.algorithm import Algorithm, Local, TrialLog, evaluation_env, read_snapshot
from trainers.algorithms.modular.config import ModularAlgoConfig
from trainers.algorithms.modular.team import TabularTeam
from trainers.errors import ConfigError
from trainers.evaluation import check_restrict, opponent_labels
from trainers.games import make_env
from trainers.images import EpisodeFrames, log_episode_image
from trainers.seeding import EVAL_STREAM, episode_seed, eval_episode_seed

TABLES = "tables.mas"
RNG_STREAM = 0xD157  # per-trial action streams on Ray: SeedSequence((seed, 0x7AB, RNG_STREAM, k))


def trial_rng(seed: int, trial: int) -> np.random.Generator:
    """Action-noise generator of trial ``trial`` on Ray (independent of which worker plays it)."""
    return np.random.default_rng(np.random.SeedSequence((seed, 0x7AB, RNG_STREAM, trial)))


def record(trial: int, stats, side_key: str = "side") -> dict:
    """A trial's ``metrics.jsonl`` fields (but ``wall_s``) from its ``EpisodeStats``."""
    rec = {"trial": trial, "outcome": stats.outcome, "passes": stats.passes, "frames": stats.frames,
           "steps": stats.steps}
    if side_key in stats.info:
        rec["side"] = stats.info[side_key]
    for name, fields in stats.agents.items():
        rec[name] = fields
    return rec


def wants_images(config) -> bool:
    """Whether trials are rendered for ``train/episode`` (every ``image_every`` trials, TensorBoard on)."""
    return config.algo.image_every > 0 and config.logging.tensorboard


def views(config, env, trial: int) -> EpisodeFrames | None:
    return EpisodeFrames(env) if wants_images(config) and trial % config.algo.image_every == 0 else None


class RecordingTeam:
    """A ``TabularTeam`` that keeps each episode's observed transitions (the experience shipped to the master)."""

    def __init__(self, env, config):
        self.config = config
        self.team = TabularTeam(env, config.algo.learners, config.seed)
        self.team.record = True   # each episode's observed transitions (TabularTeam.last_transitions)
        self._leave_assignment_to_the_learner()

    def _leave_assignment_to_the_learner(self) -> None:
        for agent in self.team.agents.values():
            agent.assign_modules = False  # the master assigns modules, on the complete experience

    def load(self, tables: dict) -> None:
        """Play on ``tables``: a plain snapshot or the master's own learner objects (``TabularTeam.load``)."""
        self.team.load(tables)
        self._leave_assignment_to_the_learner()

    def loads(self, blob: bytes):
        """Unpickle a published master version into the memory of the tables it replaces (warm, where
        fresh arrays cost a page fault per page); the caller then ``load``s it, which drops the old tables."""
        with reusing([b for agent in self.team.agents.values() for b in agent.buffers()]):
            return pickle.loads(blob)

    def play(self, env, trial: int) -> tuple:
        """Play trial ``trial`` on its own action stream, learning locally; returns its result."""
        self.team.use_rng(trial_rng(self.config.seed, trial))
        start = time.perf_counter()
        shots = views(self.config, env, trial)
        stats = self.team.play_episode(env, episode_seed(self.config.seed, trial), options={"trial": trial},
                                       views=shots)
        rec = {**record(trial, stats), "wall_s": time.perf_counter() - start}
        return trial, rec, {"transitions": self.team.last_transitions, "image": shots.image() if shots else None}


def apply_trials(team: TabularTeam, trials: list[dict[str, np.ndarray]]) -> None:
    """Learn consecutive trials' experience into ``team`` in order, as ``play_episode`` would have: each
    agent replays every trial (``new_episode``, ``observe`` each transition, ``replan``) in compiled
    calls (``ModularAgent.replay``; the agents share nothing, so agent by agent is trial by trial)."""
    for name, agent in team.agents.items():
        cfg = team.configs[name]
        agent.replay([transitions.get(name, ()) for transitions in trials],
                     clear_window=cfg.clear_window_each_episode, episode_backups=cfg.episode_backups)


class ModularLocal(Local):
    """``--workers 0``: the single-process run (one team, one continuing action stream)."""

    def __init__(self, config, env):
        self.config = config
        self.team = TabularTeam(env, config.algo.learners, config.seed)
        self.env_s = self.learner_s = 0.0

    def play(self, env, trial: int) -> tuple:
        start = time.perf_counter()
        shots = views(self.config, env, trial)
        stats = self.team.play_episode(env, episode_seed(self.config.seed, trial), options={"trial": trial},
                                       views=shots)
        self.env_s, self.learner_s = self.env_s + stats.env_s, self.learner_s + stats.learner_s
        rec = {**record(trial, stats), "wall_s": time.perf_counter() - start}
        return trial, rec, {"image": shots.image()} if shots else None

    def export(self) -> dict:
        return self.team.export()

    def load(self, tables: dict) -> None:
        self.team.load(tables)

    def rng_state(self) -> Any:
        return self.team.rng_state()

    def set_rng_state(self, state: Any) -> None:
        self.team.set_rng_state(state)

    def finish(self, logger, trials: int) -> None:
        logger.scalar("perf/learner_fraction", self.learner_s / max(self.env_s, 1e-9), trials)


class ImageLog(TrialLog):
    """``train/episode``: the top views of every ``image_every``-th trial."""

    def log(self, logger, trial: int, record: dict, experience) -> None:
        log_episode_image(logger, trial, experience)


class ModularAlgorithm(Algorithm):
    """``algo: modular``: tabular forward-model modules with a reliability gate, per learning agent."""

    name = "modular"
    config = ModularAlgoConfig

    def check(self, config) -> None:
        env = make_env(config.game)
        try:
            TabularTeam(env, config.algo.learners, config.seed)
        except ValueError as err:
            raise ConfigError(str(err)) from None
        finally:
            env.close()

    def master(self, config, env, shared) -> TabularTeam:
        return TabularTeam(env, config.algo.learners, config.seed)

    def make_env(self, config, *, playing: bool):
        return make_env(config.game, **({"render_mode": "rgb_array"} if playing and wants_images(config) else {}))

    def apply(self, master: TabularTeam, experience) -> None:
        apply_trials(master, [experience["transitions"]])

    def apply_batch(self, master: TabularTeam, experiences: list) -> None:
        apply_trials(master, [experience["transitions"] for experience in experiences])

    def publish(self, master: TabularTeam) -> dict:
        """The master's ``ModularAgent`` objects themselves, pickled by the runner (in-band, so a
        player's unpickled arrays are its own and writable): exact copies of the master, as a snapshot
        round trip is too, but ready to play without rebuilding the entry table."""
        return master.agents

    def player(self, config, env, shared) -> RecordingTeam:
        return RecordingTeam(env, config)

    def local(self, config, env, shared) -> ModularLocal:
        return ModularLocal(config, env)

    def trial_log(self, config) -> TrialLog:
        return ImageLog()

    def save(self, run_dir, config, learned: dict, shared) -> None:
        mas.save({"learners": learned, "trials": config.trials}, Path(run_dir) / TABLES)

    def load_learned(self, config, run_dir) -> tuple[dict, None]:
        if run_dir is None:
            raise ConfigError("modular: needs a run folder to evaluate (its tables.mas)")
        return read_snapshot(run_dir / TABLES)["learners"], None

    def play_evaluation(self, config, learned: dict, shared, *, trials: int, epsilon: float,
                        restrict: dict[str, list[int]], seed: int, views=None) -> dict:
        """Evaluation trials of ``learned``: tables frozen, gate running, modules restricted."""
        env = evaluation_env(config, views)
        try:
            team = TabularTeam(env, config.algo.learners, seed)
            team.load(learned)
            check_restrict(restrict, {name: agent.n_modules for name, agent in team.agents.items()})
            for name, ids in restrict.items():
                team.agents[name].restrict(ids)
            team.set_learning(False)
            team.rng = np.random.default_rng(np.random.SeedSequence((seed, EVAL_STREAM)))
            eps = {name: epsilon for name in team.agents}
            out, shots = [], []
            for k in tqdm(range(trials), desc="mas eval", unit="trial", disable=None, leave=False):
                shots.append(views(env) if views is not None else None)
                stats = team.play_episode(env, eval_episode_seed(seed, k), options={"trial": config.trials + k},
                                          epsilon=eps, views=shots[-1])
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
        return {"trials": out, "n_modules": n_modules, "views": shots}
