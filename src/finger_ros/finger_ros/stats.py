"""Loop statistics with fixed memory: a duration histogram for the per-step timings that a
1 kHz process logs at exit (the simulator's step and wait times, the bench relays)."""
from __future__ import annotations

import math


class Histogram:
    """Durations (ns), fixed memory, O(1) add: 10 µs bins up to 10 ms, 1 ms bins up to 1 s,
    one overflow bin (a percentile that falls there is reported as the maximum)."""

    FINE_NS, FINE = 10_000, 1_000          # 0 .. 10 ms
    COARSE_NS, COARSE = 1_000_000, 990     # 10 ms .. 1 s

    def __init__(self):
        self.counts = [0] * (self.FINE + self.COARSE + 1)
        self.n = 0
        self.max_ns = 0
        self.sum_ns = 0

    def add(self, ns: int) -> None:
        if ns < 0:
            ns = 0
        if ns < 10_000_000:
            i = ns // 10_000
        else:
            i = 1_000 + (ns - 10_000_000) // 1_000_000
            if i > 1_990:
                i = 1_990
        self.counts[i] += 1
        self.n += 1
        self.sum_ns += ns
        if ns > self.max_ns:
            self.max_ns = ns

    def _upper_ns(self, i: int) -> int:
        if i < self.FINE:
            return (i + 1) * self.FINE_NS
        if i < self.FINE + self.COARSE:
            return self.FINE * self.FINE_NS + (i - self.FINE + 1) * self.COARSE_NS
        return self.max_ns

    def percentile(self, p: float) -> float | None:
        """Upper edge (ms) of the bin holding the p-th percentile; None if empty."""
        if not self.n:
            return None
        want = max(1, math.ceil(p / 100.0 * self.n))
        acc = 0
        for i, c in enumerate(self.counts):
            acc += c
            if acc >= want:
                return round(min(self._upper_ns(i), self.max_ns) / 1e6, 3)
        return round(self.max_ns / 1e6, 3)  # pragma: no cover

    def summary(self) -> dict:
        """``{'n', 'p50_ms', 'p99_ms', 'max_ms', 'mean_ms'}`` (None where empty)."""
        return {'n': self.n, 'p50_ms': self.percentile(50), 'p99_ms': self.percentile(99),
                'max_ms': round(self.max_ns / 1e6, 3),
                'mean_ms': round(self.sum_ns / self.n / 1e6, 4) if self.n else None}
