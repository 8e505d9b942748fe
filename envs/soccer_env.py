"""What the soccer games share: PettingZoo `ParallelEnv` plumbing, spaces, seeding, rendering."""

from __future__ import annotations

import functools

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv

from envs.render import FieldRenderer
from envs.world import World

OUTCOMES = ("success", "failure", "draw")
INFO_FORMATS = ("full", "numeric")


class SoccerParallelEnv(ParallelEnv):
    """Base of the games. Subclasses set `possible_agents`, `_obs_size`, `_n_actions`, `world`, `colours`
    and implement `_reset_scene(options)`, `_observe(agent)`, `_info(agent)` and `_advance(actions) ->
    (rewards, done, truncated)`.

    Infos come in two formats (the games' `info_format` option): "full", what `_info` returns (text
    values: outcome, side, event, role, agent names); "numeric", every value a number, bool or
    fixed-shape int64 array under the same keys at reset and at every step, as torchrl's
    `PettingZooWrapper` needs: a text value becomes its index in `INFO_CODES[key]` (outcome 0 while the
    episode goes on), a list of agent names the agents' indices (`offense_3` -> 3)."""

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 30}
    OBS_NAMES: dict[str, tuple[str, ...]] = {}  # per agent: the name of every observation entry
    # Per info key with text values: the values in code order (code = index), for the numeric format.
    INFO_CODES: dict[str, tuple] = {"outcome": (None,) + OUTCOMES}
    world: World
    colours: list[tuple[int, int, int]]

    def __init__(self, render_mode: str | None = None, info_format: str = "full"):
        if render_mode not in (None, "rgb_array", "human"):
            raise ValueError(f"render_mode {render_mode!r} is not one of None, 'rgb_array', 'human'")
        if info_format not in INFO_FORMATS:
            raise ValueError(f"info_format {info_format!r} is not one of {list(INFO_FORMATS)}")
        self.render_mode = render_mode
        self._infos_of = self._info if info_format == "full" else self._numeric_info
        self._renderer: FieldRenderer | None = None
        self._np_random, _ = seeding.np_random(None)
        self.agents: list[str] = []

    # ----------------------------------------------------------------------------- spaces
    @functools.lru_cache(maxsize=None)
    def observation_space(self, agent: str) -> spaces.Box:
        n = self._obs_size[agent]
        return spaces.Box(-np.inf, np.inf, shape=(n,), dtype=np.float32)

    @functools.lru_cache(maxsize=None)
    def action_space(self, agent: str) -> spaces.Discrete:
        return spaces.Discrete(self._n_actions[agent])

    def observation_names(self, agent: str) -> tuple[str, ...]:
        """Names of the entries of `agent`'s observation vector, index by index."""
        return self.OBS_NAMES[agent]

    def _check_actions(self, actions: dict) -> dict[str, int]:
        checked = {}
        for agent in self.agents:
            if agent not in actions:
                raise ValueError(f"missing action for agent {agent!r}")
            a = actions[agent]
            if isinstance(a, np.ndarray) and a.shape == ():
                a = a.item()
            if isinstance(a, (bool, np.bool_)) or not isinstance(a, (int, np.integer)) \
                    or not self.action_space(agent).contains(int(a)):
                raise ValueError(f"invalid action {a!r} for agent {agent!r}: not in {self.action_space(agent)}")
            checked[agent] = int(a)
        extra = set(actions) - set(self.agents)
        if extra:
            raise ValueError(f"actions for agents that are not live: {sorted(extra)}")
        return checked

    def _numeric_info(self, agent: str) -> dict:
        """`_info(agent)` in the numeric format (see the class docstring)."""
        out = {"outcome": 0}
        codes = self.INFO_CODES
        for key, value in self._info(agent).items():
            if key in codes:
                value = codes[key].index(value)
            elif isinstance(value, list):
                value = np.array([int(name.rsplit("_", 1)[1]) for name in value], dtype=np.int64)
            out[key] = value
        return out

    # ------------------------------------------------------------------------------ API
    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            self._np_random, _ = seeding.np_random(seed)
        self.agents = list(self.possible_agents)
        self._reset_scene(options or {})
        observations = self._observe_all()
        infos = {a: self._infos_of(a) for a in self.agents}
        return observations, infos

    def step(self, actions: dict):
        if not self.agents:
            raise RuntimeError("step() called on a finished episode: call reset() first")
        checked = self._check_actions(actions)
        rewards, terminated, truncated = self._advance(checked)
        observations = self._observe_all()
        terms = {a: terminated for a in self.agents}
        truncs = {a: truncated and not terminated for a in self.agents}
        infos = {a: self._infos_of(a) for a in self.agents}
        if self.render_mode == "human":
            self.render()
        if terminated or truncated:
            self.agents = []
        return observations, rewards, terms, truncs, infos

    def _observe_all(self) -> dict[str, np.ndarray]:
        """Every live agent's observation (a game may compute them all at once)."""
        return {a: self._observe(a) for a in self.agents}

    def state(self) -> np.ndarray:
        return self.world.state_vector()

    def render(self):
        if self.render_mode is None:
            return None
        if self._renderer is None:
            self._renderer = FieldRenderer(self.world.field, human=self.render_mode == "human")
        w = self.world
        robots = [(float(w.pos[i, 0]), float(w.pos[i, 1]), float(w.angle[i]), self.colours[i])
                  for i in range(w.n_robots)]
        return self._renderer.frame(robots, tuple(map(float, w.ball_pos)), w.params.robot_radius,
                                    w.params.ball_radius, caption=self._caption())

    def _caption(self) -> str:
        return f"t={self.world.time:5.1f}s"

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
