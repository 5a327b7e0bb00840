"""Impedance control part (Eqs. 7-8): the filter shared by the classical, adaptive and Jung laws.

Eq. 7:  Md (Ẍr - Ẍd) + Bd (Ẋr - Ẋd) + Kd (Xr - Xd) = E,  with Xf = Xr - Xd in classical
impedance control, i.e. per axis (Eq. 8)

    Xf(s) = E(s) / (Md s² + Bd s + Kd).

Discretization: **exact zero-order hold** on E by default (``discretization='zoh'``): the
state z = [Xf, Ẋf] of each axis is propagated over the period by the matrix exponential of
the continuous system, so at the sample times the discrete filter *is* the continuous one
driven by the held input; ``step`` returns Xf at the end of the period over which the
current E is held. ``'tustin'`` (bilinear) is available for comparison; it returns the
trapezoidal estimate of Xf at the current sample. Both are written in closed form for the
2×2 system (``discretize_impedance``; the unit tests check them against
``scipy.signal.cont2discrete``), and the filter runs on plain floats.

Units: E in N; Md, Bd, Kd per axis in N·s²/u, N·s/u, N/u where u is the controller length
unit (``length_unit``, default 'mm': the paper's Md = 200, Bd = 3000, Kd = 100 are only
sensible in millimetres, see docs/deviations.md "Controller").
"""
from __future__ import annotations

import math

import numpy as np

#: discretization -> the ``scipy.signal.cont2discrete`` method it equals
DISCRETIZATIONS = {'zoh': 'zoh', 'tustin': 'bilinear'}

#: field constraints (``finger_core.validation.param``) of the impedance fields (Eqs. 7-8)
MD = {'description': 'desired inertia Md (N s^2/u) per axis', 'positive': True}
BD = {'description': 'desired damping Bd (N s/u) per axis', 'positive': True}
KD = {'description': 'desired stiffness Kd (N/u) per axis', 'positive': True}
DISCRETIZATION = {'description': "discretization of Eq. 8: 'zoh' (exact) or 'tustin'",
                  'choices': tuple(DISCRETIZATIONS)}


def _phi1(z: float, dt: float) -> float:
    """(e^(z dt) - 1) / z, the divided difference of s -> e^(s dt) on {0, z} (s; dt at z = 0)."""
    return dt if z == 0.0 else math.expm1(z * dt) / z


def _zoh_terms(p: float, k: float, dt: float):
    """e^(A dt) and ∫0^dt e^(A s) ds of A = [[0, 1], [-k, -p]] (p > 0 1/s, k >= 0 1/s²):
    returns (Φ11, Φ12, Φ22, E2) with Φ = e^(A dt), Φ21 = -k Φ12 and E2 = ∫0^dt Φ12 (s²).

    Φ12 = E1 and E2 are the divided differences of s -> e^(s dt) on {λ1, λ2} and on
    {0, λ1, λ2} (λ1, λ2 the roots of s² + p s + k), and by Cayley-Hamilton
    Φ11 = 1 - k E2, Φ22 = 1 - k E2 - p E1. For ρ dt <= 1 (ρ the spectral radius) E1, E2 are
    summed from their Taylor series, E1 = dt Σ c_m/(m+1)!, E2 = dt² Σ c_m/(m+2)!, with
    c_0 = 1, c_1 = -p dt, c_m = -p dt c_(m-1) - k dt² c_(m-2) (dt^m times the complete
    symmetric polynomial of degree m in λ1, λ2; 25 terms, remainder < 1e-24 relative): the
    closed forms below cancel for short periods. Otherwise, in closed form:

    * real roots (p² >= 4k), λ1 = -k/(a + r) the slow one, λ2 = -(a + r), a = p/2,
      r = sqrt(a² - k): E1 = e^(λ1 dt) φ1(λ2 - λ1), Φ11 = e^(λ1 dt) - λ1 E1,
      Φ22 = e^(λ2 dt) + λ1 E1, E2 = (E1 - φ1(λ1)) / λ2, φ1 of ``_phi1``;
    * complex roots -a ± iω: E1 = e^(-a dt) sin(ω dt)/ω,
      Φ11, Φ22 = e^(-a dt) (cos ω dt ± (a/ω) sin ω dt), E2 = (1 - Φ11)/k.
    """
    a = 0.5 * p
    disc = a * a - k
    rho = a + math.sqrt(disc) if disc >= 0.0 else math.sqrt(k)
    if rho * dt <= 1.0:
        pt, kt2 = p * dt, k * dt * dt
        c_prev, c = 0.0, 1.0
        s1 = s2 = 0.0
        f1, f2 = 1.0, 0.5          # 1/(m+1)!, 1/(m+2)!
        for m in range(25):
            s1 += c * f1
            s2 += c * f2
            c_prev, c = c, -pt * c - kt2 * c_prev
            f1 = f2
            f2 /= m + 3
        e1, e2 = dt * s1, dt * dt * s2
        a11 = 1.0 - k * e2
        return a11, e1, a11 - p * e1, e2
    if disc >= 0.0:
        r = math.sqrt(disc)
        lam2 = -(a + r)
        lam1 = -k / (a + r)        # -(a - r) without the cancellation
        x1 = math.exp(lam1 * dt)
        e1 = x1 * _phi1(lam2 - lam1, dt)
        return x1 - lam1 * e1, e1, math.exp(lam2 * dt) + lam1 * e1, (e1 - _phi1(lam1, dt)) / lam2
    w = math.sqrt(-disc)
    decay = math.exp(-a * dt)
    sw, cw = decay * math.sin(w * dt), decay * math.cos(w * dt)
    a11 = cw + (a / w) * sw
    return a11, sw / w, cw - (a / w) * sw, (1.0 - a11) / k


