"""A gate learner made into an algorithm: setup, players, the master, per-trial logging, files, evaluation.

:func:`gate_algorithm` turns a :class:`~.learner.GateLearner` (its config class and constructor) into a
:class:`trainers.algorithm.Algorithm`: the driver loads (or pretrains) the behaviour modules once,
copies them into the run folder as ``modules.mas`` (a resumed run reuses that copy) and ships them to
every player once. A player plays trial k from env seed ``episode_seed(seed, k)`` with action noise from
``default_rng((seed, k, GATE_STREAM))`` (the trial's own stream, so who plays it does not matter) and
ships the record and the episode's decisions (and the trial's image, if it has one). The master learns
trial k's decisions (``learn_episode``: learning, then circulation) strictly in trial order. A learner
that ``learns_while_playing`` (the tabular gate) also learns each of its episodes in the player, so
with ``max_staleness=0`` any number of workers gives exactly the in-process run.

Logged per trial: outcome, passes, frames, steps, ``actions`` (per behaviour, the trial's count),
epsilon; TensorBoard also ``train/{success,failure,draw}_rate`` over the last ``algo.window`` trials,
``train/action_freq/<behaviour>`` (share of those trials' decisions), and every ``algo.image_every``
trials a top view of that episode (``train/episode``: 12 frames spread over the episode, tiled 4
across, as the paper's Fig. 14); and what the master's learner returns from ``learn_episode`` (the
neural gate: ``train/loss``, ``train/q_mean``, ``train/replay_size``), through ``apply``. ``tables.mas`` holds the team's learner, ``modules.mas`` the modules.
"""

from __future__ import annotations

import sys
import time
from collections import deque
from pathlib import Path
from typing import Optional

import numpy as np

import mas
from trainers.algorithm import Algorithm, Local, TrialLog, evaluation_env, read_snapshot
from trainers.algorithms.gate.behaviours import ACTIONS, load_or_pretrain, pretrain_key
from trainers.algorithms.gate.learner import LearnerFactory
from trainers.algorithms.gate.team import make_team, play
from trainers.errors import ConfigError
from trainers.evaluation import check_restrict
from trainers.games import make_env
from trainers.images import EpisodeFrames, log_episode_image
from trainers.seeding import episode_seed, eval_episode_seed

TABLES = "tables.mas"
MODULES = "modules.mas"
GATE_STREAM = 0x6A7E


def wants_images(config) -> bool:
    """Whether trials are rendered for ``train/episode`` (every ``image_every`` trials, TensorBoard on)."""
    return config.algo.image_every > 0 and config.logging.tensorboard


class GatePlayer(Local):
    """One team playing trials; with ``learn`` it learns each episode as it ends (and is then, in one
    process, its own master). ``play`` returns ``(k, record, {"decisions": [...], "image": HxWx3 uint8 |
    None})``, an image every ``image_every`` trials when ``images`` (its env renders ``rgb_array``)."""

    def __init__(self, config, env, snapshot: dict, factory: LearnerFactory, *, learn: bool, images: bool = False):
        self.config = config
        self.team = make_team(config.algo, env, snapshot, factory, seed=config.seed)
        self.learn = learn
        self.images = images

    def play(self, env, trial: int) -> tuple:
        algo = self.config.algo
        start = time.perf_counter()
        rng = np.random.default_rng((self.config.seed, trial, GATE_STREAM))
        frames = EpisodeFrames(env) if self.images and trial % algo.image_every == 0 else None
        decisions: list = []
        rec = play(env, self.team, episode_seed(self.config.seed, trial), rng, algo.epsilon, learn=self.learn,
                   frames=frames, decisions_out=decisions, trial=trial)
        rec = {"trial": trial, **rec, "epsilon": algo.epsilon, "wall_s": time.perf_counter() - start}
        return trial, rec, {"decisions": decisions, "image": frames.image() if frames else None}

    def export(self) -> dict:
        return self.team.learner.export()

    def load(self, tables: dict) -> None:
        self.team.learner.load(tables)


