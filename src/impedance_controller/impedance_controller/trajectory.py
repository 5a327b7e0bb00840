"""Desired joint trajectory θd(t) of Section 4.2 and its Cartesian image Xd = FK(θd).

A minimum-jerk (quintic) point-to-point motion of the three actuated joints from ``theta0``
to ``theta_final`` (the paper's [0, -0.17, -1.25] rad) in ``duration`` (0.5 s), zero
velocity and acceleration at both ends, held after; θ4 follows θ3 through the coupling
(Eq. 17): θ4 = f(θ3), θ̇4 = f'(θ3) θ̇3. Time is simulation time (s), never the wall clock.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from finger_core.coupling import dtheta4_dtheta3, theta4_from_theta3
from finger_core.errors import ConfigError, InputError
from finger_core.geometry import CouplingParams, FingerGeometry
from finger_core.kinematics import forward_kinematics_rate
from finger_core.profile import min_jerk
from finger_core.validation import check_fields, param

from .common import require


@dataclass(frozen=True)
class TrajectoryParams:
    """Minimum-jerk joint trajectory (Section 4.2).

    ``theta0``, ``theta_final``: actuated joints (θ1, θ2, θ3) rad, θ3 <= 0 (the flexion
    branch of Eq. 17; θ4 is coupled, never given). ``duration`` s > 0; ``t_start`` s >= 0
    (the motion starts then; θd = theta0 before).
    """

    theta0: tuple = param((0.0, 0.0, 0.0), 'start (θ1, θ2, θ3) rad, θ3 <= 0; θ4 is coupled '
                          '(Eq. 17)')
    theta_final: tuple = param((0.0, -0.17, -1.25), 'end (θ1, θ2, θ3) rad, θ3 <= 0; θ4 is '
                               'coupled (Eq. 17)')
    duration: float = param(0.5, 'duration (s) of the motion', positive=True)
    t_start: float = param(0.0, 'start time (s) of the motion', range=(0.0, None))

    def __post_init__(self):
        check_fields(self)
        for key in ('theta0', 'theta_final'):
            t = getattr(self, key)
            require(t[2] <= 0.0, key, 'θ3 must be <= 0 rad (flexion branch of Eq. 17)', t)
            try:
                theta4_from_theta3(t[2])
            except ValueError as exc:
                raise ConfigError(key, str(exc)) from None


class MinJerkTrajectory:
    """θd(t), θ̇d(t) (4,) and Xd(t) = FK(θd) (Eq. 12), Ẋd = J(θd) θ̇d, for ``TrajectoryParams``.

    ``joints`` and ``cartesian`` return tuples of plain floats (the impedance node's per-step
    path); ``sample`` returns arrays.
    """

    def __init__(self, params: TrajectoryParams = TrajectoryParams(),
                 geometry: FingerGeometry = FingerGeometry(),
                 coupling: CouplingParams = CouplingParams()):
        self.params = params
        self.geometry = geometry
        self.coupling = coupling
        self._q0 = tuple(params.theta0)
        self._dq = tuple(b - a for a, b in zip(params.theta0, params.theta_final))
        # before and after the motion θd is constant: computed once, by the same code
        self._ends = (self._at(0.0), self._at(1.0))

    def _at(self, tau: float):
        """θd, θ̇d (4-tuples of floats) at normalized time ``tau`` = (t - t_start)/duration."""
        s, ds, _ = min_jerk(tau)
        (q1, q2, q3), (d1, d2, d3) = self._q0, self._dq
        r = ds / self.params.duration
        q1, q2, q3 = q1 + s * d1, q2 + s * d2, q3 + s * d3
        v3 = r * d3
        c = self.coupling
        return ((q1, q2, q3, theta4_from_theta3(q3, c)),
                (r * d1, r * d2, v3, dtheta4_dtheta3(q3, c) * v3))

    def joints(self, t: float):
        """θd and θ̇d, each a 4-tuple of floats (rad, rad/s), at simulation time ``t`` (s);
        θ4 by Eq. 17."""
        t = float(t)
        if not math.isfinite(t):
            raise InputError(f't: non-finite time {t!r}')
        p = self.params
        tau = (t - p.t_start) / p.duration
        if tau <= 0.0:
            return self._ends[0]
        if tau >= 1.0:
            return self._ends[1]
        return self._at(tau)

    __call__ = joints

    def motion_done(self, t: float) -> bool:
        """True once the motion is over (t >= t_start + duration) if there is one (θ0 ≠ θf)."""
        p = self.params
        return t >= p.t_start + p.duration and any(self._dq)

    def cartesian(self, t: float):
        """Xd = FK(θd) (Eq. 12) and Ẋd = J(θd) θ̇d at time ``t`` (s), each a 3-tuple of floats
        (m, m/s)."""
        return forward_kinematics_rate(*self.joints(t), self.geometry)

    def sample(self, t: float) -> dict:
        """Everything at time ``t`` as arrays: ``theta``, ``theta_dot`` (4,), ``x``, ``x_dot`` (3,)."""
        theta, theta_dot = self.joints(t)
        x, x_dot = forward_kinematics_rate(theta, theta_dot, self.geometry)
        return {'theta': np.array(theta), 'theta_dot': np.array(theta_dot),
                'x': np.array(x), 'x_dot': np.array(x_dot)}
