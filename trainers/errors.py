"""The one exception a user's mistake raises: ``mas`` prints ``error: <message>`` and exits 2 on it."""


class ConfigError(Exception):
    """A bad config, flag or file; the message starts with the offending key, flag or path."""
