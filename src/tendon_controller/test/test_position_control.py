"""Eq. 18 position controller: hold at pretension, Δl = Rᵀ Δθ, spool limits, stretch correction."""
import numpy as np
import pytest
from finger_core.coupling import theta4_from_theta3
from finger_core.errors import ConfigError, InputError
from finger_core.tendons import tendon_matrix
from finger_core.testing import refused_key

from tendon_controller.position_control import TendonControllerParams, TendonPositionController

R = tendon_matrix()
DT = 1e-3


def _q(t1, t2, t3):
    return np.array([t1, t2, t3, theta4_from_theta3(t3)])


def test_holding_a_pose_commands_the_pretension_spool_position():
    c = TendonPositionController()
    q = _q(0.1, -0.3, -0.7)
    c.reset(q)
    np.testing.assert_allclose(c.step(q, q, DT), R.T @ q[:3], rtol=0, atol=1e-18)


def test_eq_18_offsets_add_on_top_of_the_hold_command():
    c = TendonPositionController(TendonControllerParams(rate_limit=10.0))
    qe = _q(0.0, -0.2, -0.5)
    qr = _q(0.01, -0.21, -0.52)
    c.reset(qe)
    s = c.step(qr, qe, DT)
    np.testing.assert_allclose(s - R.T @ qe[:3], R.T @ (qr - qe)[:3], atol=1e-17)   # Δl = RᵀΔθ
    # the command does not depend on the measurement when the correction is off
    c2 = TendonPositionController(TendonControllerParams(rate_limit=10.0))
    c2.reset(qe)
    np.testing.assert_array_equal(c2.step(qr, qe + 0.01, DT), s)


def test_travel_and_rate_limits():
    p = TendonControllerParams(travel_limit=0.005, rate_limit=0.05)
    c = TendonPositionController(p)
    c.reset(np.zeros(4))
    far = _q(0.0, -1.6, -1.6)
    prev = np.zeros(4)
    for _ in range(400):
        s = c.step(far, np.zeros(4), DT)
        assert np.all(np.abs(s - prev) <= 0.05 * DT + 1e-15)
        assert np.all(np.abs(s) <= 0.005 + 1e-15)
        prev = s
    np.testing.assert_allclose(s, np.clip(R.T @ far[:3], -0.005, 0.005))
    assert c.state()['saturated'].any()


def test_integral_correction_removes_a_static_stretch_error():
    """Toy plant: the joints settle at the spool's pose minus a constant stretch offset."""
    p = TendonControllerParams(ki=20.0)
    c = TendonPositionController(p)
    stretch = np.array([0.0, 0.02, -0.03])
    qr = _q(0.0, -0.17, -1.25)
    qe = _q(0.0, 0.0, 0.0)
    c.reset(qe)
    pinv = np.linalg.pinv(R.T)
    for _ in range(2000):
        s = c.step(qr, qe, DT)
        q3 = pinv @ s - stretch                    # pose held by s, less the stretch
        qe = _q(*q3)
    np.testing.assert_allclose(qe[:3], qr[:3], atol=1e-6)
    np.testing.assert_allclose(c.state()['theta_i'], stretch, atol=1e-6)
    # without the correction the error stays
    c0 = TendonPositionController()
    c0.reset(qe)
    q3 = pinv @ c0.step(qr, qr, DT) - stretch
    np.testing.assert_allclose(qr[:3] - q3, stretch, atol=1e-12)


def test_integral_is_clamped_and_frozen_while_a_limit_is_active():
    p = TendonControllerParams(ki=100.0, integral_limit=0.05, rate_limit=1e-3)
    c = TendonPositionController(p)
    c.reset(np.zeros(4))
    for _ in range(100):                           # rate-limited: no integration
        c.step(_q(0.0, -0.5, -0.5), np.zeros(4), DT)
    np.testing.assert_array_equal(c.state()['theta_i'], 0.0)
    p = TendonControllerParams(ki=100.0, integral_limit=0.05)
    c = TendonPositionController(p)
    q = _q(0.0, -0.5, -0.5)
    c.reset(q)
    for _ in range(1000):                          # persistent error, no saturation
        c.step(q, q + np.array([0.0, 0.01, 0.01, 0.0]), DT)
    assert np.abs(c.state()['theta_i']).max() <= 0.05 + 1e-15