def discretize_impedance(M: float, B: float, K: float, dt: float, method: str = 'zoh'):
    """Discrete state space of Eq. 8, 1/(M s² + B s + K), over a period ``dt`` (s).

    Continuous state z = [xf, ẋf] (u, u/s): ż = A z + b E with A = [[0, 1], [-k, -p]],
    b = [0, 1/M], p = B/M, k = K/M (Eq. 8); output xf = [1, 0] z. Returns plain floats:
    ``Ad`` ((a11, a12), (a21, a22)), ``Bd`` (b1, b2), ``Cd`` (c1, c2), ``Dd``, the
    discrete system z' = Ad z + Bd E, y = Cd z + Dd E.

    * ``'zoh'`` (exact for a held input): Ad = e^(A dt) = [[1 - k E2, E1], [-k E1,
      1 - k E2 - p E1]], Bd = [E2, E1] / M, Cd = [1, 0], Dd = 0, with E1 = Φ12(dt) and
      E2 = ∫0^dt Φ12(s) ds: by Cayley-Hamilton e^(A t) = α(t) I + Φ12(t) A, and
      Bd = ∫0^dt e^(A s) b ds = [E2, E1] / M since Φ12' = Φ22. ``_zoh_terms`` evaluates
      Φ11, Φ12, Φ22 and E2 without cancellation.
    * ``'tustin'`` (bilinear, scipy's ``gbt`` with α = 1/2): with h = dt/2 and
      Δ = 1 + h p + h² k, Ad = [[1 + h p - h² k, 2h], [-2 h k, 1 - h p - h² k]] / Δ,
      Bd = (dt/M) [h, 1] / Δ, Cd = [1 + h p, h] / Δ, Dd = h² / (M Δ).

    M > 0, B > 0 (N·s²/u, N·s/u), K >= 0 (N/u; 0 allowed: pure M, B).
    """
    p, k = B / M, K / M
    if method == 'zoh':
        a11, e1, a22, e2 = _zoh_terms(p, k, dt)
        return ((a11, e1), (-k * e1, a22)), (e2 / M, e1 / M), (1.0, 0.0), 0.0
    if method != 'tustin':
        raise ValueError(f'unknown discretization {method!r} (known: {sorted(DISCRETIZATIONS)})')
    h = 0.5 * dt
    hp, h2k = h * p, h * h * k
    det = 1.0 + hp + h2k
    ad = ((1.0 + hp - h2k) / det, 2.0 * h / det), (-2.0 * h * k / det, (1.0 - hp - h2k) / det)
    g = dt / M / det
    return ad, (h * g, g), ((1.0 + hp) / det, h / det), h * h / (M * det)


class ImpedanceFilter:
    """Eq. 8 on three independent axes: Xf (3,) u from E (3,) N, discretized per ``method``.

    ``M``, ``B`` (3,) > 0 and ``K`` (3,) >= 0 in controller units. ``step(u, dt)`` returns Xf
    as 3 floats (u): for 'zoh' the exact response at t + dt to ``u`` held over [t, t + dt];
    for 'tustin' y_k = Cd z_k + Dd u_k. The discretization is cached per ``dt``; the state
    of each axis is a pair of floats [xf, ẋf] (``z`` shows them as a (3, 2) array).
    """

    def __init__(self, M, B, K, method: str = 'zoh'):
        self.method = method
        self.set_gains(M, B, K)
        self.reset()

    def reset(self) -> None:
        self._z = ((0.0, 0.0),) * 3      # per axis (xf, ẋf)
        self.y = (0.0, 0.0, 0.0)

    def set_gains(self, M, B, K, method: str | None = None) -> None:
        """New M, B, K (3,) (and method), keeping the state [xf, ẋf] of every axis."""
        self.M, self.B, self.K = (np.asarray(v, dtype=float).reshape(3) for v in (M, B, K))
        if method is not None:
            self.method = method
        self._dt = None

    def _discretize(self, dt: float):
        """Per axis the flat tuple (a11, a12, a21, a22, b1, b2, c1, c2, dd) for ``dt``."""
        if dt != self._dt:
            mats = []
            for i in range(3):
                ((a1, a2), (a3, a4)), (b1, b2), (c1, c2), dd = discretize_impedance(
                    float(self.M[i]), float(self.B[i]), float(self.K[i]), dt, self.method)
                mats.append((a1, a2, a3, a4, b1, b2, c1, c2, dd))
            self._mats = mats
            self._dt = dt
        return self._mats

    def step(self, u, dt: float) -> tuple:
        """Eq. 8: advance one period with input ``u`` (3 floats, N); returns Xf (3 floats, u)."""
        mats = self._discretize(dt)
        z, y = [], []
        zoh = self.method == 'zoh'
        for (a11, a12, a21, a22, b1, b2, c1, c2, dd), (x, v), ui in zip(mats, self._z, u):
            if not zoh:
                y.append((c1 * x + c2 * v) + dd * ui)
            x, v = (a11 * x + a12 * v) + b1 * ui, (a21 * x + a22 * v) + b2 * ui
            if zoh:
                y.append(x)
            z.append((x, v))
        self._z = tuple(z)
        self.y = y = tuple(y)
        return y

    @property
    def z(self) -> np.ndarray:
        """The state [xf, ẋf] of each axis, (3, 2) (u, u/s)."""
        return np.array(self._z)

    @property
    def velocity(self) -> np.ndarray:
        """Ẋf (3,) u/s at the end of the last period (the filter state; exact for 'zoh')."""
        return np.array([v for _, v in self._z])

