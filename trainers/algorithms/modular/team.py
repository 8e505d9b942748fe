"""Wiring of the tabular learners (mas) to a game (envs): per-agent learners, one episode.

One `TabularTeam` holds, for every learning agent of a game, a `mas.Discretizer` (observation ->
state) and a `mas.ModularAgent` (modules + gate). `play_episode` runs one episode with it: the
agents act epsilon-greedily on their selected module, keep an action while their abstract state
does not change (up to `hold` env steps), observe each such semi-Markov transition with its summed
reward and its duration in simulated seconds, and (when learning) re-plan between episodes. Agents the
config does not list play action 0 (in these games: "follow the script").
"""

from __future__ import annotations

from dataclasses import dataclass, field
import time
from typing import Any

import numpy as np

from mas import Discretizer, ModularAgent
from mas._rng import restore, state_of
from mas.holding import Holder
from mas.modular_agent import exploration
from mas.play import KEEP, Play
from trainers.algorithms.modular.config import LearnerConfig


@dataclass
class EpisodeStats:
    outcome: str
    passes: int
    frames: int
    steps: int
    info: dict[str, Any]
    agents: dict[str, dict[str, Any]] = field(default_factory=dict)
    actions: dict[str, list[int]] = field(default_factory=dict)  # per learner: env steps per action
    learner_s: float = 0.0
    env_s: float = 0.0


