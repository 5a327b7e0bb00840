"""One entry point for every force-tracking law, so a scenario swaps laws with one YAML key.

    ctrl = make_force_controller('adaptive', {'sigma2': 0.0005}, source='config/x.yaml')
    ctrl.reset()
    xr = ctrl.step(fd, fe, xd, xe, xd_dot, xe_dot, dt)    # all (3,) SI arrays, dt in s
    ctrl.state()                                         # dict[str, np.ndarray], SI

Laws (``CONTROLLERS``): 'adaptive' (the paper, Eqs. 7-11), 'classical' (Eq. 8, ΔX = 0),
'jung' (Jung, Hsia & Bonitz 2004), 'seraji' (Seraji 1994). Every params dict is checked:
an unknown name or key, a wrong type or an out-of-range value raises
``finger_core.errors.ConfigError`` naming the key (with ``key_prefix``) and ``source``.
"""
from __future__ import annotations

from typing import Mapping

from finger_core.errors import ConfigError

from .adaptive import AdaptiveImpedanceController, AdaptiveParams
from .baselines import (ClassicalImpedanceController, ImpedanceParams,
                        JungAdaptiveImpedanceController, JungParams, SerajiAdaptiveAdmittanceController,
                        SerajiParams)
from .common import DIAGONAL_KEYS, ForceController, params_from_dict

#: name -> (controller class, params dataclass)
CONTROLLERS = {
    'adaptive': (AdaptiveImpedanceController, AdaptiveParams),
    'classical': (ClassicalImpedanceController, ImpedanceParams),
    'jung': (JungAdaptiveImpedanceController, JungParams),
    'seraji': (SerajiAdaptiveAdmittanceController, SerajiParams),
}


def make_params(name: str, params: Mapping | None = None, source: str | None = None,
                key_prefix: str = ''):
    """The validated params dataclass of law ``name`` from a (YAML) mapping; defaults fill gaps."""
    if name not in CONTROLLERS:
        raise ConfigError(key_prefix + 'name' if key_prefix else 'name',
                          f'unknown force controller {name!r} (known: {", ".join(CONTROLLERS)})',
                          source)
    cls = CONTROLLERS[name][1]
    return params_from_dict(cls, params, source=source, prefix=key_prefix, diagonal=DIAGONAL_KEYS)


def make_force_controller(name: str, params: Mapping | None = None, source: str | None = None,
                          key_prefix: str = '') -> ForceController:
    """Build the force controller ``name`` with ``params`` (dict, e.g. from YAML).

    ``source`` (a file name) and ``key_prefix`` (e.g. ``'controller.params.'``) only make the
    ConfigError messages point at the right place.
    """
    p = make_params(name, params, source, key_prefix)
    return CONTROLLERS[name][0](p)
