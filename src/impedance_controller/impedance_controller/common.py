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
from typing import Mapping

from finger_core.config import dataclass_from_dict
from finger_core.errors import ConfigError
from finger_core.validation import check_fields, finite_floats

#: metres per controller length unit
LENGTH_UNITS = {'mm': 1e-3, 'm': 1.0}
#: adaptation-gate modes: 'contact' adapts while in contact (hysteresis on |Fe|) or, if
#: ``rest_speed`` > 0, once the desired motion has come to rest after moving (|Ẋd| fell to
#: <= rest_speed after exceeding it: the approach is over); 'none' adapts all the time
#: (the paper, literally).
GATE_MODES = ('contact', 'none')
#: params fields that are per-axis diagonals (a scalar in YAML means the same on 3 axes)
DIAGONAL_KEYS = ('Md', 'Bd', 'Kd')


_ZERO3 = (0.0, 0.0, 0.0)


def vec3(value, name: str) -> tuple:
    """``value`` as 3 finite floats (a tuple, ``finger_core.validation.finite_floats``);
    InputError naming ``name``."""
    return finite_floats(value, 3, name)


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


#: field constraints (``finger_core.validation.param``) of the fields the laws share
LENGTH_UNIT = {'description': "controller length unit u: 'mm' (the paper's) or 'm'",
               'choices': tuple(LENGTH_UNITS)}
FORCE_SIGN = {'description': '-1: Fd, Fe are forces on the fingertip (reaction); +1: applied by it',
              'choices': (-1, 1)}
GATE = {'description': "adaptation gate: 'contact' (hysteresis on |Fe|, or at rest) or 'none'",
        'choices': GATE_MODES}
CONTACT_ON = {'description': '|Fe| (N) above which the gate is in contact', 'range': (0.0, None)}
CONTACT_OFF = {'description': '|Fe| (N) below which the gate is out of contact (<= contact_on)',
               'range': (0.0, None)}
REST_SPEED = {'description': '|dXd/dt| (m/s) at or below which the desired motion is at rest '
                             '(0: off)', 'range': (0.0, None)}
#: a finite gain >= 0
NONNEGATIVE = {'range': (0.0, None)}


def check_params(p, diagonal: tuple = ()) -> None:
    """``__post_init__`` of a force-law params dataclass: the ``diagonal`` fields given as a
    scalar are expanded to 3 axes, then every field is checked against its metadata
    (``finger_core.validation.check_fields``) and the cross-field rules are applied."""
    for key in diagonal:
        object.__setattr__(p, key, diag3(getattr(p, key), key))
    check_fields(p)
    if hasattr(p, 'gate'):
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

