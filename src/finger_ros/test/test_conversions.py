import math

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState

from finger_core.errors import InputError
from finger_core.geometry import JOINT_NAMES
from finger_ros.conversions import fill_joint_state, fill_wrench, named_arrays, wrench_to_array
from finger_ros.stamps import stamp_to_ns, stamp_to_step, step_to_stamp


def js(names, pos, vel=(), eff=()):
    m = JointState()
    m.name, m.position, m.velocity, m.effort = list(names), list(pos), list(vel), list(eff)
    return m


def test_named_arrays_in_order_and_reordered():
    out = named_arrays(js(JOINT_NAMES, [1, 2, 3, 4], [5, 6, 7, 8]), JOINT_NAMES, '/joint_states')
    assert out['position'].tolist() == [1, 2, 3, 4] and out['effort'].tolist() == [0, 0, 0, 0]
    rev = named_arrays(js(JOINT_NAMES[::-1], [4, 3, 2, 1]), JOINT_NAMES, '/joint_states')
    assert rev['position'].tolist() == [1, 2, 3, 4]


@pytest.mark.parametrize('msg, what', [
    (js(JOINT_NAMES, [1, 2, math.nan, 4]), 'NaN'),
    (js(JOINT_NAMES, [1, 2, math.inf, 4]), 'NaN or Inf'),
    (js(JOINT_NAMES, [1, 2, 3]), 'entries'),
    (js(JOINT_NAMES[:3] + ('bogus',), [1, 2, 3, 4]), 'unknown'),
    (js(JOINT_NAMES[:3], [1, 2, 3]), 'missing'),
    (js(JOINT_NAMES, [1, 2, 3, 4], [1.0]), 'velocity'),
])
def test_bad_joint_states_are_refused_naming_the_topic(msg, what):
    with pytest.raises(InputError) as info:
        named_arrays(msg, JOINT_NAMES, '/joint_states')
    assert '/joint_states' in str(info.value) and what in str(info.value)


def test_wrench_round_trip_and_nan():
    w = fill_wrench(WrenchStamped(), [1, 2, 3, 4, 5, 6])
    assert wrench_to_array(w, '/w').tolist() == [1, 2, 3, 4, 5, 6]
    w.wrench.force.y = math.nan
    with pytest.raises(InputError, match='/w'):
        wrench_to_array(w, '/w')


def test_stamps_are_exact_on_the_grid():
    for k in (0, 1, 999, 1000, 123456789):
        s = step_to_stamp(k, 1_000_000)
        assert stamp_to_ns(s) == k * 1_000_000 and stamp_to_step(s, 1_000_000) == k
    with pytest.raises(ValueError):
        stamp_to_step(step_to_stamp(3, 500_000), 1_000_000)


def test_fill_joint_state():
    m = fill_joint_state(JointState(), JOINT_NAMES, np.arange(4.0))
    assert list(m.name) == list(JOINT_NAMES) and list(m.position) == [0, 1, 2, 3]
