from dataclasses import dataclass, field

import pytest

from finger_core.config import dataclass_from_dict, load_yaml
from finger_core.errors import ConfigError
from finger_core.geometry import FingerGeometry


@dataclass(frozen=True)
class Inner:
    gain: float = 1.0
    axes: tuple = (1.0, 2.0, 3.0)


@dataclass(frozen=True)
class Outer:
    name: str = 'x'
    n: int = 3
    inner: Inner = field(default_factory=Inner)


def test_defaults_and_overrides():
    o = dataclass_from_dict(Outer, {'n': 4, 'inner': {'gain': 2, 'axes': [0, 0, 1]}})
    assert o.n == 4 and o.inner.gain == 2.0 and o.inner.axes == (0.0, 0.0, 1.0)


@pytest.mark.parametrize('data, key', [
    ({'nn': 1}, 'nn'),
    ({'n': 1.5}, 'n'),
    ({'inner': {'gain': 'fast'}}, 'inner.gain'),
    ({'inner': {'axes': [1, 2]}}, 'inner.axes'),
    ({'inner': {'gain': float('nan')}}, 'inner.gain'),
])
def test_errors_name_the_key_and_file(data, key):
    with pytest.raises(ConfigError) as info:
        dataclass_from_dict(Outer, data, source='cfg.yaml')
    assert info.value.key == key
    assert str(info.value).startswith(f'cfg.yaml: {key}:')


def test_validation_in_post_init_reports_prefixed_key():
    with pytest.raises(ConfigError) as info:
        dataclass_from_dict(FingerGeometry, {'L4': -1.0}, prefix='geometry', source='f.yaml')
    assert 'geometry.L4' in str(info.value) and 'f.yaml' in str(info.value)


def test_load_yaml_errors(tmp_path):
    with pytest.raises(ConfigError, match='file not found'):
        load_yaml(tmp_path / 'missing.yaml')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('a: [1, 2\n')
    with pytest.raises(ConfigError, match='malformed YAML'):
        load_yaml(bad)
    lst = tmp_path / 'list.yaml'
    lst.write_text('- 1\n- 2\n')
    with pytest.raises(ConfigError, match='mapping'):
        load_yaml(lst)


def test_exponent_floats_without_a_dot_or_sign_are_numbers(tmp_path):
    f = tmp_path / 'e.yaml'
    f.write_text('a: 1.0e10\nb: 1e5\nc: -2.5E-3\nd: "1e3"\ne: 3\n')
    assert load_yaml(f) == {'a': 1e10, 'b': 1e5, 'c': -2.5e-3, 'd': '1e3', 'e': 3}


def test_metadata_range_is_enforced():
    @dataclass(frozen=True)
    class Ranged:
        gain: float = field(default=1.0, metadata={'range': (0.0, 10.0)})

    assert dataclass_from_dict(Ranged, {'gain': 10.0}).gain == 10.0
    with pytest.raises(ConfigError, match=r'gain: must be in \[0.0, 10.0\]'):
        dataclass_from_dict(Ranged, {'gain': 10.5})
