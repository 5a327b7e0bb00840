"""Forward kinematics of the three-DOF finger (Eq. 12) and its Jacobians.

Frames follow Fig. 7 / Table 1: the base frame O0 (``finger_base``); links extend along
local +y; θ1 rotates about x, θ2..θ4 about z. Positions in metres, angles in radians.
"""
from __future__ import annotations

import math

import numpy as np

from .coupling import dtheta4_dtheta3, theta4_from_theta3
from .geometry import CouplingParams, FingerGeometry


def _rx(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rz(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def transforms(theta, g: FingerGeometry = FingerGeometry()) -> list[np.ndarray]:
    """The five homogeneous transforms A1..A5 of Eq. 12, each (4, 4), for θ of shape (4,) rad."""
    t1, t2, t3, t4 = (float(v) for v in theta)
    mats = []
    for rot, length in ((_rx(t1), g.L0), (_rz(t2), g.L1), (_rz(t3), g.L2), (_rz(t4), g.L3),
                        (np.eye(3), g.L4)):
        a = np.eye(4)
        a[:3, :3] = rot
        a[1, 3] = length
        mats.append(a)
    return mats


def fk_transform(theta, g: FingerGeometry = FingerGeometry()) -> np.ndarray:
    """Eq. 12: A = A1 A2 A3 A4 A5, the fingertip pose in the base frame, shape (4, 4)."""
    a = np.eye(4)
    for m in transforms(theta, g):
        a = a @ m
    return a


def forward_kinematics(theta, g: FingerGeometry = FingerGeometry()) -> np.ndarray:
    """Eq. 12: fingertip position [x, y, z] (3,) m in the base frame from θ (4,) rad.

    Closed form of A1..A5: with the planar chain
    v = L1 ŷ + Rz(θ2)(L2 ŷ + Rz(θ3)(L3 ŷ + Rz(θ4) L4 ŷ)), position = L0 ŷ + Rx(θ1) v.
    """
    t1, t2, t3, t4 = (float(v) for v in theta)
    a2, a3, a4 = t2, t2 + t3, t2 + t3 + t4
    vx = -(g.L2 * math.sin(a2) + g.L3 * math.sin(a3) + g.L4 * math.sin(a4))
    vy = g.L1 + g.L2 * math.cos(a2) + g.L3 * math.cos(a3) + g.L4 * math.cos(a4)
    return np.array([vx, g.L0 + vy * math.cos(t1), vy * math.sin(t1)])


def jacobian(theta, g: FingerGeometry = FingerGeometry()) -> np.ndarray:
    """Positional Jacobian ∂X/∂θ of Eq. 12, shape (3, 4), m/rad, θ (4,) rad (θ4 free)."""
    t1, t2, t3, t4 = (float(v) for v in theta)
    a2, a3, a4 = t2, t2 + t3, t2 + t3 + t4
    s1, c1 = math.sin(t1), math.cos(t1)
    vy = g.L1 + g.L2 * math.cos(a2) + g.L3 * math.cos(a3) + g.L4 * math.cos(a4)
    # partials of (vx, vy) w.r.t. θ2, θ3, θ4
    dvx = [-(g.L2 * math.cos(a2) + g.L3 * math.cos(a3) + g.L4 * math.cos(a4)),
           -(g.L3 * math.cos(a3) + g.L4 * math.cos(a4)),
           -(g.L4 * math.cos(a4))]
    dvy = [-(g.L2 * math.sin(a2) + g.L3 * math.sin(a3) + g.L4 * math.sin(a4)),
           -(g.L3 * math.sin(a3) + g.L4 * math.sin(a4)),
           -(g.L4 * math.sin(a4))]
    j = np.zeros((3, 4))
    j[1, 0] = -vy * s1
    j[2, 0] = vy * c1
    for k in range(3):
        j[0, k + 1] = dvx[k]
        j[1, k + 1] = dvy[k] * c1
        j[2, k + 1] = dvy[k] * s1
    return j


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