class GateTrialLog(TrialLog):
    """``train/{success,failure,draw}_rate`` and ``train/action_freq/<behaviour>`` over the last
    ``algo.window`` trials, and the ``train/episode`` image of a trial that has one."""

    def __init__(self, algo):
        self.recent: deque[str] = deque(maxlen=algo.window)
        self.recent_actions: deque[list[int]] = deque(maxlen=algo.window)
        # window sums kept as trials come and go (exact: ints): the driver logs every trial serially
        self._totals = [0] * len(ACTIONS)
        self._outcomes = dict.fromkeys(("success", "failure", "draw"), 0)

    def _push(self, outcome: str, actions: list[int]) -> None:
        if len(self.recent_actions) == self.recent_actions.maxlen:
            self._totals = [t - c for t, c in zip(self._totals, self.recent_actions[0])]
            self._outcomes[self.recent[0]] -= 1
        self.recent.append(outcome)
        self.recent_actions.append(actions)
        self._totals = [t + c for t, c in zip(self._totals, actions)]
        self._outcomes[outcome] += 1

    def log(self, logger, trial: int, record: dict, experience) -> None:
        self._push(record["outcome"], [record["actions"][n] for n in ACTIONS])
        log_episode_image(logger, trial, experience)
        if not logger.scalars_due:   # TensorBoard off, or not a log_every trial
            return
        for o in ("success", "failure", "draw"):
            logger.scalar(f"train/{o}_rate", self.rate(o), trial)
        total = max(1, sum(self._totals))
        for n, c in zip(ACTIONS, self._totals):
            logger.scalar(f"train/action_freq/{n}", c / total, trial)

    def rate(self, outcome: str) -> float:
        return self._outcomes[outcome] / max(1, len(self.recent))

    def state(self) -> dict:
        return {"recent": list(self.recent), "actions": [list(a) for a in self.recent_actions]}

    def restore(self, state) -> None:
        if state:
            for outcome, actions in zip(state["recent"], state["actions"]):
                self._push(outcome, list(actions))


