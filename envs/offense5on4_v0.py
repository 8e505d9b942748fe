"""Versioned entry point of the 5-on-4 game (see `envs.offense5on4` for its documentation)."""

from envs.offense5on4 import Offense5on4Env, Offense5on4Options, __doc__, parallel_env  # noqa: F401