class TabularTeam:
    """The learning agents of one game, each a Discretizer + ModularAgent."""

    def __init__(self, env, learners: dict[str, LearnerConfig], seed: int):
        self.configs = learners
        self.discretizers: dict[str, Discretizer] = {}
        self.agents: dict[str, ModularAgent] = {}
        for name, cfg in learners.items():
            if name not in env.possible_agents:
                raise ValueError(f"algo.learners.{name}: not an agent of this game "
                                 f"(agents: {list(env.possible_agents)})")
            try:
                disc = Discretizer(env.observation_names(name), [f.spec() for f in cfg.state])
            except ValueError as err:
                raise ValueError(f"algo.learners.{name}.state: {err}") from err
            self.discretizers[name] = disc
            self.agents[name] = ModularAgent(disc.n_states, env.action_space(name).n, **cfg.agent_kwargs())
        self._plays: dict[str, Play] = {}
        self.record = False             # keep each episode's observed transitions (last_transitions)
        self.last_transitions: dict[str, np.ndarray] | None = None
        # The action noise's generator. Episodes draw from a copy of its state (``mas._rng``); copying it
        # in or out is a round of Python calls, so a generator the team alone holds is copied in once and
        # brought up to date only when asked for (``rng``, ``rng_state``); one handed out or in is kept up
        # to date.
        # _rng_in_copy: the copy is the current state (the generator may be behind it).
        self._rng = np.random.default_rng(np.random.SeedSequence((seed, 0x7AB)))
        self._rng_state = np.zeros(6, dtype=np.uint64)
        self._rng_shared = self._rng_in_copy = False
        self.frame_dt = env.world.params.frame_dt

    @property
    def rng(self) -> np.random.Generator:
        """The action noise's generator, up to date; from now on kept up to date after every episode."""
        self._rng_sync()
        self._rng_shared = True
        return self._rng

    @rng.setter
    def rng(self, generator: np.random.Generator) -> None:
        """Draw from ``generator`` (the caller's: it is advanced after every episode)."""
        self.use_rng(generator)
        self._rng_shared = True

    def use_rng(self, generator: np.random.Generator) -> None:
        """Draw from ``generator`` from now on, the team's alone (e.g. a trial's own stream)."""
        self._rng, self._rng_shared, self._rng_in_copy = generator, False, False

    def rng_state(self) -> dict:
        """The generator's ``bit_generator.state``, up to date."""
        self._rng_sync()
        return self._rng.bit_generator.state

    def set_rng_state(self, state: dict) -> None:
        self._rng.bit_generator.state = state
        self._rng_in_copy = False

    def _rng_sync(self) -> None:
        """The generator up to date; the next episode copies it in again (whoever asked may draw from it)."""
        if self._rng_in_copy:
            restore(self._rng_state, self._rng)
            self._rng_in_copy = False

    def set_learning(self, learning: bool) -> None:
        for agent in self.agents.values():
            agent.learning = learning

    def export(self) -> dict[str, Any]:
        return {name: agent.export() for name, agent in self.agents.items()}

    def load(self, snapshot: dict[str, Any]) -> None:
        """Take over each learner from ``snapshot``: its ``export()``, or a ``ModularAgent`` itself (held as
        given: distributed training unpickles the master's live agents, a worker's private copies)."""
        for name in self.agents:
            if name not in snapshot:
                raise ValueError(f"tables have no learner {name!r} (have {sorted(snapshot)})")
            agent = snapshot[name]
            self.agents[name] = agent if isinstance(agent, ModularAgent) else ModularAgent.from_snapshot(agent)

    def play_episode(self, env, seed: int, options: dict | None = None,
                     epsilon: dict[str, float] | None = None, views=None) -> EpisodeStats:
        """One episode; learners observe (and learn, if learning) every transition; ``views`` (an
        ``EpisodeFrames``, if given) takes its top views.

        Per env step each learner's ``Play.step`` is one compiled call: it discretises and holds, and when
        the hold ends it learns the transition and picks the next action, drawing from this team's
        generator through its PCG64 state (``mas._rng``: the Generator's own draws)."""
        clock = time.perf_counter
        t0 = clock()
        obs, info = env.reset(seed=seed, options=options)
        env_s = clock() - t0
        if views is not None:
            views.start()
        if not self._rng_in_copy:
            state_of(self._rng, self._rng_state)
            self._rng_in_copy = True
        plays = []
        try:
            actions = dict.fromkeys(env.agents, 0)
            for name, agent in self.agents.items():
                cfg = self.configs[name]
                agent.new_episode(clear_window=cfg.clear_window_each_episode)
                play = self._play(name)
                fixed = None if epsilon is None else epsilon.get(name)
                play.explore_with(cfg.epsilon if fixed is None else fixed, cfg.epsilon_min if fixed is None else None,
                                  cfg.epsilon_halflife)
                actions[name] = play.open(self.discretizers[name](obs[name]))
                plays.append((name, play))
            frame_dt, first = self.frame_dt, env.possible_agents[0]
            frames = steps = 0
            while True:
                if views is not None:
                    views.label(", ".join(f"{name}: LM{play.selected}" for name, play in plays))
                t1 = clock()
                obs, rewards, terms, truncs, infos = env.step(actions)
                env_s += clock() - t1
                last = infos[first]
                frames += last["frames"]
                steps += 1
                tau = last["frames"] * frame_dt
                ended = not env.agents
                for name, play in plays:
                    action = play.step(obs[name], float(rewards[name]), tau, ended, bool(terms[name]))
                    if action < -1:
                        if action == KEEP:
                            continue   # same abstract state: keep the action going
                        action = play.resolve(action)   # (which may rebind play.step)
                    actions[name] = action
                if ended:
                    break
        finally:
            if views is not None:
                views.stop()
            for _, play in plays:
                play.close()
            if self._rng_shared:
                self._rng_sync()
        for name, agent in self.agents.items():
            if agent.learning:
                agent.end_episode()   # (learn_by="episode": the held transitions to the best-predicting module)
                agent.replan(self.configs[name].episode_backups)  # propagate the outcome between episodes
        self.last_transitions = {name: play.transitions() for name, play in plays} if self.record else None
        per_agent = {name: play.summary() for name, play in plays}
        acted = {name: play.holder.acted for name, play in plays}
        learner_s = clock() - t0 - env_s   # the per-episode statistics above count as the learner's
        return EpisodeStats(outcome=last["outcome"], passes=int(last.get("passes", 0)), frames=frames, steps=steps,
                            info=last, agents=per_agent, actions=acted, learner_s=learner_s, env_s=env_s)

    def _play(self, name: str) -> Play:
        """The learner's ``Play`` (made again when its agent was replaced, e.g. by ``load``)."""
        play = self._plays.get(name)
        if play is None or play.agent is not self.agents[name]:
            agent = self.agents[name]
            play = self._plays[name] = Play(agent, Holder(self.discretizers[name], agent.n_actions,
                                                          self.configs[name].hold),
                                            exploration(0.0), self._rng_state)
        return play
