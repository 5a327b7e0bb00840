"""IK (Eqs. 13-17): round trip over the workspace, agreement of the two paths, warm start,
unreachable targets, the equations themselves, Jacobian vs finite differences."""
import math

import numpy as np
import pytest
from finger_core.coupling import theta4_from_theta3
from finger_core.errors import InputError
from finger_core.geometry import FingerGeometry
from finger_core.kinematics import coupled_forward_kinematics, forward_kinematics
from finger_core.testing import refused_key

from ik_solver.solver import IKParams, IKResult, IKSolver, IKStatus

LO = np.array([-0.35, -1.6, -1.6])
HI = np.array([0.35, 0.3, 0.0])


def _workspace(n, seed=0):
    rng = np.random.default_rng(seed)
    grid = [np.array([a, b, c]) for a in (-0.3, 0.0, 0.3) for b in (-1.5, -0.8, -0.1, 0.25)
            for c in (-1.55, -1.0, -0.4, -0.05)]
    return grid + [rng.uniform(LO, HI) for _ in range(n)]


@pytest.mark.parametrize('method', ['newton', 'scipy'])
def test_fk_of_ik_is_the_target_over_the_workspace(method):
    ik = IKSolver(IKParams(method=method))
    rng = np.random.default_rng(1)
    for q in _workspace(150):
        x = coupled_forward_kinematics(q)
        seed = np.clip(q + rng.normal(0.0, 0.15, 3), LO, HI)
        r = ik.solve(x, seed=seed)
        assert r.status is IKStatus.OK, (q, r)
        assert np.linalg.norm(forward_kinematics(r.theta) - x) < 1e-9
        assert r.residual < 1e-9
        assert r.theta[3] == theta4_from_theta3(r.theta[2])
        np.testing.assert_allclose(r.theta[:3], q, atol=1e-6)


def test_both_paths_agree_to_a_microradian():
    newton, scipy_ = IKSolver(IKParams(method='newton')), IKSolver(IKParams(method='scipy'))
    rng = np.random.default_rng(2)
    worst = 0.0
    for q in _workspace(150, seed=3):
        x = coupled_forward_kinematics(q)
        seed = np.clip(q + rng.normal(0.0, 0.15, 3), LO, HI)
        a, b = newton.solve(x, seed=seed), scipy_.solve(x, seed=seed)
        worst = max(worst, float(np.abs(a.theta - b.theta).max()))
    assert worst < 1e-6


def test_cold_start_from_the_default_seed():
    for q in _workspace(40, seed=4):
        r = IKSolver().solve(coupled_forward_kinematics(q))
        assert r.ok and r.residual < 1e-9


def test_warm_start_along_the_paper_trajectory_needs_few_iterations():
    from_q = np.zeros(3)
    to_q = np.array([0.0, -0.17, -1.25])
    for method in ('newton', 'scipy'):
        ik = IKSolver(IKParams(method=method))
        ik.reset(seed=from_q)
        its = []
        for t in np.arange(0.0, 0.5, 0.001):
            tau = t / 0.5
            q = from_q + (to_q - from_q) * tau ** 3 * (10 - 15 * tau + 6 * tau ** 2)
            r = ik.solve(coupled_forward_kinematics(q))
            assert r.ok and r.residual < 1e-9
            its.append(r.iterations)
        if method == 'newton':
            assert max(its) <= 8 and np.mean(its) < 5


@pytest.mark.parametrize('method', ['newton', 'scipy'])
@pytest.mark.parametrize('x', [[0.0, 0.3, 0.0], [0.0, 0.13, 0.0], [0.0, 0.1, 0.05],
                               [1e3, -1e3, 5e2], [0.0, 0.021, 0.0], [0.0, 0.0, 0.0]])
def test_unreachable_targets_give_the_nearest_point_and_a_flag(method, x):
    r = IKSolver(IKParams(method=method)).solve(x)
    assert r.status is IKStatus.CLAMPED
    assert np.all(np.isfinite(r.theta)) and math.isfinite(r.residual) and r.residual > 1e-6
    assert np.all(r.theta[:3] >= LO - 1e-15) and np.all(r.theta[:3] <= HI + 1e-15)
    assert r.residual == pytest.approx(np.linalg.norm(forward_kinematics(r.theta) - x), rel=1e-12)
    # locally nearest: no feasible neighbour is closer
    rng = np.random.default_rng(5)
    for _ in range(50):
        q = np.clip(r.theta[:3] + rng.normal(0.0, 1e-3, 3), LO, HI)
        assert np.linalg.norm(coupled_forward_kinematics(q) - x) >= r.residual - 1e-12


def test_both_paths_agree_just_outside_the_workspace():
    newton, scipy_ = IKSolver(IKParams(method='newton')), IKSolver(IKParams(method='scipy'))
    clamped = 0
    for q in ([0.0, 0.0, 0.0], [0.35, -0.5, -0.6], [0.1, 0.3, -0.8], [0.0, -1.6, -1.6]):
        q = np.array(q)
        x0 = coupled_forward_kinematics(q)
        # step outward: beyond the reach or across the active joint limit
        x = x0 + 2e-3 * (x0 - np.array([0.0, 0.021, 0.0])) / np.linalg.norm(x0 - [0.0, 0.021, 0.0])
        a, b = newton.solve(x, seed=q), scipy_.solve(x, seed=q)
        if a.ok:
            continue
        clamped += 1
        assert a.status is b.status is IKStatus.CLAMPED
        assert a.residual == pytest.approx(b.residual, abs=1e-12)
        np.testing.assert_allclose(a.theta, b.theta, atol=1e-8)
    assert clamped == 2            # beyond full extension, and past both flexion limits


