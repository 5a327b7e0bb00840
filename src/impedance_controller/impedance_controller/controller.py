"""One entry point for every force-tracking law, so a scenario swaps laws with one YAML key.

    ctrl = make_force_controller('adaptive', {'sigma2': 0.0005}, source='config/x.yaml')
    ctrl.reset()
    xr = ctrl.step(fd, fe, xd, xe, xd_dot, xe_dot, dt)    # all (3,) SI arrays, dt in s
    ctrl.state()                                         # dict[str, np.ndarray], SI

Laws: every name of ``registry.registered_laws()``: the built-in 'adaptive' (the paper,
Eqs. 7-11), 'classical' (Eq. 8, ΔX = 0), 'jung' (Jung, Hsia & Bonitz 2004), 'seraji'
(Seraji 1994), and the laws other packages register (docs/plugins.md). Every params dict is
checked: an unknown name or key, a wrong type or an out-of-range value raises
``finger_core.errors.ConfigError`` naming the key (with ``key_prefix``) and ``source``.
"""
from __future__ import annotations

from typing import Mapping

from .base import ForceController
from .common import DIAGONAL_KEYS, params_from_dict
from .registry import law_class


def make_params(name: str, params: Mapping | None = None, source: str | None = None,
                key_prefix: str = ''):
    """The validated params dataclass of law ``name`` from a (YAML) mapping; defaults fill gaps."""
    cls = law_class(name, key_prefix + 'name' if key_prefix else 'name', source)
    return params_from_dict(cls.params_class, params, source=source, prefix=key_prefix,
                            diagonal=DIAGONAL_KEYS)


def make_force_controller(name: str, params: Mapping | None = None, source: str | None = None,
                          key_prefix: str = '') -> ForceController:
    """Build the force controller ``name`` with ``params`` (dict, e.g. from YAML).

    ``source`` (a file name) and ``key_prefix`` (e.g. ``'controller.params.'``) only make the
    ConfigError messages point at the right place.
    """
    p = make_params(name, params, source, key_prefix)
    return law_class(name)(p)