class GateAlgorithm(Algorithm):
    """A gate learner over the pretrained behaviour modules, as an algorithm (module docstring)."""

    def __init__(self, name: str, config: type, factory: LearnerFactory, *, learns_while_playing: bool = True):
        self.name, self.config, self.factory = name, config, factory
        self.learns_while_playing = learns_while_playing

    def check(self, config) -> None:
        """The learner's own check of the config (``factory.check``), if it has one."""
        check = getattr(self.factory, "check", None)
        if check is not None:
            check(config)

    def setup(self, config, run_dir) -> dict:
        """The behaviour modules: the run folder's ``modules.mas`` when resuming, else the cache's
        (pretrained first if absent), copied into the run folder."""
        log = lambda m: print(m, file=sys.stderr)  # noqa: E731
        own = Path(run_dir) / MODULES
        if own.is_file():
            try:
                snap = mas.load(own)
            except mas.CorruptSnapshotError as err:
                raise ConfigError(f"{own}: {err}") from None
            if snap.get("key") != pretrain_key(config):
                raise ConfigError(f"{own}: modules of another pretrain config or feature version "
                                  f"(key {snap.get('key')}, this config's is {pretrain_key(config)})")
            log(f"gate: modules loaded from {own}")
            return snap
        snap, path, trained = load_or_pretrain(config, log=log)
        log(f"gate: modules {'pretrained into' if trained else 'loaded from'} {path}")
        mas.save(snap, own)
        return snap

    def make_env(self, config, *, playing: bool):
        return make_env(config.game, **({"render_mode": "rgb_array"} if playing and wants_images(config) else {}))

    def master(self, config, env, shared: dict) -> GatePlayer:
        return GatePlayer(config, env, shared, self.factory, learn=False)  # its learner is the master's

    def apply(self, master: GatePlayer, experience: dict) -> Optional[dict]:
        return master.team.learner.learn_episode(experience["decisions"])

    def publish(self, master: GatePlayer):
        """The learner's ``publish()`` (a neural gate: its online network alone), else its export."""
        learner = master.team.learner
        return learner.publish() if hasattr(learner, "publish") else learner.export()

    def player(self, config, env, shared: dict) -> GatePlayer:
        return GatePlayer(config, env, shared, self.factory, learn=self.learns_while_playing,
                          images=wants_images(config))

    def local(self, config, env, shared: dict) -> Optional[GatePlayer]:
        return self.player(config, env, shared) if self.learns_while_playing else None

    def trial_log(self, config) -> GateTrialLog:
        return GateTrialLog(config.algo)

    def save(self, run_dir, config, learned: dict, shared: dict) -> None:
        mas.save({"kind": "GateRun", "gate": learned, "modules_key": shared.get("key")}, Path(run_dir) / TABLES)

    def load_learned(self, config, run_dir) -> tuple[dict, dict]:
        if run_dir is None:
            raise ConfigError(f"{config.algo.name}: needs a run folder to evaluate (its modules and gate)")
        return read_snapshot(run_dir / TABLES)["gate"], read_snapshot(run_dir / MODULES)

    def play_evaluation(self, config, learned: dict, shared: dict, *, trials: int, epsilon: float,
                        restrict: dict, seed: int, views=None) -> dict:
        """The team learner ``learned`` over the modules ``shared``, no learning, ``epsilon``-greedy."""
        check_restrict(restrict, {})
        env = evaluation_env(config, views)
        try:
            try:
                team = make_team(config.algo, env, shared, self.factory, seed=config.seed)
            except ValueError as err:   # modules of an older feature version
                raise ConfigError(f"{MODULES}: {err}") from None
            try:
                team.learner.load(learned)
            except (ValueError, KeyError) as err:   # another learner's or another shape's file
                raise ConfigError(f"{TABLES}: not this run's gate ({err})") from None
            shots = [views(env) if views is not None else None for _ in range(trials)]
            out = eval_trials(env, team, trials, epsilon, seed, shots)
        finally:
            env.close()
        return {"trials": out, "views": shots}

    def evaluate(self, config, run_dir, **kwargs) -> dict:
        try:
            return super().evaluate(config, run_dir, **kwargs)
        except ConfigError as err:   # a file play_evaluation refused: name it in the run folder
            text = str(err)
            for name in (TABLES, MODULES):
                if text.startswith(f"{name}:") and run_dir is not None:
                    raise ConfigError(f"{Path(run_dir) / name}{text[len(name):]}") from None
            raise


def eval_trials(env, team, trials: int, epsilon: float, seed: int, views: list | None = None) -> list[dict]:
    """Evaluation trials 0..trials-1 of ``team`` (no learning): env seeds ``eval_episode_seed(seed, k)``,
    action noise from ``(seed, k, GATE_STREAM, 1)``; the records, each with its ``trial`` (``views[k]``, if
    given, takes trial k's top views)."""
    out = []
    for k in range(trials):
        rng = np.random.default_rng((seed, k, GATE_STREAM, 1))
        frames = views[k] if views else None
        out.append({"trial": k, **play(env, team, eval_episode_seed(seed, k), rng, epsilon, learn=False,
                                       frames=frames)})
    return out


def gate_algorithm(name: str, config: type, factory: LearnerFactory, *,
                   learns_while_playing: bool = True) -> GateAlgorithm:
    """The algorithm ``name`` of a gate learner: ``config`` its ``GateConfig`` subclass (``name:
    Literal[name]``), ``factory(algo_config, spec)`` its :class:`~.learner.GateLearner`;
    ``learns_while_playing``: players learn their own episodes as the master will (a learner whose
    learning is cheap and deterministic), else they act on the version they were given."""
    if config.model_fields["name"].default != name:
        raise ValueError(f"{config.__name__}.name must default to {name!r}")
    return GateAlgorithm(name, config, factory, learns_while_playing=learns_while_playing)
