import numpy as np
import pytest

from finger_core.errors import ConfigError
from finger_core.tendons import tendon_displacement, tendon_matrix
from hand_sim_node.watchdog import CommandWatchdog, WatchdogParams

R = tendon_matrix()
Q = np.array([0.0, -0.2, -0.6, -0.2])


def test_fresh_commands_pass_through():
    wd = CommandWatchdog(WatchdogParams(timeout=0.02))
    for k in range(50):
        c = np.full(4, 0.001 * k)
        assert np.array_equal(wd.update(k * 0.001, Q, c), c)
    assert not wd.tripped and wd.events == []


def test_trips_after_timeout_ramps_to_hold_and_resumes():
    p = WatchdogParams(timeout=0.02, ramp_rate=0.05)
    wd = CommandWatchdog(p)
    last = np.array([0.004, -0.003, 0.002, 0.001])
    wd.update(0.0, Q, last)
    hold = tendon_displacement(R, Q[:3])
    outs = [wd.update(k * 0.001, Q) for k in range(1, 400)]
    # nothing changes within the timeout (20 ms of sim time)
    assert all(np.array_equal(o, last) for o in outs[:20])
    assert wd.tripped and wd.events[0] == ('tripped', pytest.approx(0.021))
    # then a rate-limited ramp to the pretension hold R^T theta
    steps = np.abs(np.diff(np.array(outs), axis=0))
    assert steps.max() <= p.ramp_rate * 0.001 + 1e-15
    assert np.allclose(outs[-1], hold, atol=1e-12)
    # a command resumes normal operation
    c = np.zeros(4)
    assert np.array_equal(wd.update(0.5, Q, c), c)
    assert not wd.tripped and wd.events[-1] == ('resumed', 0.5)


def test_bad_params():
    with pytest.raises(ConfigError):
        WatchdogParams(timeout=0.0)


def test_hold_keeps_the_pose_of_the_trip_while_the_finger_moves():
    """The hold is R^T θ of the pose at the trip, fixed: if the finger is pushed away, the
    tendons stretch and pull it back (re-targeting to the current θ would follow the drift)."""
    wd = CommandWatchdog(WatchdogParams(timeout=0.02, ramp_rate=0.05))
    wd.update(0.0, Q, tendon_displacement(R, Q[:3]))
    for k in range(1, 30):
        wd.update(k * 0.001, Q)
    assert wd.tripped
    hold = tendon_displacement(R, Q[:3])
    moved = Q + np.array([-0.3, 0.1, 0.2, 0.1])
    outs = [wd.update(k * 0.001, moved) for k in range(30, 300)]
    assert np.array_equal(wd.hold, hold)
    assert np.allclose(outs[-1], hold, atol=1e-12)
    assert not np.allclose(outs[-1], tendon_displacement(R, moved[:3]), atol=1e-6)
    # a new trip after commands returned takes the pose of that moment
    wd.update(0.300, moved, outs[-1])
    for k in range(301, 330):
        wd.update(k * 0.001, moved)
    assert np.array_equal(wd.hold, tendon_displacement(R, moved[:3]))
