"""Shared plumbing of the force-control laws: input checks, units, force sign, contact gate.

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


def vec3(value, name: str) -> np.ndarray:
    """``value`` as a finite float array of shape (3,); InputError naming ``name`` otherwise."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f'{name}: not a numeric array: {value!r}') from None
    if a.shape != (3,):
        raise InputError(f'{name}: expected shape (3,), got {a.shape}')
    if not np.all(np.isfinite(a)):
        raise InputError(f'{name}: non-finite value in {a.tolist()}')
    return a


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


class ContactGate:
    """Contact detection with hysteresis on the measured force norm |Fe| (N).

    In contact once |Fe| > ``on``; out of contact once |Fe| < ``off`` (``off <= on``).
    """

    def __init__(self, on: float, off: float):
        self.on, self.off = float(on), float(off)
        self.active = False

    def reset(self) -> None:
        self.active = False

    def update(self, fe: np.ndarray) -> bool:
        n = math.sqrt(float(fe[0]) ** 2 + float(fe[1]) ** 2 + float(fe[2]) ** 2)
        if self.active:
            self.active = not (n < self.off)
        else:
            self.active = n > self.on
        return self.active


class ForceController:
    """Common interface of every force-tracking law (see ``controller.make_force_controller``).

    Subclasses implement ``_step(e, x, xdot, dt, active) -> offset`` in controller units and
    ``_state() -> dict``. This class does the SI/unit conversion, the force sign, the input
    validation and the contact gate, so every law sees the same signals:

    * ``e = force_sign * (Fd - Fe)`` (3,) N, applied-force error;
    * ``x = (xe - xd) / u`` (3,) u and ``xdot = (ẋe - ẋd) / u`` (3,) u/s;
    * ``active`` (bool): adaptation enabled. ``gate='contact'``: in contact (hysteresis on
      |Fe|: on above ``contact_on``, off below ``contact_off`` N) or the desired motion has
      come to rest after moving (|Ẋd| <= ``rest_speed`` m/s after having exceeded it; 0
      disables this); ``gate='none'``: always.

    Output: ``xr = xd + u * offset`` (3,) m.
    """

    name = 'base'

    def __init__(self, params):
        self.params = params
        self._u = LENGTH_UNITS[params.length_unit]
        self._sign = float(params.force_sign)
        gate = getattr(params, 'gate', 'none')
        self._gate = None if gate == 'none' else ContactGate(params.contact_on, params.contact_off)
        self._rest = getattr(params, 'rest_speed', 0.0)
        self._last = {}
        self.reset()

    def set_params(self, params) -> None:
        """New gains while running, keeping the internal state (integrators, filter, gate).

        ``params`` must be of the same params class; a change of ``length_unit`` or
        ``force_sign`` changes the meaning of the states, so it resets them instead.
        """
        if type(params) is not type(self.params):
            raise ConfigError('params', f'{self.name} needs {type(self.params).__name__}, '
                              f'got {type(params).__name__}')
        old = self.params
        self.params = params
        self._u = LENGTH_UNITS[params.length_unit]
        self._sign = float(params.force_sign)
        if self._gate is not None and getattr(params, 'gate', 'none') != 'none':
            self._gate.on, self._gate.off = float(params.contact_on), float(params.contact_off)
        else:
            gate = getattr(params, 'gate', 'none')
            self._gate = None if gate == 'none' else ContactGate(params.contact_on, params.contact_off)
        self._rest = getattr(params, 'rest_speed', 0.0)
        if (params.length_unit, params.force_sign) != (old.length_unit, old.force_sign):
            self._set_params(params)
            self.reset()
        else:
            self._set_params(params)

    def reset(self) -> None:
        """Back to the initial state (integrators, filters, contact gate)."""
        if self._gate is not None:
            self._gate.reset()
        self._moved = False
        self._last = {'e': np.zeros(3), 'offset': np.zeros(3), 'contact': np.zeros(1),
                      'active': np.zeros(1)}
        self._reset()

    def step(self, fd, fe, xd, xe, xd_dot, xe_dot, dt) -> np.ndarray:
        """One control period: reference position ``xr`` (3,) m.

        ``fd``, ``fe`` (3,) N (sign per ``force_sign``); ``xd``, ``xe`` (3,) m desired and
        measured fingertip position; ``xd_dot``, ``xe_dot`` (3,) m/s; ``dt`` s. Malformed or
        non-finite input raises ``finger_core.errors.InputError`` and leaves the state unchanged.
        """
        fd = vec3(fd, 'fd')
        fe = vec3(fe, 'fe')
        xd = vec3(xd, 'xd')
        xe = vec3(xe, 'xe')
        xd_dot = vec3(xd_dot, 'xd_dot')
        xe_dot = vec3(xe_dot, 'xe_dot')
        dt = check_dt(dt)
        e = self._sign * (fd - fe)
        inv_u = 1.0 / self._u
        x = (xe - xd) * inv_u
        xdot = (xe_dot - xd_dot) * inv_u
        if self._gate is None:
            contact = active = True
        else:
            contact = self._gate.update(fe)
            active = contact
            if self._rest > 0.0:
                moving = math.sqrt(float(xd_dot @ xd_dot)) > self._rest
                self._moved = self._moved or moving
                active = contact or (self._moved and not moving)
        offset = self._step(e, x, xdot, dt, active)
        self._last = {'e': e, 'offset': offset * self._u, 'contact': np.array([float(contact)]),
                      'active': np.array([float(active)])}
        return xd + offset * self._u

    def state(self) -> dict:
        """Monitoring signals, SI: ``e`` (3,) N applied-force error, ``offset`` (3,) m = xr - xd,
        ``contact`` (1,) 0/1 gate on |Fe|, ``active`` (1,) 0/1 adaptation enabled, plus the
        law's own internal states (see the subclass)."""
        out = dict(self._last)
        out.update(self._state())
        return {k: np.array(v, dtype=float) for k, v in out.items()}

    # -- to implement --------------------------------------------------------------------
    def _reset(self) -> None:
        raise NotImplementedError

    def _step(self, e, x, xdot, dt, active) -> np.ndarray:
        raise NotImplementedError

    def _state(self) -> dict:
        return {}

    def _set_params(self, params) -> None:
        """Adopt ``params`` (already in ``self.params``) keeping the state; default: rebuild."""
        self._reset()
