"""Forward kinematics of the three-DOF finger (Eq. 12) and its Jacobians.

Frames follow Fig. 7 / Table 1: the base frame O0 (``finger_base``); links extend along
local +y; θ1 rotates about x, θ2..θ4 about z. Positions in metres, angles in radians.
"""
from __future__ import annotations

import math

import numpy as np

from .coupling import dtheta4_dtheta3, theta4_from_theta3
from .geometry import CouplingParams, FingerGeometry


def eq12(t1: float, t2: float, t3: float, t4: float, g: FingerGeometry = FingerGeometry()):
    """Eq. 12 (A = A1 A2 A3 A4 A5, the fingertip in the base frame O0) in closed form, plain
    floats, θ1..θ4 rad: the fingertip position (x, y, z) m and the
    Jacobian ∂X/∂θ (m/rad) as ``(j1, j2, j3)``, the rows of x, y, z, each 4 floats.

    With the planar chain v = L1 ŷ + Rz(θ2)(L2 ŷ + Rz(θ3)(L3 ŷ + Rz(θ4) L4 ŷ)),
    position = L0 ŷ + Rx(θ1) v; the partials of (vx, vy) w.r.t. θ2, θ3, θ4 are sums of the
    same link terms. The one implementation of Eq. 12 (``forward_kinematics``,
    ``jacobian`` and ``forward_kinematics_rate`` are views of it).
    """
    a3 = t2 + t3
    a4 = a3 + t4
    s1, c1 = math.sin(t1), math.cos(t1)
    L2, L3, L4 = g.L2, g.L3, g.L4
    c2, c3, c4 = L2 * math.cos(t2), L3 * math.cos(a3), L4 * math.cos(a4)
    s2, s3, s4 = L2 * math.sin(t2), L3 * math.sin(a3), L4 * math.sin(a4)
    vx = -(s2 + s3 + s4)
    vy = g.L1 + c2 + c3 + c4
    # partials of (vx, vy) w.r.t. θ2, θ3, θ4
    dx2, dx3, dx4 = -(c2 + c3 + c4), -(c3 + c4), -c4
    dy2, dy3, dy4 = vx, -(s3 + s4), -s4
    pos = (vx, g.L0 + vy * c1, vy * s1)
    jac = ((0.0, dx2, dx3, dx4),
           (-vy * s1, dy2 * c1, dy3 * c1, dy4 * c1),
           (vy * c1, dy2 * s1, dy3 * s1, dy4 * s1))
    return pos, jac


def forward_kinematics(theta, g: FingerGeometry = FingerGeometry()) -> np.ndarray:
    """Eq. 12: fingertip position [x, y, z] (3,) m in the base frame from θ (4,) rad
    (the position of :func:`eq12` as an array)."""
    t1, t2, t3, t4 = map(float, theta)
    return np.array(eq12(t1, t2, t3, t4, g)[0])


def jacobian(theta, g: FingerGeometry = FingerGeometry()) -> np.ndarray:
    """Positional Jacobian ∂X/∂θ of Eq. 12, shape (3, 4), m/rad, θ (4,) rad (θ4 free)."""
    t1, t2, t3, t4 = map(float, theta)
    return np.array(eq12(t1, t2, t3, t4, g)[1])


def forward_kinematics_rate(theta, theta_dot, g: FingerGeometry = FingerGeometry()):
    """Eq. 12 and its rate: X = FK(θ) (3,) m and Ẋ = J(θ) θ̇ (3,) m/s, as two 3-tuples of
    plain floats, for θ (4,) rad and θ̇ (4,) rad/s (any sequences of 4 numbers; θ4 free).

    The per-step path of the impedance controller: no numpy, one evaluation of the link
    terms for both. Ẋ_i = Σ_k J_ik θ̇_k summed in k order. No finiteness check (NaN in, NaN
    out); a sequence of the wrong length raises ValueError.
    """
    t1, t2, t3, t4 = theta
    w1, w2, w3, w4 = theta_dot
    pos, (j1, j2, j3) = eq12(float(t1), float(t2), float(t3), float(t4), g)
    return pos, (j1[0] * w1 + j1[1] * w2 + j1[2] * w3 + j1[3] * w4,
                 j2[0] * w1 + j2[1] * w2 + j2[2] * w3 + j2[3] * w4,
                 j3[0] * w1 + j3[1] * w2 + j3[2] * w3 + j3[3] * w4)


def coupled_joints(theta3_vec, p: CouplingParams = CouplingParams()) -> np.ndarray:
    """Full joint vector (4,) rad from the three actuated angles (θ1, θ2, θ3) via Eq. 17."""
    t1, t2, t3 = (float(v) for v in theta3_vec)
    return np.array([t1, t2, t3, theta4_from_theta3(t3, p)])


def coupled_forward_kinematics(theta3_vec, g: FingerGeometry = FingerGeometry(),
                               p: CouplingParams = CouplingParams()) -> np.ndarray:
    """Fingertip position (3,) m from (θ1, θ2, θ3) (3,) rad, θ4 coupled by Eq. 17."""
    return forward_kinematics(coupled_joints(theta3_vec, p), g)


def coupled_jacobian(theta3_vec, g: FingerGeometry = FingerGeometry(),
                     p: CouplingParams = CouplingParams()) -> np.ndarray:
    """Jacobian of the coupled FK w.r.t. (θ1, θ2, θ3), shape (3, 3), m/rad."""
    q = coupled_joints(theta3_vec, p)
    j4 = jacobian(q, g)
    j = j4[:, :3].copy()
    j[:, 2] += j4[:, 3] * dtheta4_dtheta3(q[2], p)
    return j
