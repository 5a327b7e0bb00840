"""Coupled distal joint of the three-DOF finger: θ4 as a function of θ3 (Eq. 17)."""
from __future__ import annotations

import math

import numpy as np

from .geometry import CouplingParams


def _terms(theta3: float, p: CouplingParams):
    """L, cos α and the signed angle γ between L and L3 (acos(...) of Eq. 17 equals |γ|)."""
    s3, c3 = math.sin(theta3), math.cos(theta3)
    L = math.sqrt(p.rp ** 2 + p.L3 ** 2 - 2.0 * p.rp * p.L3 * c3)
    u = (p.rt ** 2 + L ** 2 - p.Lg ** 2) / (2.0 * p.rt * L)
    a, b = p.rp * s3, p.L3 - p.rp * c3
    gamma = math.atan2(a, b)
    return s3, c3, L, u, a, b, gamma


def theta4_from_theta3(theta3: float, p: CouplingParams = CouplingParams()) -> float:
    """Eq. 17: distal joint angle θ4 (rad) from the middle joint angle θ3 (rad).

    L = sqrt(rp² + L3² - 2 rp L3 cos θ3); α = acos((rt² + L² - Lg²)/(2 rt L));
    β = α - acos((L² + L3² - rp²)/(2 L L3)); θ4 = branch · (π - ρ - β).
    The second arccosine is evaluated as |γ| with γ = atan2(rp sin θ3, L3 - rp cos θ3)
    (the same angle, by the law of cosines, without arccos' loss of precision near 1).
    Scalars in, scalar out. Raises ValueError if the linkage cannot close (|cos α| > 1).
    """
    _, _, _, u, _, _, gamma = _terms(float(theta3), p)
    if abs(u) > 1.0:
        raise ValueError(f'Eq. 17 linkage does not close at theta3={theta3!r} rad')
    beta = math.acos(u) - abs(gamma)
    return p.branch * (math.pi - p.rho - beta)


def dtheta4_dtheta3(theta3: float, p: CouplingParams = CouplingParams()) -> float:
    """Analytic derivative dθ4/dθ3 of Eq. 17 (dimensionless), scalar.

    Eq. 17 is even in θ3 with a kink at θ3 = 0; at exactly 0 the flexion-side (θ3 → 0⁻)
    derivative is returned, the side the joint range uses.
    """
    theta3 = float(theta3)
    s3, c3, L, u, a, b, gamma = _terms(theta3, p)
    dL = p.rp * p.L3 * s3 / L
    # u = (rt² + L² - Lg²) / (2 rt L)  ->  du/dL = 1/(2 rt) - (rt² - Lg²)/(2 rt L²)
    du = (1.0 / (2.0 * p.rt) - (p.rt ** 2 - p.Lg ** 2) / (2.0 * p.rt * L ** 2)) * dL
    dalpha = -du / math.sqrt(max(1e-300, 1.0 - u * u))
    dgamma = (b * p.rp * c3 - a * p.rp * s3) / (a * a + b * b)
    sgn = 1.0 if gamma > 0.0 else -1.0
    dbeta = dalpha - sgn * dgamma
    return -p.branch * dbeta


def fit_polynomial(p: CouplingParams = CouplingParams(), lo: float = -1.6, hi: float = 0.0,
                   degree: int = 4, samples: int = 2001):
    """Least-squares polynomial θ4 ≈ Σ c_i θ3^i over [lo, hi] rad (for MuJoCo's joint equality).

    Returns ``(coeffs, max_abs_error)`` with ``coeffs`` of shape (degree+1,), lowest order
    first (MuJoCo ``polycoef`` order), and the maximum fit error in rad over the samples.
    """
    x = np.linspace(lo, hi, samples)
    y = np.array([theta4_from_theta3(t, p) for t in x])
    coeffs = np.polynomial.polynomial.polyfit(x, y, degree)
    err = float(np.max(np.abs(np.polynomial.polynomial.polyval(x, coeffs) - y)))
    return coeffs, err
