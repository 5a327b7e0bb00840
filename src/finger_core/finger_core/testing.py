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


#: A line of code for :func:`run_python`: fails naming the scipy modules imported so far.
ASSERT_NO_SCIPY = ('import sys; assert "scipy" not in sys.modules, '
                   'sorted(m for m in sys.modules if m.startswith("scipy"))\n')


def run_python(code: str, timeout: float = 120.0) -> str:
    """Run ``code`` in a fresh interpreter (this one's executable) and assert that it exits
    0, showing its stderr otherwise; returns its stdout."""
    import subprocess
    import sys
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=timeout)
    assert out.returncode == 0, out.stderr
    return out.stdout
