import array
import math
from dataclasses import dataclass, field

import numpy as np
import pytest

from finger_core.config import dataclass_from_dict
from finger_core.errors import ConfigError, InputError
from finger_core.validation import check_fields, finite_array, finite_floats, param


@dataclass(frozen=True)
class Inner:
    gain: float = param(1.0, 'a gain', range=(0.0, 10.0))
    count: int = param(3, 'a count', range=(1, 5))
    mode: str = param('a', 'a mode', choices=('a', 'b'))
    sign: int = param(-1, 'a sign', choices=(-1, 1))
    rate: float = param(0.5, 'a rate', positive=True)
    limit: float = param(math.inf, 'unbounded by default', positive=True)
    axes: tuple = param((1.0, 2.0, 3.0), 'three numbers >= 0', range=(0.0, None))
    names: tuple = param(('x',), 'any number of names')

    def __post_init__(self):
        check_fields(self, 'inner')


@dataclass(frozen=True)
class Outer:
    inner: Inner = field(default_factory=Inner)


def test_construction_coerces_types():
    p = Inner(gain=2, axes=np.array([0, 1, 2]), names=['a', 'b'])
    assert type(p.gain) is float and p.axes == (0.0, 1.0, 2.0) and type(p.axes[0]) is float
    assert p.names == ('a', 'b')


@pytest.mark.parametrize('kw, reason', [
    ({'gain': 10.5}, r'must be in \[0.0, 10.0\], got 10.5'),
    ({'gain': float('nan')}, 'finite'),
    ({'gain': math.inf}, 'finite'),
    ({'gain': 'x'}, 'must be a number'),
    ({'gain': True}, 'must be a number'),
    ({'count': 2.0}, 'must be an integer'),
    ({'count': 6}, r'in \[1, 5\]'),
    ({'mode': 'c'}, "one of 'a', 'b'"),
    ({'sign': 0}, 'one of -1, 1'),
    ({'rate': 0.0}, '> 0'),
    ({'limit': -math.inf}, '> 0'),
    ({'axes': (1.0, 2.0)}, 'list of 3 values'),
    ({'axes': (1.0, -2.0, 3.0)}, 'entry 1 must be >= 0.0'),
    ({'axes': 'abc'}, 'list of 3'),
])
def test_construction_refuses_with_the_key(kw, reason):
    with pytest.raises(ConfigError, match=reason) as info:
        Inner(**kw)
    assert info.value.key == f'inner.{next(iter(kw))}'


def test_an_infinite_default_admits_infinity():
    assert Inner(limit=math.inf).limit == math.inf


def test_yaml_path_checks_the_same_metadata_and_names_the_file():
    with pytest.raises(ConfigError) as info:
        dataclass_from_dict(Outer, {'inner': {'gain': 11.0}}, source='f.yaml')
    assert str(info.value) == 'f.yaml: inner.gain: must be in [0.0, 10.0], got 11.0'
    with pytest.raises(ConfigError) as info:
        dataclass_from_dict(Outer, {'inner': {'rate': -1.0}}, source='f.yaml')
    assert str(info.value).startswith('f.yaml: inner.rate: must be > 0')


def test_sequences_of_the_right_length_are_accepted_in_any_form():
    for v in ([0.0, 1.0, 2.0], (0, 1, 2), array.array('d', [0.0, 1.0, 2.0]), np.arange(3.0)):
        assert dataclass_from_dict(Outer, {'inner': {'axes': v}}).inner.axes == (0.0, 1.0, 2.0)
    with pytest.raises(ConfigError, match='got 2'):
        dataclass_from_dict(Outer, {'inner': {'axes': array.array('d', [0.0, 1.0])}})


def test_finite_floats_one_check_for_every_array():
    assert finite_floats(np.array([1.0, 2.0]), 2, 'v') == (1.0, 2.0)
    assert finite_floats([1, 2, 3], None, 'v') == (1.0, 2.0, 3.0)
    assert finite_array((1.0, 2.0, 3.0), 3, 'v').tolist() == [1.0, 2.0, 3.0]
    with pytest.raises(InputError, match=r'/topic: expected shape \(3,\), got \(2,\)'):
        finite_floats([1.0, 2.0], 3, '/topic')
    with pytest.raises(InputError, match='v: non-finite value'):
        finite_floats(np.array([1.0, math.nan]), 2, 'v')
    with pytest.raises(InputError, match='v: non-finite value'):
        finite_floats([1e308, 1e308, -math.inf], 3, 'v')
    with pytest.raises(InputError, match='not a numeric array'):
        finite_floats(['a', 'b'], 2, 'v')
    with pytest.raises(InputError, match='expected shape'):
        finite_floats(np.zeros((2, 2)), None, 'v')
