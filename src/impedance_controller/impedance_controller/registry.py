"""The force laws the impedance controller can run, by name: the built-in ones and any law
another Python package registers under the entry-point group ``tendon_finger.force_laws``.

An entry point maps a name to a ``base.ForceController`` subclass, e.g. in the plugin's
``pyproject.toml`` (worked example: docs/plugins.md)::

    [project.entry-points."tendon_finger.force_laws"]
    my_law = "my_package.law:MyLaw"

The name is what a scenario, the node parameter ``controller``, the embedded runner's
``--controller`` and the report's ``--controllers`` accept; the law's params dataclass
(``MyLaw.params_class``) becomes the section ``impedance_controller.my_law`` of the node's
parameters. The registry is read once per process. A plugin that cannot be used (it does not
import, it is not a ForceController subclass, its params class needs arguments, its name is
taken or not a lower-case identifier) is left out with a warning on stderr, and selecting it
is refused with that reason (``law_class``).
"""
from __future__ import annotations

import dataclasses
import functools
import re
import sys
from importlib.metadata import entry_points
from types import MappingProxyType
from typing import Mapping

from finger_core.errors import ConfigError

from .adaptive import AdaptiveImpedanceController
from .adaptive_rls import AdaptiveRlsController
from .base import ForceController, LawParams
from .classical import ClassicalImpedanceController
from .jung import JungAdaptiveImpedanceController
from .seraji import SerajiAdaptiveAdmittanceController

#: the entry-point group of force laws
ENTRY_POINT_GROUP = 'tendon_finger.force_laws'
#: the laws of this package, in the report's order
BUILTIN_LAWS = MappingProxyType({
    'adaptive': AdaptiveImpedanceController,          # the paper, Eqs. 7-11
    'classical': ClassicalImpedanceController,        # Eq. 8, ΔX = 0
    'jung': JungAdaptiveImpedanceController,          # Jung, Hsia & Bonitz 2004
    'seraji': SerajiAdaptiveAdmittanceController,     # Seraji 1994
    'adaptive_rls': AdaptiveRlsController,            # gains normalised by an RLS loop-stiffness estimate
})
#: names a law cannot take: the other top-level parameters of the impedance_controller node
RESERVED_NAMES = ('controller', 'desired_force', 'max_desired_force', 'control_dt', 'trajectory')
_NAME = re.compile(r'[a-z][a-z0-9_]*\Z')


def _check_law(name: str, obj, taken) -> str | None:
    """Why ``obj`` cannot be registered as ``name`` (None: it can)."""
    if not _NAME.match(name):
        return 'a law name must be a lower-case identifier ([a-z][a-z0-9_]*)'
    if name in RESERVED_NAMES:
        return f'{name!r} is a parameter of impedance_controller, not a law name'
    if name in taken:
        return f'the name is taken by {taken[name].__module__}.{taken[name].__qualname__}'
    if not (isinstance(obj, type) and issubclass(obj, ForceController)):
        return f'{obj!r} is not a subclass of impedance_controller.base.ForceController'
    pc = getattr(obj, 'params_class', None)
    if not (isinstance(pc, type) and dataclasses.is_dataclass(pc) and issubclass(pc, LawParams)):
        return f'{obj.__qualname__}.params_class must be a dataclass deriving from ' \
               'impedance_controller.base.LawParams'
    try:
        pc()
    except Exception as exc:  # noqa: BLE001 - any failure makes the plugin unusable
        return f'{pc.__qualname__}() fails: {exc}'
    try:
        obj(pc())
    except Exception as exc:  # noqa: BLE001 - e.g. an abstract method left unimplemented
        return f'{obj.__qualname__}(params) fails: {exc}'
    return None


@functools.cache
def _registry() -> tuple[Mapping[str, type], Mapping[str, str]]:
    laws = dict(BUILTIN_LAWS)
    problems: dict[str, str] = {}
    for ep in sorted(entry_points(group=ENTRY_POINT_GROUP), key=lambda e: (e.name, e.value)):
        try:
            obj = ep.load()
        except Exception as exc:  # noqa: BLE001 - a broken plugin must not break the others
            reason = f'cannot load {ep.value!r}: {type(exc).__name__}: {exc}'
        else:
            reason = _check_law(ep.name, obj, laws)
        if reason is None:
            laws[ep.name] = obj
        else:
            problems.setdefault(ep.name, f'entry point {ep.name} = {ep.value}: {reason}')
            print(f'impedance_controller: force law {ep.name!r} not registered: '
                  f'{problems[ep.name]}', file=sys.stderr)
    return MappingProxyType(laws), MappingProxyType(problems)


def registered_laws() -> Mapping[str, type]:
    """name -> ForceController subclass: the built-in laws, then the plugins' by name."""
    return _registry()[0]


def law_names() -> tuple[str, ...]:
    """Every name ``law_class`` accepts."""
    return tuple(registered_laws())


def law_class(name: str, key: str = 'controller', source: str | None = None) -> type:
    """The law registered as ``name``; ConfigError naming ``key`` (and ``source``) and
    listing the known names otherwise (with the reason if a plugin of that name was refused)."""
    laws, problems = _registry()
    if name in laws:
        return laws[name]
    why = f'; {problems[name]}' if name in problems else ''
    raise ConfigError(key, f'unknown force law {name!r} (known: {", ".join(laws)}){why}', source)
