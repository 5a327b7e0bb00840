"""Shared plumbing of the force-control laws: input checks, units, force sign, params from YAML.

The law base class, the shared params fields and the contact gate: ``base``.

Conventions (docs/architecture.md, docs/deviations.md "Controller"):

* Every public input and output is SI: metres, newtons, seconds, shape (3,) in ``finger_base``.
* The laws run internally in a *controller length unit* ``u`` (``length_unit``: ``'mm'``,
  the paper's/ADAMS' unit, default; or ``'m'``), so that a YAML file can keep the paper's
  printed gains. Internal length = SI length / ``LENGTH_UNITS[length_unit]``.
* Force sign: ``Fd`` and ``Fe`` arrive as forces **on the fingertip by the environment**
  (``force_sign = -1``, the default) or as forces **applied by the fingertip** (``+1``).
  Every law acts on the *applied-force error* ``e = force_sign * (Fd - Fe)`` (3,) N, which
  is positive along an axis when the fingertip must push further along that axis.
* ``x = xe - xd`` (3,) u is the position error whose rate ``ẋ`` stands in for ``-ė / ke``
  (Eq. 11; sign discussed in docs/deviations.md).
"""
from __future__ import annotations

import dataclasses
import math
from typing import Mapping

import numpy as np
from finger_core.config import dataclass_from_dict
from finger_core.errors import ConfigError, InputError

#: metres per controller length unit
LENGTH_UNITS = {'mm': 1e-3, 'm': 1.0}
#: adaptation-gate modes: 'contact' adapts while in contact (hysteresis on |Fe|) or, if
#: ``rest_speed`` > 0, once the desired motion has come to rest after moving (|Ẋd| fell to
#: <= rest_speed after exceeding it: the approach is over); 'none' adapts all the time
#: (the paper, literally).
GATE_MODES = ('contact', 'none')
#: params fields that are per-axis diagonals (a scalar in YAML means the same on 3 axes)
DIAGONAL_KEYS = ('Md', 'Bd', 'Kd')


_isfinite = math.isfinite
_F64 = np.dtype(float)


def floats(value, n: int, name: str) -> tuple:
    """``value`` (shape (n,): an array, list or tuple of numbers) as a tuple of ``n`` finite
    Python floats; InputError naming ``name`` for another shape, a non-number or NaN/±Inf.

    The common cases (a float64 array of shape (n,), a list or tuple of n numbers) are
    converted without building an array; anything else goes through ``np.asarray``.
    """
    tv = type(value)
    out = None
    if tv is np.ndarray and value.shape == (n,) and value.dtype == _F64:
        out = tuple(value.tolist())
    elif (tv is tuple or tv is list) and len(value) == n:
        try:
            out = tuple(map(float, value))
        except (TypeError, ValueError):
            pass                            # let np.asarray name the problem
    if out is None:
        try:
            a = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f'{name}: not a numeric array: {value!r}') from None
        if a.shape != (n,):
            raise InputError(f'{name}: expected shape ({n},), got {a.shape}')
        out = tuple(a.tolist())
    # a finite sum means finite values; a non-finite one may be an overflow: check each
    if not _isfinite(sum(out)) and not all(map(_isfinite, out)):
        raise InputError(f'{name}: non-finite value in {list(out)}')
    return out


def vec3(value, name: str) -> tuple:
    """``value`` as 3 finite floats (a tuple, see ``floats``); InputError naming ``name``."""
    return floats(value, 3, name)


def check_dt(dt) -> float:
    """The control period as a float, > 0 and finite; InputError otherwise."""
    try:
        d = float(dt)
    except (TypeError, ValueError):
        raise InputError(f'dt: not a number: {dt!r}') from None
    if not (math.isfinite(d) and d > 0.0):
        raise InputError(f'dt: must be finite and > 0 s, got {dt!r}')
    return d


def diag3(value, key: str) -> tuple:
    """A diagonal gain given as a scalar or 3 values, as a tuple of 3 floats (ConfigError on bad)."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        value = (value,) * 3
    try:
        t = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise ConfigError(key, f'must be a number or 3 numbers, got {value!r}') from None
    if len(t) != 3:
        raise ConfigError(key, f'must be a number or 3 numbers, got {len(t)} values')
    return t


def require(cond: bool, key: str, reason: str, value) -> None:
    """Raise ConfigError(key, 'reason, got value') unless ``cond``."""
    if not cond:
        raise ConfigError(key, f'{reason}, got {value!r}')


def check_common(p) -> None:
    """Validate the fields every force-law params dataclass shares (units, sign, gate)."""
    require(p.length_unit in LENGTH_UNITS, 'length_unit', f'must be one of {sorted(LENGTH_UNITS)}',
            p.length_unit)
    require(p.force_sign in (-1, 1), 'force_sign', 'must be -1 (reaction, Fe on the fingertip) '
            'or +1 (force applied by the fingertip)', p.force_sign)
    if hasattr(p, 'gate'):
        require(p.gate in GATE_MODES, 'gate', f'must be one of {list(GATE_MODES)}', p.gate)
        for k in ('contact_on', 'contact_off', 'rest_speed'):
            v = getattr(p, k)
            require(math.isfinite(v) and v >= 0.0, k, 'must be finite and >= 0', v)
        require(p.contact_off <= p.contact_on, 'contact_off', f'must be <= contact_on '
                f'({p.contact_on} N)', p.contact_off)


def params_from_dict(cls, data: Mapping | None, source: str | None = None, prefix: str = '',
                     diagonal: tuple = ()):
    """Build the params dataclass ``cls`` from a YAML mapping.

    Unknown keys, wrong types and out-of-range values raise ConfigError naming the key
    (``prefix`` + field name) and ``source``. Fields listed in ``diagonal`` accept a scalar
    (expanded to the 3 axes) or 3 numbers.
    """
    data = dict(data or {})
    for k in diagonal:
        if k in data:
            try:
                data[k] = list(diag3(data[k], k))
            except ConfigError as exc:
                raise ConfigError(prefix + k, exc.reason, source) from None
    try:
        return dataclass_from_dict(cls, data, prefix.rstrip('.'), source)
    except ConfigError as exc:
        if source and exc.source is None:
            raise ConfigError(exc.key, exc.reason, source) from None
        raise


def params_to_dict(p) -> dict:
    """The params dataclass ``p`` as a plain dict (tuples as lists), e.g. for a run's metadata."""
    out = {}
    for f in dataclasses.fields(p):
        v = getattr(p, f.name)
        out[f.name] = list(v) if isinstance(v, tuple) else v
    return out
