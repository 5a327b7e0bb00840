"""Impedance control part (Eqs. 7-8) and the classical impedance controller (ΔX = 0).

Eq. 7:  Md (Ẍr - Ẍd) + Bd (Ẋr - Ẋd) + Kd (Xr - Xd) = E,  with Xf = Xr - Xd in classical
impedance control, i.e. per axis (Eq. 8)

    Xf(s) = E(s) / (Md s² + Bd s + Kd).

Discretization: **exact zero-order hold** on E by default (``discretization='zoh'``): the
state z = [Xf, Ẋf] of each axis is propagated over the period by the matrix exponential of
the continuous system (``scipy.signal.cont2discrete(..., 'zoh')``), so at the sample times
the discrete filter *is* the continuous one driven by the held input; ``step`` returns
Xf at the end of the period over which the current E is held. ``'tustin'`` (bilinear) is
available for comparison; it returns the trapezoidal estimate of Xf at the current sample.

Units: E in N; Md, Bd, Kd per axis in N·s²/u, N·s/u, N/u where u is the controller length
unit (``length_unit``, default 'mm': the paper's Md = 200, Bd = 3000, Kd = 100 are only
sensible in millimetres, see docs/deviations.md "Controller").
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import cont2discrete

from .common import ForceController, check_common, diag3, require

DISCRETIZATIONS = {'zoh': 'zoh', 'tustin': 'bilinear'}


def discretize_impedance(M: float, B: float, K: float, dt: float, method: str = 'zoh'):
    """Discrete state-space (Ad (2,2), Bd (2,), Cd (2,), Dd float) of 1/(M s² + B s + K).

    Continuous state z = [xf, ẋf]: ż = [[0, 1], [-K/M, -B/M]] z + [0, 1/M] E (Eq. 8).
    ``method`` 'zoh' (exact for a held input) or 'tustin'. K may be 0 (pure M, B), M > 0.
    """
    a = np.array([[0.0, 1.0], [-K / M, -B / M]])
    b = np.array([[0.0], [1.0 / M]])
    c = np.array([[1.0, 0.0]])
    d = np.array([[0.0]])
    ad, bd, cd, dd, _ = cont2discrete((a, b, c, d), dt, method=DISCRETIZATIONS[method])
    return ad, bd[:, 0], cd[0], float(dd[0, 0])


class ImpedanceFilter:
    """Eq. 8 on three independent axes: Xf (3,) u from E (3,) N, discretized per ``method``.

    ``M``, ``B`` (3,) > 0 and ``K`` (3,) >= 0 in controller units. ``step(u, dt)`` returns Xf
    (3,) u: for 'zoh' the exact response at t + dt to ``u`` held over [t, t + dt]; for
    'tustin' y_k = Cd z_k + Dd u_k. The discretization is cached per ``dt``.
    """

    def __init__(self, M, B, K, method: str = 'zoh'):
        self.M, self.B, self.K = (np.asarray(v, dtype=float).reshape(3) for v in (M, B, K))
        self.method = method
        self._dt = None
        self._mats = None
        self.reset()

    def reset(self) -> None:
        self.z = np.zeros((3, 2))   # per axis [xf, ẋf]
        self.y = np.zeros(3)

    def set_gains(self, M, B, K, method: str | None = None) -> None:
        """New M, B, K (3,) (and method), keeping the state [xf, ẋf] of every axis."""
        self.M, self.B, self.K = (np.asarray(v, dtype=float).reshape(3) for v in (M, B, K))
        if method is not None:
            self.method = method
        self._dt = None

    def _discretize(self, dt: float):
        if dt != self._dt:
            self._mats = [discretize_impedance(self.M[i], self.B[i], self.K[i], dt, self.method)
                          for i in range(3)]
            self._dt = dt
        return self._mats

    def step(self, u: np.ndarray, dt: float) -> np.ndarray:
        """Eq. 8: advance one period with input ``u`` (3,) N; returns Xf (3,) u."""
        mats = self._discretize(dt)
        y = np.empty(3)
        for i, (ad, bd, cd, dd) in enumerate(mats):
            z = self.z[i]
            if self.method == 'zoh':
                z = ad @ z + bd * u[i]
                y[i] = z[0]
            else:
                y[i] = cd @ z + dd * u[i]
                z = ad @ z + bd * u[i]
            self.z[i] = z
        self.y = y
        return y

    @property
    def velocity(self) -> np.ndarray:
        """Ẋf (3,) u/s at the end of the last period (the filter state; exact for 'zoh')."""
        return self.z[:, 1].copy()


@dataclass(frozen=True)
class ImpedanceParams:
    """Classical impedance controller (Eqs. 7-8 with ΔX = 0); defaults are Section 4.1's.

    Md, Bd, Kd: diagonal desired inertia, damping, stiffness per axis (a scalar in YAML is
    expanded to the 3 axes), in N·s²/u, N·s/u, N/u with u = ``length_unit`` (all > 0).
    ``force_sign``: -1 if Fd, Fe are forces on the fingertip (architecture.md), +1 if they
    are forces applied by the fingertip. ``discretization``: 'zoh' (exact) or 'tustin'.
    """

    Md: tuple = (200.0, 200.0, 200.0)
    Bd: tuple = (3000.0, 3000.0, 3000.0)
    Kd: tuple = (100.0, 100.0, 100.0)
    length_unit: str = 'mm'
    force_sign: int = -1
    discretization: str = 'zoh'

    def __post_init__(self):
        check_impedance_fields(self)
        check_common(self)


def check_impedance_fields(p, allow_zero_stiffness: bool = False) -> None:
    """Coerce Md, Bd, Kd of ``p`` to 3-tuples and check them (ConfigError naming the key)."""
    for key in ('Md', 'Bd', 'Kd'):
        vals = diag3(getattr(p, key), key)
        object.__setattr__(p, key, vals)
        zero_ok = allow_zero_stiffness and key == 'Kd'
        for v in vals:
            require(np.isfinite(v) and (v >= 0.0 if zero_ok else v > 0.0), key,
                    'must be finite and ' + ('>= 0' if zero_ok else '> 0'), vals)
    require(p.discretization in DISCRETIZATIONS, 'discretization',
            f'must be one of {sorted(DISCRETIZATIONS)}', p.discretization)


class ClassicalImpedanceController(ForceController):
    """Classical impedance control: Xr = Xd + Xf, Xf from Eq. 8 (ΔX = 0), no contact gate.

    State (SI): ``xf`` (3,) m, ``xf_dot`` (3,) m/s.
    """

    name = 'classical'

    def __init__(self, params: ImpedanceParams = ImpedanceParams()):
        self.filter = ImpedanceFilter(params.Md, params.Bd, params.Kd, params.discretization)
        super().__init__(params)

    def _reset(self):
        self.filter.reset()

    def _step(self, e, x, xdot, dt, active):
        return self.filter.step(e, dt)

    def _state(self):
        return {'xf': self.filter.y * self._u, 'xf_dot': self.filter.velocity * self._u}

    def _set_params(self, p):
        self.filter.set_gains(p.Md, p.Bd, p.Kd, p.discretization)