def test_warm_start_is_kept_and_reset_forgets_it():
    ik = IKSolver()
    q = np.array([0.1, -0.6, -0.9])
    r1 = ik.solve(coupled_forward_kinematics(q))
    r2 = ik.solve(coupled_forward_kinematics(q))
    assert r2.iterations == 0 and r2.ok
    np.testing.assert_array_equal(r1.theta, r2.theta)
    ik.reset()
    assert ik.solve(coupled_forward_kinematics(q)).iterations > 0


def test_theta1_closed_form_satisfies_eq_13():
    g = FingerGeometry()
    for q in _workspace(30, seed=6):
        x, y, z = coupled_forward_kinematics(q)
        t1 = IKSolver().solve([x, y, z]).theta[0]
        assert abs(-y * math.sin(t1) + z * math.cos(t1) + g.L0 * math.sin(t1)) < 1e-15


def test_eqs_14_to_16_vanish_at_the_solution():
    ik = IKSolver()
    g = FingerGeometry()
    for q in _workspace(30, seed=7):
        x, y, z = coupled_forward_kinematics(q)
        c1, s1 = math.cos(q[0]), math.sin(q[0])
        q2 = y * c1 + z * s1 - g.L0 * c1
        np.testing.assert_allclose(ik._eqs_14_16(q[1:], x, q2), 0.0, atol=1e-15)
        # the misprinted q2 (L1 cos θ1) does not vanish
        q2_printed = y * c1 + z * s1 - g.L1 * c1
        assert np.abs(ik._eqs_14_16(q[1:], x, q2_printed)).max() > 1e-4


def test_planar_jacobian_matches_finite_differences():
    ik = IKSolver()
    h = 1e-7
    for q in _workspace(20, seed=8):
        _, t2, t3 = q
        t3 = min(t3, -2 * h)                  # Eq. 17 has a kink at θ3 = 0
        a, b, c, d = ik._planar_jac(t2, t3)
        f = ik._planar_fk
        col2 = (np.array(f(t2 + h, t3)) - np.array(f(t2 - h, t3))) / (2 * h)
        col3 = (np.array(f(t2, t3 + h)) - np.array(f(t2, t3 - h))) / (2 * h)
        np.testing.assert_allclose([[a, b], [c, d]], np.column_stack([col2, col3]), atol=1e-8)


def test_bad_input_raises_never_nan():
    ik = IKSolver()
    for bad in ([np.nan, 0.1, 0.0], [0.0, 0.1], 'x', [np.inf, 0, 0]):
        with pytest.raises(InputError):
            ik.solve(bad)
    with pytest.raises(InputError):
        ik.solve([0.05, 0.07, 0.0], seed=[np.nan, 0, 0])
    with pytest.raises(InputError):
        ik.reset(seed=[0.0, 0.0])
    r = ik.solve([0.05, 0.07, 0.0])
    assert isinstance(r, IKResult) and np.all(np.isfinite(r.theta))


@pytest.mark.parametrize('kw, key', [({'method': 'fsolve'}, 'method'),
                                     ({'theta2_limits': (0.3, -1.6)}, 'theta2_limits'),
                                     ({'theta3_limits': (-1.6, 0.2)}, 'theta3_limits'),
                                     ({'tolerance': 0.0}, 'tolerance'),
                                     ({'max_iterations': 0}, 'max_iterations'),
                                     ({'initial_seed': (0.0, 0.0)}, 'initial_seed')])
def test_params_validation_names_the_key(kw, key):
    assert refused_key(IKParams, **kw) == key


def test_custom_limits_are_respected():
    p = IKParams(theta2_limits=(-1.0, 0.0))
    q = np.array([0.0, -1.3, -0.5])
    r = IKSolver(p).solve(coupled_forward_kinematics(q))
    assert r.status is IKStatus.CLAMPED and r.theta[1] >= -1.0


def test_set_params_keeps_the_warm_start():
    a, b = IKSolver(IKParams()), IKSolver(IKParams())
    x = forward_kinematics(np.array([0.05, -0.3, -0.9, theta4_from_theta3(-0.9)]))
    a.solve(x)
    b.solve(x)
    a.set_params(IKParams(tolerance=1e-10))
    assert a.params.tolerance == 1e-10
    y = forward_kinematics(np.array([0.06, -0.32, -0.95, theta4_from_theta3(-0.95)]))
    ra, rb = a.solve(y), b.solve(y)
    np.testing.assert_allclose(ra.theta, rb.theta, atol=1e-9)
    assert ra.iterations == rb.iterations           # warm-started from the same solution
    c = IKSolver(IKParams(tolerance=1e-10))        # a cold start needs more iterations
    assert c.solve(y).iterations > ra.iterations
