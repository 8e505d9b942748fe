"""Every registered game under torchrl's `PettingZooWrapper` (with `info_format="numeric"`): it builds,
groups the agents by team, passes `check_env_specs`, and a collector plays a random policy through it."""

from __future__ import annotations

import warnings

import pytest
from torchrl.collectors import Collector
from torchrl.envs import PettingZooWrapper
from torchrl.envs.utils import check_env_specs

import envs

GAME_NAMES = list(envs.VERSIONED)
# Short episodes, so that a few hundred frames cross several resets.
QUICK = {"pass3on1": {"passer_actions": "macro", "interceptor": "learning"}, "offense5on4": {}}


def wrap(name: str, seed: int = 0, **options) -> PettingZooWrapper:
    with warnings.catch_warnings():  # torchrl warns that it is tested on another PettingZoo version
        warnings.simplefilter("ignore", UserWarning)
        return PettingZooWrapper(env=envs.make(name, info_format="numeric", **options), seed=seed)


def teams(env) -> dict[str, list[str]]:
    out: dict[str, list[str]] = {}
    for agent in env.possible_agents:
        out.setdefault(agent.rsplit("_", 1)[0], []).append(agent)
    return out


@pytest.mark.parametrize("name", GAME_NAMES)
def test_wrapper_groups_agents_by_team_and_its_specs_check(name):
    env = wrap(name)
    game = env._env
    assert env.group_map == teams(game)
    for group, agents in env.group_map.items():
        action = env.full_action_spec[group, "action"]
        assert action.shape == (len(agents),) and action.n == game.action_space(agents[0]).n
        obs = env.observation_spec[group, "observation"]
        assert obs.shape == (len(agents), game.observation_space(agents[0]).shape[0])
        assert set(env.observation_spec[group, "info"].keys()) == set(game.reset(seed=0)[1][agents[0]])
    check_env_specs(env, seed=0)


@pytest.mark.parametrize("name", GAME_NAMES)
def test_collector_plays_a_random_policy_through_several_episodes(name):
    env = wrap(name, **QUICK[envs.family(name)])
    collector = Collector(env, None, frames_per_batch=100, total_frames=300)
    batches = ends = 0
    for batch in collector:
        batches += 1
        assert batch.batch_size == (100,)
        done = batch["next", "done"].squeeze(-1)
        ends += int(done.sum())
        for group in env.group_map:
            outcome = batch["next", group, "info", "outcome"]
            assert set(outcome[done].flatten().tolist()) <= {1.0, 2.0, 3.0}  # success, failure, draw
            assert not outcome[~done].any()  # 0 while the episode goes on
    collector.shutdown()
    assert batches == 3 and ends >= 3
