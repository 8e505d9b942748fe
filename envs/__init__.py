"""Simulated RoboCup MSL games (pymunk physics, PettingZoo parallel API). Knows nothing of learning.

`GAMES` maps a game's registry name to the module holding its `parallel_env(**options)`. Names are
versioned, `<family>_v<k>`: v0 is the hand-set simulator, bit for bit as it was; v1 plays by the same
rules with the simulator's free parameters as options with physical ranges (to be calibrated). The
bare family names are aliases of v0 (`ALIASES`), as old run folders' configs name them.
"""

import re

ALIASES = {"pass3on1": "pass3on1_v0", "offense5on4": "offense5on4_v0"}
VERSIONED = ("pass3on1_v0", "pass3on1_v1", "offense5on4_v0", "offense5on4_v1")
GAMES = {name: f"envs.{name}" for name in VERSIONED}
GAMES.update({alias: GAMES[name] for alias, name in ALIASES.items()})


def family(name: str) -> str:
    """The game a registered name plays, whatever its version: "pass3on1" or "offense5on4"."""
    if name not in GAMES:
        raise ValueError(f"unknown game {name!r}; registered games: {sorted(GAMES)}")
    return re.sub(r"_v\d+$", "", ALIASES.get(name, name))


def make(name: str, **options):
    """Build a registered game by name, e.g. ``make("pass3on1_v1", passer_actions="macro")``."""
    import importlib

    if name not in GAMES:
        raise ValueError(f"unknown game {name!r}; registered games: {sorted(GAMES)}")
    return importlib.import_module(GAMES[name]).parallel_env(**options)
