"""Eqs. 7-8: the discretized impedance filter against the continuous system; classical control."""
import subprocess
import sys

import numpy as np
import pytest
from finger_core.errors import InputError
from finger_core.testing import refused_key
from scipy import signal

from impedance_controller.classical import ClassicalImpedanceController, ImpedanceParams
from impedance_controller.impedance import DISCRETIZATIONS, ImpedanceFilter, discretize_impedance

DT = 1e-3
PAPER = (200.0, 3000.0, 100.0)            # Section 4.1, per mm
FAST = (1.0, 30.0, 100.0)                  # a filter that settles within the test horizon


def _continuous(M, B, K):
    return signal.lti([1.0], [M, B, K])


@pytest.mark.parametrize('MBK', [PAPER, FAST, (0.5, 5.0, 400.0)])
def test_zoh_filter_equals_continuous_step_response_at_the_samples(MBK):
    n = 2000
    f = ImpedanceFilter(*(np.full(3, v) for v in MBK), method='zoh')
    y = np.array([f.step(np.array([1.0, -2.0, 0.5]), DT) for _ in range(n)])
    # step() returns Xf at the end of the period over which E was held: t = (k+1) dt
    _, ys = signal.step(_continuous(*MBK), T=DT * np.arange(n + 1))
    ys = ys[1:]
    scale = np.abs(ys).max()
    for axis, gain in enumerate((1.0, -2.0, 0.5)):
        np.testing.assert_allclose(y[:, axis], gain * ys, rtol=0, atol=1e-9 * scale)


