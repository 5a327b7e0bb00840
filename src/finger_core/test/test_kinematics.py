import numpy as np
import pytest

from finger_core.coupling import dtheta4_dtheta3, fit_polynomial, theta4_from_theta3
from finger_core.geometry import CouplingParams, FingerGeometry
from finger_core.kinematics import (coupled_forward_kinematics, coupled_jacobian,
                                    eq12, forward_kinematics, forward_kinematics_rate,
                                    jacobian)

RNG = np.random.default_rng(0)


def random_q(n):
    lo = np.array([-0.35, -1.6, -1.6, -1.0])
    hi = np.array([0.35, 0.3, 0.0, 0.0])
    return lo + (hi - lo) * RNG.random((n, 4))


def transforms(theta, g: FingerGeometry = FingerGeometry()) -> list[np.ndarray]:
    """Test oracle: the five homogeneous transforms A1..A5 of Eq. 12 as printed, each (4, 4)."""
    def rx(t):
        c, s = np.cos(t), np.sin(t)
        return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])

    def rz(t):
        c, s = np.cos(t), np.sin(t)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    mats = []
    for rot, length in ((rx(theta[0]), g.L0), (rz(theta[1]), g.L1), (rz(theta[2]), g.L2),
                        (rz(theta[3]), g.L3), (np.eye(3), g.L4)):
        a = np.eye(4)
        a[:3, :3] = rot
        a[1, 3] = length
        mats.append(a)
    return mats


def test_closed_form_equals_product_of_eq12_matrices():
    for q in random_q(200):
        a = np.linalg.multi_dot(transforms(q))
        assert np.allclose(a[:3, 3], forward_kinematics(q), atol=1e-15)
        pos, jac = eq12(*map(float, q))
        assert np.array(pos).tolist() == forward_kinematics(q).tolist()
        assert np.array(jac).tolist() == jacobian(q).tolist()


def test_zero_pose_points_along_y():
    g = FingerGeometry()
    assert np.allclose(forward_kinematics(np.zeros(4)), [0, g.L0 + g.L1 + g.L2 + g.L3 + g.L4, 0])


def test_eq13_holds_for_every_pose():
    g = FingerGeometry()
    for q in random_q(200):
        x, y, z = forward_kinematics(q)
        assert abs(-y * np.sin(q[0]) + z * np.cos(q[0]) + g.L0 * np.sin(q[0])) < 1e-15


def test_eq15_distance_joint3_to_tip():
    """Eq. 15's right-hand side: |tip - joint 3|² = L3² + L4² + 2 L3 L4 cos θ4."""
    g = FingerGeometry()
    for q in random_q(200):
        a = transforms(q, g)
        j3 = (a[0] @ a[1] @ a[2])[:3, 3]
        d2 = np.sum((forward_kinematics(q, g) - j3) ** 2)
        assert d2 == pytest.approx(g.L3 ** 2 + g.L4 ** 2 + 2 * g.L3 * g.L4 * np.cos(q[3]), rel=1e-12)


def test_jacobian_matches_finite_differences():
    eps = 1e-7
    for q in random_q(50):
        num = np.column_stack([(forward_kinematics(q + eps * e) - forward_kinematics(q - eps * e)) / (2 * eps)
                               for e in np.eye(4)])
        assert np.abs(jacobian(q) - num).max() < 1e-8


def test_rate_is_fk_and_jacobian_times_joint_velocity_in_floats():
    g = FingerGeometry(L4=0.025)
    for q in random_q(200):
        qd = RNG.normal(0.0, 3.0, 4)
        x, xdot = forward_kinematics_rate(q.tolist(), tuple(qd.tolist()), g)
        assert all(type(v) is float for v in x + xdot)
        assert np.array_equal(np.array(x), forward_kinematics(q, g))      # the same Eq. 12
        # J θ̇ summed in column order; numpy's matmul may round differently by an ulp
        np.testing.assert_allclose(xdot, jacobian(q, g) @ qd, rtol=1e-13, atol=1e-17)
    with pytest.raises(ValueError):
        forward_kinematics_rate([0.0, 0.0, 0.0], [0.0] * 4)


def test_coupled_jacobian_matches_finite_differences():
    eps = 1e-7
    for q in random_q(50):
        q3 = q[:3]
        num = np.column_stack([(coupled_forward_kinematics(q3 + eps * e) - coupled_forward_kinematics(q3 - eps * e)) / (2 * eps)
                               for e in np.eye(3)])
        assert np.abs(coupled_jacobian(q3) - num).max() < 1e-7


def test_eq17_values_and_branch():
    assert theta4_from_theta3(0.0) == pytest.approx(-0.0056, abs=5e-4)
    assert theta4_from_theta3(-1.25) == pytest.approx(-0.612, abs=2e-3)
    printed = CouplingParams(branch=1)
    assert theta4_from_theta3(-1.25, printed) == pytest.approx(0.612, abs=2e-3)
    # flexes with the middle joint: monotonic over the range
    t = np.linspace(-1.6, 0.0, 400)
    th4 = np.array([theta4_from_theta3(v) for v in t])
    assert np.all(np.diff(th4) > 0)


def test_eq17_derivative_matches_finite_differences():
    for t in np.linspace(-1.55, -0.01, 60):
        num = (theta4_from_theta3(t + 1e-7) - theta4_from_theta3(t - 1e-7)) / 2e-7
        assert dtheta4_dtheta3(t) == pytest.approx(num, abs=1e-6)


def test_polynomial_fit_error_is_small():
    coeffs, err = fit_polynomial(lo=-1.6, hi=0.0, degree=4)
    assert coeffs.shape == (5,)
    assert err < 1e-3
