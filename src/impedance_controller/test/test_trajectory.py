"""Section 4.2 trajectory: minimum jerk to [0, -0.17, -1.25] rad in 0.5 s, θ4 coupled, Xd = FK(θd)."""
import numpy as np
import pytest
from finger_core.coupling import theta4_from_theta3
from finger_core.errors import InputError
from finger_core.kinematics import forward_kinematics, jacobian

from finger_core.profile import min_jerk
from finger_core.testing import refused_key
from impedance_controller.trajectory import MinJerkTrajectory, TrajectoryParams


def test_endpoints_and_hold():
    tr = MinJerkTrajectory()
    th0, v0 = tr.joints(0.0)
    np.testing.assert_array_equal(th0[:3], 0.0)
    assert th0[3] == theta4_from_theta3(0.0)
    np.testing.assert_array_equal(v0, 0.0)
    for t in (0.5, 0.7, 10.0):
        th, v = tr.joints(t)
        np.testing.assert_array_equal(th[:3], [0.0, -0.17, -1.25])
        assert th[3] == theta4_from_theta3(-1.25)
        np.testing.assert_array_equal(v, 0.0)
    th, _ = tr.joints(-1.0)
    np.testing.assert_array_equal(th[:3], 0.0)


def test_min_jerk_boundary_derivatives_vanish():
    for tau in (0.0, 1.0):
        s, ds, dds = min_jerk(tau)
        assert (ds, dds) == (0.0, 0.0)
    eps = 1e-4
    for tau in (eps, 1.0 - eps):
        _, ds, dds = min_jerk(tau)
        assert abs(ds) < 1e-6 and abs(dds) < 1e-2
    s = np.array([min_jerk(t)[0] for t in np.linspace(0, 1, 101)])
    assert np.all(np.diff(s) > 0.0) and s[50] == pytest.approx(0.5)


def test_velocities_match_finite_differences():
    tr = MinJerkTrajectory()
    h = 1e-6
    for t in np.linspace(0.01, 0.49, 13):
        th_p, th_m = (np.array(tr.joints(t + s)[0]) for s in (h, -h))
        _, v = tr.joints(t)
        np.testing.assert_allclose(v, (th_p - th_m) / (2 * h), rtol=1e-6, atol=1e-8)
        xp, xm = (np.array(tr.cartesian(t + s)[0]) for s in (h, -h))
        x, xdot = tr.cartesian(t)
        np.testing.assert_allclose(xdot, (xp - xm) / (2 * h), rtol=1e-6, atol=1e-9)
        np.testing.assert_array_equal(x, forward_kinematics(tr.joints(t)[0]))
        np.testing.assert_allclose(xdot, jacobian(tr.joints(t)[0]) @ np.array(v), rtol=1e-14, atol=1e-18)


def test_coupling_is_applied_along_the_path():
    tr = MinJerkTrajectory()
    for t in np.linspace(0.0, 0.5, 11):
        th, _ = tr.joints(t)
        assert th[3] == theta4_from_theta3(th[2])
        assert th[3] <= 0.0        # the distal joint flexes with the middle one


def test_sample_and_t_start():
    tr = MinJerkTrajectory(TrajectoryParams(theta0=(0.1, 0.0, -0.2), t_start=0.2, duration=0.4))
    s = tr.sample(0.4)
    np.testing.assert_allclose(s['theta'][:3], [0.05, -0.085, -0.725], rtol=1e-12)
    np.testing.assert_array_equal(tr.joints(0.1)[0][:3], [0.1, 0.0, -0.2])
    assert set(s) == {'theta', 'theta_dot', 'x', 'x_dot'}


@pytest.mark.parametrize('kw, key', [
    ({'duration': 0.0}, 'duration'), ({'duration': float('nan')}, 'duration'),
    ({'t_start': -1.0}, 't_start'), ({'theta_final': (0.0, -0.17, -1.25, -0.6)}, 'theta_final'),
    ({'theta0': (0.0, 0.0)}, 'theta0'), ({'theta_final': (0.0, 0.0, 0.3)}, 'theta_final'),
    ({'theta0': (0.0, float('inf'), 0.0)}, 'theta0'), ({'theta0': 'zero'}, 'theta0'),
])
def test_params_validation_names_the_key(kw, key):
    assert refused_key(TrajectoryParams, **kw) == key


def test_non_finite_time_is_refused():
    with pytest.raises(InputError):
        MinJerkTrajectory().joints(float('nan'))
