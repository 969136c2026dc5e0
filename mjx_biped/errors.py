"""Errors that name the problem: bad config keys, shapes, files."""


class BipedError(ValueError):
    """Base class for user-facing errors (the CLI prints them and exits 2)."""


class ConfigError(BipedError):
    """A config key, type or value is wrong; the message names the key."""


class ShapeError(BipedError):
    """An array has the wrong shape; the message names the array and both shapes."""


class LogError(BipedError):
    """A log or checkpoint file is missing, truncated or not ours."""
