"""SimState: named fields laid out by FLOAT_FIELDS/FLAG_FIELDS, read-only, refused if short."""
import dataclasses

import numpy as np
import pytest

from hand_sim_node.state import FLAG_FIELDS, FLOAT_FIELDS, SimState, pack_state


def _fields(value_of):
    return {name: [value_of(name, i) for i in range(n)] for name, n in FLOAT_FIELDS + FLAG_FIELDS}


def test_every_array_field_is_laid_out_once_and_read_only():
    names = [n for n, _ in FLOAT_FIELDS + FLAG_FIELDS]
    scalars = {'k', 't', 'in_contact', 'link_contact'}
    assert sorted(names + list(scalars)) == sorted(f.name for f in dataclasses.fields(SimState))
    floats = {name: j for j, (name, _) in enumerate(FLOAT_FIELDS)}
    arrays = _fields(lambda name, i: (floats[name] * 10.0 + i) if name in floats else i % 2 == 1)
    s = pack_state(7, 0.007, True, False, **arrays)
    assert (s.k, s.t, s.in_contact, s.link_contact) == (7, 0.007, True, False)
    for name, n in FLOAT_FIELDS + FLAG_FIELDS:
        v = getattr(s, name)
        assert v.shape == (n,) and list(v) == arrays[name], name
        with pytest.raises(ValueError):
            v[0] = v[0]
    assert s.spool_at_limit.dtype == bool and s.q.dtype == np.float64
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.k = 8


def test_a_missing_or_short_field_is_refused():
    arrays = _fields(lambda name, i: 0.0)
    arrays['env_pose'] = [0.0] * 6
    with pytest.raises(ValueError, match='SimState.env_pose must have 7 entries, got 6'):
        pack_state(0, 0.0, False, False, **arrays)
    del arrays['env_pose']
    with pytest.raises(KeyError):
        pack_state(0, 0.0, False, False, **arrays)