def test_zoh_filter_equals_lsim_for_a_piecewise_constant_input():
    rng = np.random.default_rng(3)
    n = 1500
    u = np.repeat(rng.normal(0.0, 3.0, n // 50), 50)            # held over several samples
    f = ImpedanceFilter(np.full(3, FAST[0]), np.full(3, FAST[1]), np.full(3, FAST[2]))
    y = np.array([f.step(np.array([v, 0.0, 0.0]), DT)[0] for v in u])
    t = DT * np.arange(n + 1)
    _, yc, _ = signal.lsim(_continuous(*FAST), np.append(u, u[-1]), t, interp=False)
    np.testing.assert_allclose(y, yc[1:], rtol=0, atol=1e-12 + 1e-9 * np.abs(yc).max())


def test_tustin_is_close_to_the_continuous_step_response():
    n = 1000
    f = ImpedanceFilter(*(np.full(3, v) for v in FAST), method='tustin')
    y = np.array([f.step(np.ones(3), DT)[0] for _ in range(n)])
    _, ys = signal.step(_continuous(*FAST), T=DT * np.arange(n))
    # trapezoidal rule: O(dt) offset at the switch-on, converging to the same final value
    assert np.abs(y - ys).max() < 0.02 * ys[-1]
    assert abs(y[-1] - ys[-1]) < 1e-4 * ys[-1]


def test_discretization_allows_zero_stiffness_and_matches_a_double_check():
    ad, bd, cd, dd = discretize_impedance(2.0, 4.0, 0.0, 0.01)
    ad, bd = np.array(ad), np.array(bd)
    assert np.all(np.isfinite(ad)) and np.all(np.isfinite(bd)) and dd == 0.0
    # ZOH of 1/(M s² + B s): velocity relaxes to u/B
    z = np.zeros(2)
    for _ in range(5000):
        z = ad @ z + bd * 1.0
    assert z[1] == pytest.approx(1.0 / 4.0, rel=1e-9)


def test_discretization_is_recomputed_when_dt_changes():
    f = ImpedanceFilter(np.full(3, FAST[0]), np.full(3, FAST[1]), np.full(3, FAST[2]))
    a = [f.step(np.ones(3), 1e-3)[0] for _ in range(10)]
    f.reset()
    b = [f.step(np.ones(3), 2e-3)[0] for _ in range(5)]
    assert b[-1] == pytest.approx(a[-1], rel=1e-12)           # same time, same exact response


def test_classical_steady_state_is_E_over_Kd_in_si():
    c = ClassicalImpedanceController(ImpedanceParams(Md=FAST[0], Bd=FAST[1], Kd=FAST[2]))
    fd = np.array([-3.0, 6.0, 0.0])
    x = np.array([0.05, 0.07, 0.0])
    for _ in range(5000):
        xr = c.step(fd, np.zeros(3), x, x, np.zeros(3), np.zeros(3), DT)
    # applied-force error e = -(Fd - Fe) = (3, -6, 0) N; Xf = e / Kd = (0.03, -0.06, 0) mm
    np.testing.assert_allclose(xr - x, [3e-5, -6e-5, 0.0], rtol=1e-7, atol=1e-15)
    np.testing.assert_allclose(c.state()['xf'], [3e-5, -6e-5, 0.0], rtol=1e-7, atol=1e-15)


def test_force_sign_and_length_unit_are_pure_conventions():
    fd_reaction = np.array([-3.0, 6.0, 0.0])
    fe_reaction = np.array([-1.0, 2.5, 0.3])
    x = np.array([0.05, 0.07, 0.0])
    mm = ClassicalImpedanceController(ImpedanceParams(Md=FAST[0], Bd=FAST[1], Kd=FAST[2]))
    # the same physical impedance in metres: N·s²/m = 1000 N·s²/mm etc.
    m = ClassicalImpedanceController(ImpedanceParams(Md=FAST[0] * 1e3, Bd=FAST[1] * 1e3,
                                                     Kd=FAST[2] * 1e3, length_unit='m'))
    applied = ClassicalImpedanceController(ImpedanceParams(Md=FAST[0], Bd=FAST[1], Kd=FAST[2],
                                                           force_sign=1))
    for _ in range(300):
        a = mm.step(fd_reaction, fe_reaction, x, x, np.zeros(3), np.zeros(3), DT)
        b = m.step(fd_reaction, fe_reaction, x, x, np.zeros(3), np.zeros(3), DT)
        c = applied.step(-fd_reaction, -fe_reaction, x, x, np.zeros(3), np.zeros(3), DT)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-15)
        np.testing.assert_array_equal(a, c)
    # too little force: the reference moves into the surface (+x, -y for this normal)
    assert (a - x)[0] > 0 and (a - x)[1] < 0


@pytest.mark.parametrize('kw, key', [({'Md': 0.0}, 'Md'), ({'Bd': -1.0}, 'Bd'),
                                     ({'Kd': (1.0, 0.0, 1.0)}, 'Kd'), ({'Md': (1.0, 2.0)}, 'Md'),
                                     ({'Kd': float('nan')}, 'Kd'),
                                     ({'discretization': 'euler'}, 'discretization'),
                                     ({'length_unit': 'cm'}, 'length_unit'),
                                     ({'force_sign': 0}, 'force_sign')])
def test_params_validation_names_the_key(kw, key):
    assert refused_key(ImpedanceParams, **kw) == key


def test_scalar_gains_are_expanded_to_three_axes():
    p = ImpedanceParams(Md=5.0, Bd=(1, 2, 3))
    assert p.Md == (5.0, 5.0, 5.0) and p.Bd == (1.0, 2.0, 3.0)


@pytest.mark.parametrize('arg', range(7))
def test_bad_input_raises_and_leaves_the_state_unchanged(arg):
    good = [np.array([-3.0, 6.0, 0.0]), np.zeros(3), np.array([0.05, 0.07, 0.0]),
            np.array([0.05, 0.07, 0.0]), np.zeros(3), np.zeros(3), DT]
    c1 = ClassicalImpedanceController(ImpedanceParams(*FAST))
    c2 = ClassicalImpedanceController(ImpedanceParams(*FAST))
    c1.step(*good)
    c2.step(*good)
    bads = ([np.array([np.nan, 0.0, 0.0]), np.array([np.inf, 0.0, 0.0]), np.zeros(2),
             np.zeros((3, 1)), 'x'] if arg < 6 else [float('nan'), 0.0, -1e-3, np.zeros(2), 'x'])
    for bad in bads:
        args = list(good)
        args[arg] = bad
        with pytest.raises(InputError):
            c1.step(*args)
    np.testing.assert_array_equal(c1.step(*good), c2.step(*good))


JUNG = (0.002, 1.0, 0.0)                    # JungParams defaults: K = 0, fast pole at 500 1/s
CLOSED_FORM_CASES = [PAPER, FAST, (0.5, 5.0, 400.0), JUNG, (2.0, 4.0, 0.0), (1.0, 2.0, 1.0),
                     (1.0, 0.01, 100.0)]


def _cont2discrete(M, B, K, dt, method):
    a = np.array([[0.0, 1.0], [-K / M, -B / M]])
    b = np.array([[0.0], [1.0 / M]])
    ad, bd, cd, dd, _ = signal.cont2discrete((a, b, np.array([[1.0, 0.0]]), np.array([[0.0]])),
                                             dt, method=method)
    return ad, bd[:, 0], cd[0], float(dd[0, 0])


def _spectral_radius(M, B, K):
    return float(np.abs(np.roots([M, B, K])).max())


@pytest.mark.parametrize('method', ['zoh', 'tustin'])
@pytest.mark.parametrize('MBK', CLOSED_FORM_CASES)
def test_closed_form_discretization_equals_cont2discrete(MBK, method):
    rho = _spectral_radius(*MBK)
    # the control period, shorter and longer ones, and both sides of the ZOH series/closed-form
    # switch at rho dt = 1
    for dt in (1e-4, 1e-3, 1e-2, 0.1, (1 - 1e-9) / rho, (1 + 1e-9) / rho):
        ad, bd, cd, dd = (np.array(v) for v in discretize_impedance(*MBK, dt, method))
        ad_s, bd_s, cd_s, dd_s = _cont2discrete(*MBK, dt, DISCRETIZATIONS[method])
        assert ad.shape == (2, 2) and bd.shape == (2,) and cd.shape == (2,)
        # the state update's entries relative to their scale, each input gain relative to itself
        np.testing.assert_allclose(ad, ad_s, rtol=0, atol=1e-12 * np.abs(ad_s).max())
        np.testing.assert_allclose(bd, bd_s, rtol=1e-12)
        np.testing.assert_allclose(cd, cd_s, rtol=1e-12, atol=1e-15)
        assert dd == pytest.approx(dd_s, rel=1e-12, abs=1e-300)


def test_both_zoh_branches_are_exercised_by_the_cases():
    r = [_spectral_radius(*MBK) for MBK in CLOSED_FORM_CASES]
    assert min(r) * 1e-3 < 1.0 < max(r) * 0.1          # series at 1 ms, closed form at 0.1 s
    assert any(4 * K > B * B / M for M, B, K in CLOSED_FORM_CASES)   # complex poles
    assert any(K == 0.0 for _, _, K in CLOSED_FORM_CASES)


def test_discretize_rejects_an_unknown_method():
    with pytest.raises(ValueError):
        discretize_impedance(*FAST, DT, 'euler')


def test_the_impedance_node_does_not_import_scipy():
    """Memory (issue 7): scipy.signal alone is tens of MB of RSS; the closed forms need none."""
    code = ('import sys, impedance_controller.node, impedance_controller.stage; '
            'print(sorted(m for m in sys.modules if m.split(".")[0] == "scipy"))')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == '[]'
