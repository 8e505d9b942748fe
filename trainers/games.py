"""The games a config can name, and how a trainer builds one.

A game ``NAME`` is the PettingZoo ``ParallelEnv`` that ``envs.GAMES[NAME]`` makes: a versioned name
(``pass3on1_v1``, ``offense5on4_v0``, ...) or a bare family name, an alias of v0. Code that branches on
the game asks ``envs.family(NAME)`` (``pass3on1`` or ``offense5on4``).
The env validates its own options and raises ``ValueError`` naming a bad one; :func:`check_game`
turns that into a :class:`~trainers.errors.ConfigError` so ``mas train`` can exit 2 before it makes a
run folder.
"""

from __future__ import annotations

import importlib
from contextlib import contextmanager
from typing import Any, Literal

from envs import GAMES as GAME_MODULES  # the games' own registry: name -> module of parallel_env
from trainers.errors import ConfigError

GameName = Literal[tuple(GAME_MODULES)]  # type: ignore[valid-type]
"""Names of the registered games (the ``game.name`` of a config)."""


_recorders: list = []


def make_env(game, **extra: Any):
    """Build the ``ParallelEnv`` of ``game`` (a ``GameConfig``) from ``game.options`` (``extra``, e.g.
    ``render_mode``, wins).

    Inside a :func:`recording` block the env renders off-screen and hands frames to the recorder."""
    module = importlib.import_module(GAME_MODULES[game.name])
    if _recorders:
        extra = {**extra, "render_mode": "rgb_array"}
    env = module.parallel_env(**{**game.options, **extra})
    if _recorders:
        _recorders[-1].attach(env)
    return env


@contextmanager
def recording(recorder):
    """Envs made by :func:`make_env` in this block call ``recorder.attach(env)`` (see trainers.watch)."""
    _recorders.append(recorder)
    try:
        yield recorder
    finally:
        _recorders.pop()


def check_game(game, seed: int) -> None:
    """Build and reset the env once; a bad option becomes a ``ConfigError`` naming ``game.options``."""
    try:
        env = make_env(game)
    except (ValueError, TypeError) as err:
        raise ConfigError(f"game.options: {err}") from err
    try:
        env.reset(seed=seed)
    except ValueError as err:
        raise ConfigError(f"game.options: {err}") from err
    finally:
        env.close()
