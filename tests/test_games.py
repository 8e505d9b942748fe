"""Contract tests run on every registered game (VMAS-style: a new game is tested by being registered)."""

from __future__ import annotations

import importlib

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test, parallel_seed_test

import envs

GAME_NAMES = list(envs.VERSIONED)  # every version of every game (the bare names are aliases of v0)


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
    assert set(GAME_NAMES) == {"pass3on1_v0", "pass3on1_v1", "offense5on4_v0", "offense5on4_v1"}
    assert set(envs.GAMES) == set(GAME_NAMES) | {"pass3on1", "offense5on4"}
    for name in envs.GAMES:
        assert callable(_module(name).parallel_env)
        assert _module(name).__doc__ and "Observation" in _module(name).__doc__


def test_bare_names_are_v0_and_family_names_the_game():
    for family in ("pass3on1", "offense5on4"):
        assert envs.GAMES[family] == envs.GAMES[f"{family}_v0"] == f"envs.{family}_v0"
        assert type(envs.make(family)) is type(envs.make(f"{family}_v0"))
        for name in (family, f"{family}_v0", f"{family}_v1"):
            assert envs.family(name) == family
    assert type(envs.make("pass3on1_v1")) is not type(envs.make("pass3on1_v0"))
    with pytest.raises(ValueError, match="pass3on1_v9"):
        envs.family("pass3on1_v9")


@pytest.mark.parametrize("name", sorted(envs.GAMES))
def test_every_registered_name_is_a_game_a_config_can_name(name):
    from trainers.evaluation import opponent_labels
    from trainers.schema import GameConfig
    from trainers.games import make_env

    env = make_env(GameConfig(name=name))
    env.reset(seed=0)
    stats = type("Stats", (), {"actions": {}, "info": {"side": "left"}, "passes": 0})()
    labels = opponent_labels(name, env, stats, ["passer_0"])
    assert labels == ({"passer_0": "block_left"} if envs.family(name) == "pass3on1" else {})


@pytest.mark.parametrize("name", GAME_NAMES)
def test_parallel_api(name):
    parallel_api_test(_module(name).parallel_env(), num_cycles=200)


@pytest.mark.parametrize("name", GAME_NAMES)
def test_pettingzoo_seed_test(name):
    parallel_seed_test(lambda: envs.make(name))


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


@pytest.mark.parametrize("name", GAME_NAMES)
def test_agent_names_are_team_and_index(name):
    want = {"pass3on1": ["passer_0", "interceptor_0"],
            "offense5on4": [f"offense_{i}" for i in range(5)] + [f"defense_{j}" for j in range(4)]}
    assert envs.make(name).possible_agents == want[envs.family(name)]


def _check_numeric(full: dict, numeric: dict, codes: dict, keys: dict) -> None:
    for agent, info in numeric.items():
        assert set(info) == keys[agent] == set(full[agent]) | {"outcome"}, agent
        for key, value in info.items():
            want = full[agent].get(key)
            if key in codes:
                assert isinstance(value, int) and codes[key][value] == want, (agent, key, value, want)
            elif isinstance(want, list):
                assert value.dtype == np.int64 and value.tolist() == [int(a.rsplit("_", 1)[1]) for a in want]
            else:
                assert isinstance(value, (bool, int)) and value == want, (agent, key, value, want)


@pytest.mark.parametrize("name", GAME_NAMES)
def test_numeric_infos_keep_their_keys_hold_numbers_and_decode_to_the_full_ones(name):
    full, numeric = envs.make(name), envs.make(name, info_format="numeric")
    codes = numeric.INFO_CODES
    doc = " ".join(_module(name).__doc__.split())
    for key, values in codes.items():  # the codes the game's documentation gives, e.g. "2 failure"
        for code, value in enumerate(values):
            if value is not None:
                assert f"{code} {value}" in doc, (key, code, value)
    rng = np.random.default_rng(4)
    obs_f, info_f = full.reset(seed=4)
    obs_n, info_n = numeric.reset(seed=4)
    keys = {a: set(info) for a, info in info_n.items()}
    ends = 0
    for step in range(400):
        _check_numeric(info_f, info_n, codes, keys)
        assert all(obs_f[a].tobytes() == obs_n[a].tobytes() for a in obs_f)
        if not full.agents:
            ends += 1
            obs_f, info_f = full.reset(seed=step)
            obs_n, info_n = numeric.reset(seed=step)
            continue
        actions = {a: int(rng.integers(full.action_space(a).n)) for a in full.agents}
        obs_f, _, _, _, info_f = full.step(actions)
        obs_n, _, _, _, info_n = numeric.step(actions)
    assert ends >= 2
