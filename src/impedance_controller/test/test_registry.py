"""The law registry: built-in laws, entry-point plugins, refusals that name the problem."""
from dataclasses import dataclass

import pytest
from finger_core.errors import ConfigError

from impedance_controller import registry
from impedance_controller.base import ForceController, GatedLawParams, LawParams
from impedance_controller.registry import BUILTIN_LAWS, law_class, law_names
from impedance_controller.stage import ImpedanceNodeParams


@dataclass(frozen=True)
class HoldParams(GatedLawParams):
    offset: float = 0.5


class HoldLaw(ForceController):
    """A constant offset (u) on every axis: the smallest complete law."""
    name = 'hold'
    params_class = HoldParams

    def _reset(self):
        pass

    def _step(self, e, x, xdot, dt, active):
        return (self.params.offset,) * 3


class NoStep(ForceController):
    params_class = LawParams

    def _reset(self):
        pass


@dataclass(frozen=True)
class NeedsArgs(LawParams):
    gain: float


class NeedsArgsLaw(HoldLaw):
    params_class = NeedsArgs


def test_builtin_laws_come_first_and_each_names_its_params():
    assert law_names()[:4] == ('adaptive', 'classical', 'jung', 'seraji')
    for name, cls in BUILTIN_LAWS.items():
        assert cls.name == name and issubclass(cls.params_class, LawParams)
        assert law_class(name) is cls


def test_the_base_is_abstract():
    with pytest.raises(TypeError):
        ForceController(LawParams())
    with pytest.raises(TypeError):
        NoStep()


def test_unknown_law_is_refused_listing_the_known_ones():
    with pytest.raises(ConfigError) as info:
        law_class('lasky', 'impedance_controller.controller', 's.yaml')
    msg = str(info.value)
    assert info.value.key == 'impedance_controller.controller' and msg.startswith('s.yaml: ')
    assert 'lasky' in msg and all(n in msg for n in law_names())
    with pytest.raises(ConfigError) as info:
        ImpedanceNodeParams(controller='lasky')
    assert info.value.key == 'controller'


@pytest.mark.parametrize('name, obj, needle', [
    ('Hold', HoldLaw, 'lower-case identifier'),
    ('my-law', HoldLaw, 'lower-case identifier'),
    ('trajectory', HoldLaw, 'is a parameter of impedance_controller'),
    ('adaptive', HoldLaw, 'the name is taken'),
    ('hold', object, 'not a subclass'),
    ('hold', NoStep, 'fails'),
    ('hold', NeedsArgsLaw, 'NeedsArgs() fails'),
])
def test_a_plugin_that_cannot_be_used_is_refused_with_the_reason(name, obj, needle):
    reason = registry._check_law(name, obj, dict(BUILTIN_LAWS))
    assert reason is not None and needle in reason, reason


def test_a_complete_law_is_accepted():
    assert registry._check_law('hold', HoldLaw, dict(BUILTIN_LAWS)) is None
    law = HoldLaw()
    import numpy as np
    z = np.zeros(3)
    np.testing.assert_allclose(law.step(z, z, z, z, z, z, 1e-3), [5e-4] * 3)   # 0.5 mm


def test_every_registered_law_is_a_section_of_the_node_parameters():
    p = ImpedanceNodeParams()
    for name, cls in registry.registered_laws().items():
        assert isinstance(getattr(p, name), cls.params_class)
    assert p.law_params() is p.adaptive


@pytest.fixture
def fake_entry_points(monkeypatch):
    """Replace the installed entry points of the group by ``set(...)``'s (the cache cleared)."""
    from importlib.metadata import EntryPoint
    eps = []

    def fake(group):
        assert group == registry.ENTRY_POINT_GROUP
        return list(eps)
    monkeypatch.setattr(registry, 'entry_points', fake)
    registry._registry.cache_clear()

    def set_(**named):
        eps[:] = [EntryPoint(name, value, registry.ENTRY_POINT_GROUP) for name, value in named.items()]
        registry._registry.cache_clear()
    yield set_
    registry._registry.cache_clear()


def test_entry_points_register_laws_and_refuse_broken_ones(fake_entry_points, capsys):
    fake_entry_points(hold=f'{__name__}:HoldLaw', nostep=f'{__name__}:NoStep',
                      missing='no_such_module_xyz:Law', adaptive=f'{__name__}:HoldLaw')
    assert law_names() == ('adaptive', 'classical', 'jung', 'seraji', 'adaptive_rls', 'hold')
    assert law_class('hold') is HoldLaw and law_class('adaptive') is BUILTIN_LAWS['adaptive']
    err = capsys.readouterr().err
    assert "'nostep' not registered" in err and "'missing' not registered" in err
    with pytest.raises(ConfigError) as info:
        law_class('missing')
    assert 'no_such_module_xyz' in info.value.reason and 'known: adaptive' in info.value.reason
    with pytest.raises(ConfigError) as info:
        law_class('nostep')
    assert 'NoStep(params) fails' in info.value.reason
