"""Typed exceptions of the tendon-finger project, all under one base class."""


class FingerError(Exception):
    """Base class of every error raised by the project's ROS-free code."""


class ConfigError(FingerError, ValueError):
    """A configuration value is missing, mistyped or out of range.

    The message names the file (when known) and the key, e.g.
    ``config/scenarios/contact_10k.yaml: environment.stiffness: must be > 0, got -1``.
    """

    def __init__(self, key: str, reason: str, source: str | None = None):
        self.key = key
        self.reason = reason
        self.source = source
        where = f'{source}: ' if source else ''
        super().__init__(f'{where}{key}: {reason}')


class InputError(FingerError, ValueError):
    """A run-time input (an array from a topic or a caller) is malformed: NaN, Inf, wrong shape."""


class SimulationInstabilityError(FingerError, RuntimeError):
    """The physics diverged (MuJoCo bad-acceleration warning, NaN or Inf in the state)."""
