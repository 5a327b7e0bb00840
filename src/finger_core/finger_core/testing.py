"""Helpers for the packages' tests (ROS-free, no pytest needed to import)."""
from __future__ import annotations

from .errors import ConfigError


def refused_key(factory, **kwargs) -> str:
    """The ``key`` of the :class:`ConfigError` that ``factory(**kwargs)`` raises (e.g. a
    parameter dataclass refusing a value); AssertionError if it accepts the arguments."""
    try:
        factory(**kwargs)
    except ConfigError as exc:
        return exc.key
    raise AssertionError(f'{getattr(factory, "__name__", factory)}(**{kwargs!r}) was accepted')
