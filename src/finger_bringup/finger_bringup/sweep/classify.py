"""Classification of one sweep point: converged, limit cycle or diverged (docs/results.md).

Window: the *tail*, the last ``TAIL`` = 0.2 s of the run, but never earlier than 0.1 s
after first contact. On it, with e = |Fd - Fe| (N) and Fe the measured force (3,) N:

* **diverged**: the simulation raised (MuJoCo's bad-acceleration warning or any other
  instability, a non-finite state: ``SimulationInstabilityError``), or a tendon is slack
  (tension <= ``tendons.slack_threshold``) or at its capacity (``tendons.max_tension``)
  anywhere in the tail, or the tail's mean e exceeds ``max(|Fd|, 1 N)`` (contact lost or
  the force doubled); and, without waiting for the tail, a run whose tendons were slack or
  at capacity for 50 ms in total (``point.ABORT_AFTER``) is stopped there as diverged;
* **limit cycle**: not diverged, the oscillation amplitude A = max over axes of
  (max - min)/2 of Fe on the tail, after removing each axis' least-squares straight line
  (a slow drift toward Fd is convergence, not oscillation), is at least ``LC_AMPLITUDE`` = 0.05 N, and it does not
  decay: A over the tail's second half >= ``LC_DECAY`` = 0.5 × A over its first half;
* **converged**: the rest (a steady offset, e.g. classical impedance's, is converged: the
  accuracy is the separate ``tail_error``).
"""
from __future__ import annotations

import math

import numpy as np

CONVERGED, LIMIT_CYCLE, DIVERGED, ERROR = 'converged', 'limit cycle', 'diverged', 'error'
CLASSES = (CONVERGED, LIMIT_CYCLE, DIVERGED)
TAIL = 0.2
SETTLE = 0.1
LC_AMPLITUDE = 0.05
LC_DECAY = 0.5


def _amplitude(fe: np.ndarray) -> float:
    """max over axes of (max - min)/2 of fe (n, 3) after removing its least-squares line."""
    if len(fe) < 3:
        return 0.0
    x = np.arange(len(fe), dtype=float)
    x -= x.mean()
    slope = (x @ (fe - fe.mean(axis=0))) / (x @ x)
    res = fe - fe.mean(axis=0) - np.outer(x, slope)
    return float(np.max((res.max(axis=0) - res.min(axis=0)) / 2.0))


def classify(t, fd, fe, tension, contact, slack_threshold: float, max_tension: float) -> dict:
    """Class and figures of one run from its columns: t (N,) s, fd, fe (N, 3) N, tension (N, 4) N,
    contact (N,) 0/1. Returns ``{'class', 'reason', 'tail_error', 'amplitude'}``."""
    t, fd, fe, tension = (np.asarray(a, dtype=float) for a in (t, fd, fe, tension))
    if not (np.all(np.isfinite(fe)) and np.all(np.isfinite(tension))):
        return {'class': DIVERGED, 'reason': 'non-finite force or tension', 'tail_error': math.nan,
                'amplitude': math.nan}
    start = t[-1] - TAIL
    hit = np.flatnonzero(np.asarray(contact) > 0.5)
    if len(hit):
        start = max(start, t[hit[0]] + SETTLE)
    w = t >= start - 1e-12
    if w.sum() < 4:
        w = t >= t[-1] - TAIL
    err = np.linalg.norm(fd[w] - fe[w], axis=1)
    tail_error = float(err.mean())
    amp = _amplitude(fe[w])
    half = np.flatnonzero(w)
    mid = half[len(half) // 2]
    early, late = _amplitude(fe[half[0]:mid]), _amplitude(fe[mid:half[-1] + 1])
    out = {'tail_error': tail_error, 'amplitude': amp}
    ten = tension[w]
    if np.any(ten <= slack_threshold):
        return {**out, 'class': DIVERGED, 'reason': f'tendon slack (min {ten.min():.3g} N)'}
    if np.any(ten >= max_tension - 1e-9):
        return {**out, 'class': DIVERGED, 'reason': f'tendon at capacity ({max_tension:g} N)'}
    bound = max(float(np.linalg.norm(fd[-1])), 1.0)
    if tail_error > bound:
        return {**out, 'class': DIVERGED, 'reason': f'tail error {tail_error:.3g} N > {bound:.3g} N'}
    if amp >= LC_AMPLITUDE and late >= LC_DECAY * early:
        return {**out, 'class': LIMIT_CYCLE, 'reason': f'sustained oscillation, amplitude {amp:.3g} N'}
    return {**out, 'class': CONVERGED, 'reason': ''}
