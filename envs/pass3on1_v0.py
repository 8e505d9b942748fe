"""Versioned entry point of the 3-on-1 passing game (see `envs.pass3on1` for its documentation)."""

from envs.pass3on1 import Pass3on1Env, Pass3on1Options, __doc__, parallel_env  # noqa: F401
