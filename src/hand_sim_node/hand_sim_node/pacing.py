"""Realtime pacing of the simulator's loop (ROS-free): absolute wall-clock deadlines.

Period ``n`` starts at the deadline ``t0 + n * period`` (``period = control_dt /
real_time_factor`` of wall time). Waiting is delegated to the caller's ``wait(timeout_ns)``
(which may return early, e.g. when a command arrives: the pacer then waits again until the
deadline). A period that starts more than one period late counts the whole periods it
missed and skips them, keeping the absolute schedule (no catching up in a burst).

Instrumentation (fixed memory, ``finger_ros.stats.Histogram``): each period's start
lateness against its deadline and the interval between consecutive period starts.
"""
from __future__ import annotations

import time
from typing import Callable

from finger_ros.stats import Histogram


class RealtimePacer:
    """``start()`` once, then ``wait_next(wait)`` before each period; see the module."""

    def __init__(self, period_ns: int, clock: Callable[[], int] = time.monotonic_ns):
        if period_ns < 1:
            raise ValueError(f'period must be >= 1 ns, got {period_ns!r}')
        self.period_ns = int(period_ns)
        self._clock = clock
        self.t0: int | None = None
        self._n = 0
        self._last_start: int | None = None
        self.periods = 0
        self.missed = 0
        self.lateness = Histogram()
        self.interval = Histogram()

    def start(self) -> int:
        """Fix ``t0`` (now, ns) and return it."""
        self.t0 = self._clock()
        self._n = 0
        return self.t0

    def wait_next(self, wait: Callable[[int], object]) -> tuple[int, int]:
        """Wait for the next period's deadline; returns (start time ns, periods missed just
        now). ``wait(timeout_ns)`` is called while the deadline is ahead."""
        if self.t0 is None:
            raise RuntimeError('RealtimePacer.start() was not called')
        period, clock = self.period_ns, self._clock
        self._n += 1
        deadline = self.t0 + self._n * period
        now = clock()
        while now < deadline:
            wait(deadline - now)
            now = clock()
        late = now - deadline
        missed = 0
        if late > period:
            missed = late // period
            self.missed += missed
            self._n += missed
        self.periods += 1
        self.lateness.add(late)
        if self._last_start is not None:
            self.interval.add(now - self._last_start)
        self._last_start = now
        return now, missed

    def stats(self) -> dict:
        total = self.periods + self.missed
        return {'period_ns': self.period_ns, 'periods': self.periods, 'missed_periods': self.missed,
                'missed_fraction': self.missed / total if self.periods else None,
                'start_lateness': self.lateness.summary(),
                'period_interval': self.interval.summary()}
