"""The one exception a user's mistake raises: ``mas`` prints ``error: <message>`` and exits 2 on it."""


class ConfigError(Exception):
    """A bad config, flag or file; the message starts with the offending key, flag or path."""


class RunError(Exception):
    """A run that cannot go on (its workers are gone, a worker cannot be built); ``mas`` prints
    ``error: <message>`` and exits 1. What the run had merged is checkpointed when the message says so."""
