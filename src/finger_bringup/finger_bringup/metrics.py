"""The metrics of the paper's experiments, defined once (used by tests and the report).

All take a ``TimeSeries`` (see ``timeseries.py``) and return plain floats/lists in SI units.

* free space (Figs. 10-12): joint error |θd - θe| per joint (θ1..θ3) at 0.5 s and at the end
  of the run (after settling);
* contact (Figs. 14-15): mean |Fd - Fe| per axis and of the norm, from 0.1 s after the first
  contact to the end;
* surface step (Fig. 17): overshoot per axis = peak |Fe - Fd| after the step over |Fd| of that
  axis, in %; settling time = time from the start of the step until |Fe - Fd| stays within 5%
  of |Fd| on every axis with a non-zero Fd;
* moving surface (Fig. 19): mean and max of the force-error norm, as for contact.
"""
from __future__ import annotations

import numpy as np

from .timeseries import TimeSeries

SETTLE_AFTER_CONTACT = 0.1  # s, start of the contact averaging window


def _index_at(ts: TimeSeries, t: float) -> int:
    return int(np.clip(np.searchsorted(ts['t'], t - 1e-12), 0, ts.n - 1))


def first_contact_time(ts: TimeSeries) -> float | None:
    idx = np.flatnonzero(ts['contact'] > 0.5)
    return float(ts['t'][idx[0]]) if idx.size else None


def free_space_metrics(ts: TimeSeries, t_check: float = 0.5) -> dict:
    err = np.abs(ts['theta_d'][:, :3] - ts['theta_e'][:, :3])
    i = _index_at(ts, t_check)
    i6 = _index_at(ts, 0.6)
    return {
        'joint_error_at_0.5s': err[i].tolist(),
        'joint_error_at_0.6s': err[i6].tolist(),
        'joint_error_final': err[-1].tolist(),
        'max_joint_error_at_0.6s': float(err[i6].max()),
    }


def contact_metrics(ts: TimeSeries, settle: float = SETTLE_AFTER_CONTACT, t_end: float | None = None) -> dict:
    tc = first_contact_time(ts)
    if tc is None:
        return {'first_contact_time': None, 'mean_abs_error': [np.nan] * 3, 'mean_error_norm': np.nan,
                'max_error_norm': np.nan}
    i0 = _index_at(ts, tc + settle)
    i1 = ts.n if t_end is None else _index_at(ts, t_end)
    e = ts['fd'][i0:i1] - ts['fe'][i0:i1]
    norm = np.linalg.norm(e, axis=1)
    return {
        'first_contact_time': tc,
        'mean_abs_error': np.mean(np.abs(e), axis=0).tolist(),
        'mean_error_norm': float(norm.mean()),
        'max_error_norm': float(norm.max()),
    }


def step_metrics(ts: TimeSeries, t_step: float, band: float = 0.05) -> dict:
    i0 = _index_at(ts, t_step)
    fd = ts['fd'][i0]
    e = ts['fe'][i0:] - ts['fd'][i0:]
    t = ts['t'][i0:] - ts['t'][i0]
    overshoot = []
    axes = [a for a in range(3) if abs(fd[a]) > 1e-9]
    for a in range(3):
        overshoot.append(float(np.max(np.abs(e[:, a])) / abs(fd[a]) * 100.0) if a in axes else float('nan'))
    outside = np.zeros(len(t), dtype=bool)
    for a in axes:
        outside |= np.abs(e[:, a]) > band * abs(fd[a])
    idx = np.flatnonzero(outside)
    if idx.size == 0:
        settling = 0.0
    elif idx[-1] == len(t) - 1:
        settling = float('inf')
    else:
        settling = float(t[idx[-1] + 1])
    return {'overshoot_percent': overshoot, 'settling_time': settling}


def moving_metrics(ts: TimeSeries) -> dict:
    c = contact_metrics(ts)
    return {'mean_error_norm': c['mean_error_norm'], 'max_error_norm': c['max_error_norm'],
            'first_contact_time': c['first_contact_time']}


def scenario_metrics(kind: str, ts: TimeSeries, **kw) -> dict:
    """Metrics for a scenario of ``kind`` in {'free_space', 'contact', 'step', 'moving'}."""
    if kind == 'free_space':
        return free_space_metrics(ts)
    if kind == 'contact':
        return contact_metrics(ts)
    if kind == 'step':
        out = contact_metrics(ts, t_end=kw['t_step'])
        out.update(step_metrics(ts, kw['t_step']))
        return out
    if kind == 'moving':
        return moving_metrics(ts)
    raise ValueError(f'unknown metrics kind {kind!r}')
