"""A generic episode loop over a PettingZoo ``ParallelEnv``.

The games put the episode's result in every agent's ``infos``: ``outcome`` (success | failure | draw,
from the passer's / offence's side) at the end, ``passes`` (passes so far) and ``frames`` (physics frames
the step advanced; semi-Markov games advance many per decision).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

Policy = Callable[[dict[str, Any], dict[str, dict]], dict[str, Any]]
"""``policy(observations, infos) -> actions``: one action for every agent in ``observations``."""


@dataclass
class EpisodeResult:
    outcome: str
    passes: int
    frames: int
    steps: int
    returns: dict[str, float] = field(default_factory=dict)

    def record(self) -> dict[str, Any]:
        """The deterministic fields of a ``metrics.jsonl`` line (without ``trial``)."""
        return {"outcome": self.outcome, "passes": self.passes, "frames": self.frames,
                "steps": self.steps, "returns": self.returns}


def run_episode(env, policy: Policy, seed: int, max_steps: int = 1_000_000, views=None) -> EpisodeResult:
    """Play one episode from ``env.reset(seed=seed)`` until every agent is terminated or truncated
    (``views``, an ``EpisodeFrames``, takes its top views)."""
    observations, infos = env.reset(seed=seed)
    if views is not None:
        views.start()
    returns = {agent: 0.0 for agent in env.agents}
    frames = steps = 0
    last_info: dict[str, Any] = {}
    while env.agents:
        if steps >= max_steps:
            raise RuntimeError(f"episode (seed {seed}) did not end within {max_steps} steps")
        live = {agent: observations[agent] for agent in env.agents}
        observations, rewards, _, _, infos = env.step(policy(live, infos))
        steps += 1
        for agent, reward in rewards.items():
            returns[agent] = returns.get(agent, 0.0) + float(reward)
        if infos:
            last_info = next(iter(infos.values()))
            frames += int(last_info.get("frames", 1))
    if views is not None:
        views.stop()
    if last_info.get("outcome") is None:
        raise RuntimeError(f"episode (seed {seed}) ended without infos[agent]['outcome']")
    return EpisodeResult(outcome=str(last_info["outcome"]), passes=int(last_info.get("passes", 0)),
                         frames=frames, steps=steps, returns=returns)


class RandomPolicy:
    """Uniformly random actions from ``env.action_space(agent)`` (honouring ``infos[agent]["action_mask"]``).

    Seeded per episode: agent i's space is seeded from ``SeedSequence((seed, episode, i))``.
    """

    def __init__(self, env, seed: int, episode: int):
        self.spaces = {agent: env.action_space(agent) for agent in env.possible_agents}
        children = np.random.SeedSequence((seed, episode)).spawn(len(self.spaces))
        for space, child in zip(self.spaces.values(), children):
            space.seed(int(child.generate_state(1)[0]))

    def __call__(self, observations: dict[str, Any], infos: dict[str, dict]) -> dict[str, Any]:
        actions = {}
        for agent in observations:
            mask = infos.get(agent, {}).get("action_mask")
            actions[agent] = self.spaces[agent].sample(mask) if mask is not None else self.spaces[agent].sample()
        return actions