def test_first_step_without_reset_is_bumpless():
    c = TendonPositionController()
    q = _q(0.0, -0.4, -0.9)
    np.testing.assert_allclose(c.step(q, q, DT), R.T @ q[:3], atol=1e-18)


@pytest.mark.parametrize('which', ['theta_r', 'theta_e', 'dt'])
def test_bad_input_raises_and_output_is_never_nan(which):
    c = TendonPositionController(TendonControllerParams(ki=5.0))
    q = _q(0.0, -0.2, -0.3)
    c.reset(q)
    good = c.step(q, q, DT)
    bads = {'theta_r': [np.array([np.nan, 0, 0, 0]), np.zeros(3), 'x'],
            'theta_e': [np.array([0, np.inf, 0, 0]), np.zeros(5), None],
            'dt': [0.0, -1.0, float('nan'), 'x']}[which]
    for bad in bads:
        args = {'theta_r': q, 'theta_e': q, 'dt': DT}
        args[which] = bad
        with pytest.raises(InputError):
            c.step(args['theta_r'], args['theta_e'], args['dt'])
    np.testing.assert_array_equal(c.step(q, q, DT), good)
    with pytest.raises(InputError):
        c.reset([np.nan, 0, 0, 0])


@pytest.mark.parametrize('kw, key', [({'travel_limit': 0.0}, 'travel_limit'),
                                     ({'rate_limit': -1.0}, 'rate_limit'),
                                     ({'ki': -1.0}, 'ki'), ({'kp': float('nan')}, 'kp'),
                                     ({'integral_limit': 0.0}, 'integral_limit')])
def test_params_validation_names_the_key(kw, key):
    assert refused_key(TendonControllerParams, **kw) == key


def test_default_limits_cover_the_paper_motion():
    p = TendonControllerParams()
    lo, hi = np.array([-0.35, -1.6, -1.6]), np.array([0.35, 0.3, 0.0])
    corners = np.array([[a, b, c] for a in (lo[0], hi[0]) for b in (lo[1], hi[1]) for c in (lo[2], hi[2])])
    assert np.abs(corners @ R).max() < p.travel_limit
    # peak spool speed of the 0.5 s minimum-jerk motion to [0, -0.17, -1.25]
    peak = 1.875 / 0.5 * np.abs(R.T @ np.array([0.0, -0.17, -1.25])).max()
    assert peak < p.rate_limit


def test_set_params_keeps_the_last_command_and_the_integral():
    a = TendonPositionController(TendonControllerParams(ki=20.0))
    b = TendonPositionController(TendonControllerParams(ki=20.0))
    te = np.array([0.0, -0.1, -0.5, -0.3])
    tr = te + np.array([0.0, 0.01, -0.02, 0.0])
    for _ in range(30):
        a.step(tr, te, 1e-3)
        b.step(tr, te, 1e-3)
    before = a.state()
    a.set_params(TendonControllerParams(ki=20.0, rate_limit=0.05))
    for k, v in before.items():
        np.testing.assert_array_equal(a.state()[k], v)
    assert np.any(before['theta_i'] != 0.0)
    # the same gains give the same next command as an unchanged controller; the new limit acts
    a.set_params(TendonControllerParams(ki=20.0))
    np.testing.assert_array_equal(a.step(tr, te, 1e-3), b.step(tr, te, 1e-3))
    a.set_params(TendonControllerParams(ki=20.0, rate_limit=1e-6))
    prev = a.state()['s']
    assert np.max(np.abs(a.step(tr + 0.1, te, 1e-3) - prev)) <= 1e-9 + 1e-12


def test_the_period_is_a_bounded_parameter():
    from finger_core.config import dataclass_from_dict
    assert dataclass_from_dict(TendonControllerParams, {'control_dt': 0.002}).control_dt == 0.002
    with pytest.raises(ConfigError) as info:
        dataclass_from_dict(TendonControllerParams, {'control_dt': 0.0}, 'tendon_controller', 's.yaml')
    assert info.value.key == 'tendon_controller.control_dt'
