"""Simulated RoboCup MSL games (pymunk physics, PettingZoo parallel API). Knows nothing of learning.

`GAMES` maps a game's registry name to the module holding its versioned `parallel_env(**options)`.
"""

GAMES = {
    "pass3on1": "envs.pass3on1_v0",
    "offense5on4": "envs.offense5on4_v0",
}


def make(name: str, **options):
    """Build a registered game by name, e.g. ``make("pass3on1", passer_actions="macro")``."""
    import importlib

    if name not in GAMES:
        raise ValueError(f"unknown game {name!r}; registered games: {sorted(GAMES)}")
    return importlib.import_module(GAMES[name]).parallel_env(**options)
