"""Contract tests run on every registered game (VMAS-style: a new game is tested by being registered)."""

from __future__ import annotations

import importlib

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

import envs

GAME_NAMES = sorted(envs.GAMES)


def _module(name):
    return importlib.import_module(envs.GAMES[name])


def rollout(env, seed: int, steps: int):
    """Run `steps` decisions over as many episodes as needed; actions seeded from `seed`."""
    rng = np.random.default_rng(seed)
    trace = []
    obs, _ = env.reset(seed=seed)
    episode = 0
    for _ in range(steps):
        if not env.agents:
            episode += 1
            obs, _ = env.reset(seed=seed + 1000 * episode)
        actions = {a: int(rng.integers(env.action_space(a).n)) for a in env.agents}
        obs, rew, term, trunc, info = env.step(actions)
        first = env.possible_agents[0]
        trace.append((np.concatenate([obs[a] for a in sorted(obs)]), tuple(rew[a] for a in sorted(rew)),
                      info[first].get("outcome"), info[first]["frames"]))
    return trace


def test_every_registered_game_has_an_entry_point():
    assert set(GAME_NAMES) == {"pass3on1", "offense5on4"}
    for name in GAME_NAMES:
        assert callable(_module(name).parallel_env)
        assert _module(name).__doc__ and "Observation" in _module(name).__doc__


@pytest.mark.parametrize("name", GAME_NAMES)
def test_parallel_api(name):
    parallel_api_test(_module(name).parallel_env(), num_cycles=200)


@pytest.mark.parametrize("name", GAME_NAMES)
def test_same_seed_same_trajectory_for_500_steps(name):
    a = rollout(envs.make(name), seed=7, steps=500)
    b = rollout(envs.make(name), seed=7, steps=500)
    assert len(a) == len(b) == 500
    for (oa, ra, ua, fa), (ob, rb, ub, fb) in zip(a, b):
        np.testing.assert_array_equal(oa, ob)
        assert ra == rb and ua == ub and fa == fb
    c = rollout(envs.make(name), seed=8, steps=500)
    assert any(not np.array_equal(x[0], y[0]) for x, y in zip(a, c))


@pytest.mark.parametrize("name", GAME_NAMES)
def test_unknown_option_is_rejected_by_name(name):
    with pytest.raises(ValueError, match="no_such_option"):
        envs.make(name, no_such_option=3)


@pytest.mark.parametrize("name", GAME_NAMES)
def test_out_of_space_action_raises(name):
    env = envs.make(name)
    env.reset(seed=0)
    actions = {a: 0 for a in env.agents}
    agent = env.agents[0]
    for bad in (env.action_space(agent).n, -1, 0.5, "kick"):
        with pytest.raises(ValueError, match=agent):
            env.step({**actions, agent: bad})


@pytest.mark.parametrize("name", GAME_NAMES)
def test_rgb_array_render_is_uint8_top_view(name):
    env = envs.make(name, render_mode="rgb_array")
    env.reset(seed=1)
    env.step({a: 0 for a in env.agents})
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.shape[0] < frame.shape[1]  # field is wider than tall
    pixels = frame.reshape(-1, 3)
    for colour in ((230, 0, 200), (0, 200, 230), (40, 80, 255), (250, 220, 0)):  # magenta, cyan, blue, yellow
        assert (pixels == colour).all(axis=1).any(), colour
    assert envs.make(name).render() is None  # no render_mode: nothing drawn


@pytest.mark.parametrize("name", GAME_NAMES)
def test_rgb_array_frame_is_the_drawn_surface_and_the_callers(name):
    """The frame is the renderer's surface, row by row (pygame's surfarray reads it column by column), and the
    caller's to change without touching the next frame."""
    import pygame

    env = envs.make(name, render_mode="rgb_array")
    env.reset(seed=3)
    first = env.render()
    assert np.array_equal(first, pygame.surfarray.array3d(env._renderer.surface).transpose(1, 0, 2))
    env.step({a: 0 for a in env.agents})
    second = env.render()
    assert np.array_equal(second, pygame.surfarray.array3d(env._renderer.surface).transpose(1, 0, 2))
    first[:] = 0
    assert second.any() and first.flags.writeable and first.flags.c_contiguous


@pytest.mark.parametrize("name", GAME_NAMES)
def test_state_is_global_float32(name):
    env = envs.make(name)
    env.reset(seed=3)
    s = env.state()
    assert s.dtype == np.float32 and s.ndim == 1
    assert s.shape[0] == 6 * env.world.n_robots + 4


def test_agent_names_are_team_and_index():
    assert envs.make("pass3on1").possible_agents == ["passer_0", "interceptor_0"]
    assert envs.make("offense5on4").possible_agents == [f"offense_{i}" for i in range(5)] + [
        f"defense_{j}" for j in range(4)]
