"""Published force-tracking laws on the same interface as the paper's, for comparison.

* ``classical``: impedance control with ΔX = 0 (the paper's Eq. 8 alone), see impedance.py.
* ``jung``: S. Jung, T. C. Hsia, R. G. Bonitz, "Force tracking impedance control of robot
  manipulators under unknown environment", IEEE Trans. Control Systems Technology 12(3),
  474-483, 2004: target stiffness k = 0 in the force-tracked directions and an adaptive
  term Φ in the damping channel, updated from the previous sample's force error,
      f_d - f_e = m ë + b (ė + Φ(t)),   Φ(t) = Φ(t - λ) + η (f_d(t - λ) - f_e(t - λ)) / b
  (λ the sampling period, η the update rate; Sec. IV "adaptive impedance").
* ``seraji``: H. Seraji, "Adaptive admittance control: an approach to explicit force control
  in compliant motion", Proc. IEEE ICRA 1994, 2705-2712: the reference-position perturbation
  is an adaptive PID expression of the force error,
      Δx = d + kp e + kd ė,   q = wp e + wd ė,
      d  = d0  + δ1 ∫ q dt    + δ2 q
      kp = kp0 + α1 ∫ q e dt  + α2 q e
      kd = kd0 + γ1 ∫ q ė dt  + γ2 q ė
  (the form the paper restates as its Eqs. 9-10 and cites as [7]), with the measured ė, no
  σ-modification and no impedance filter: Xr = Xd + Δx.

The equations are quoted in the form of the paper and of our notes; the original papers'
equation numbers were not available to check here, and the signs are written for the
applied-force error e = force_sign·(Fd - Fe) of ``common.ForceController`` so that each
law is stable on a spring (its published sign convention for f_e may differ).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from finger_core.validation import param

from .common import (CONTACT_OFF, CONTACT_ON, DIAGONAL_KEYS, FORCE_SIGN, GATE, LENGTH_UNIT,
                     NONNEGATIVE, REST_SPEED, ForceController, check_params)
from .impedance import (BD, DISCRETIZATION, MD, ClassicalImpedanceController, ImpedanceFilter,
                        ImpedanceParams)

__all__ = ['ClassicalImpedanceController', 'ImpedanceParams', 'JungParams',
           'JungAdaptiveImpedanceController', 'SerajiParams', 'SerajiAdaptiveAdmittanceController']


@dataclass(frozen=True)
class JungParams:
    """Jung, Hsia & Bonitz (2004) adaptive impedance, in controller units u (default mm).

    ``Md`` (N·s²/u) > 0, ``Bd`` (N·s/u) > 0, ``Kd`` (N/u) >= 0 per axis (Jung: k = 0 along
    force-tracked directions; the default tracks force on all three axes). ``eta``: update
    rate η per sample (dimensionless, >= 0). Defaults tuned for the finger on 10k-80k N/m
    (quasi-static loop ṗ = e/b + Φ: crossover k_env/b ≈ 10-80 rad/s, ζ >= 1 at 10k N/m).
    Gate (as the adaptive law): with k = 0 the filter would integrate -Fd during the free
    approach, so the filter and Φ run only in contact or once the desired motion is at rest
    (then e = -Fd drives the finger towards the surface at ≈ |Fd|/b); otherwise they are
    frozen and the offset held.
    """

    Md: tuple = param((0.002, 0.002, 0.002), **MD)
    Bd: tuple = param((1.0, 1.0, 1.0), **BD)
    Kd: tuple = param((0.0, 0.0, 0.0), 'desired stiffness k (N/u) per axis, >= 0 (Jung: 0 '
                      'along force-tracked axes)', **NONNEGATIVE)
    eta: float = param(0.0025, 'update rate η per sample (1)', **NONNEGATIVE)
    length_unit: str = param('mm', **LENGTH_UNIT)
    force_sign: int = param(-1, **FORCE_SIGN)
    discretization: str = param('zoh', **DISCRETIZATION)
    gate: str = param('contact', **GATE)
    contact_on: float = param(0.2, **CONTACT_ON)
    contact_off: float = param(0.1, **CONTACT_OFF)
    rest_speed: float = param(0.001, **REST_SPEED)

    def __post_init__(self):
        check_params(self, DIAGONAL_KEYS)


class JungAdaptiveImpedanceController(ForceController):
    """Jung et al. 2004 adaptive impedance: Md ẍf + Bd (ẋf - Φ) + Kd xf = e, Xr = Xd + xf.

    Per sample (Jung's update, λ = one control period):
        Φ_k = Φ_{k-1} + η e_{k-1} / Bd                (u/s)
    and xf is Eq. 8's filter driven by e + Bd Φ (zero-order hold, exact). In steady state
    ẋf = 0 needs e = Bd Φ - Kd xf, and Φ stops changing only when e = 0: zero force error for
    any environment stiffness and location (with Kd = 0). State (SI): ``xf`` (3,) m,
    ``phi`` (3,) m/s.
    """

    name = 'jung'

    def __init__(self, params: JungParams = JungParams()):
        self.filter = ImpedanceFilter(params.Md, params.Bd, params.Kd, params.discretization)
        self._b = tuple(float(v) for v in params.Bd)
        super().__init__(params)

    def _reset(self):
        self.filter.reset()
        self.phi = (0.0, 0.0, 0.0)
        self._e_prev = (0.0, 0.0, 0.0)
        self._out = (0.0, 0.0, 0.0)

    def _step(self, e, x, xdot, dt, active):
        if not active:
            self._e_prev = (0.0, 0.0, 0.0)
            return self._out
        eta = self.params.eta
        self.phi = phi = tuple(f + eta * ep / b for f, ep, b in zip(self.phi, self._e_prev, self._b))
        self._e_prev = e
        self._out = self.filter.step(tuple(ek + b * f for ek, b, f in zip(e, self._b, phi)), dt)
        return self._out

    def _state(self):
        u = self._u
        return {'xf': [v * u for v in self._out], 'phi': [v * u for v in self.phi]}

    def _set_params(self, p):
        self.filter.set_gains(p.Md, p.Bd, p.Kd, p.discretization)
        self._b = tuple(float(v) for v in p.Bd)


@dataclass(frozen=True)
class SerajiParams:
    """Seraji (1994) adaptive admittance (adaptive PID force compensator), units u (mm).

    Integral adaptation gains ``delta1`` (u/(N·s)), ``alpha1`` (u/(N²·s)), ``gamma1``
    (u·s/N² per s) >= 0 and proportional ones ``delta2``, ``alpha2``, ``gamma2`` >= 0 (Seraji:
    "positive or zero"); weights ``w_p`` (1) and ``w_d`` (s) >= 0 of q = wp e + wd ė;
    initial values ``d0`` (u), ``kp0`` (u/N), ``kd0`` (u·s/N). ė is the derivative of e
    through a first-order filter of time constant ``tau_d`` (s, > 0). The defaults reuse the
    paper's numbers (α1 = β1 = 0.1, ωp = 0.27, wd = ωv/ke with ke = 10 N/mm) without σ.
    """

    delta1: float = param(0.1, 'δ1 (u/(N s))', **NONNEGATIVE)
    alpha1: float = param(0.1, 'α1 (u/(N^2 s))', **NONNEGATIVE)
    gamma1: float = param(0.1, 'γ1 (u s/N^2 per s)', **NONNEGATIVE)
    delta2: float = param(0.0, 'δ2 (u/N)', **NONNEGATIVE)
    alpha2: float = param(0.0, 'α2 (u/N^2)', **NONNEGATIVE)
    gamma2: float = param(0.0, 'γ2 (u s/N^2)', **NONNEGATIVE)
    w_p: float = param(0.27, 'weight wp (1) of q = wp e + wd de/dt', **NONNEGATIVE)
    w_d: float = param(0.025, 'weight wd (s) of q = wp e + wd de/dt', **NONNEGATIVE)
    d0: float = param(0.0, 'initial d (u)')
    kp0: float = param(0.0, 'initial kp (u/N)')
    kd0: float = param(0.0, 'initial kd (u s/N)')
    tau_d: float = param(0.005, 'time constant (s) of the de/dt filter', positive=True)
    length_unit: str = param('mm', **LENGTH_UNIT)
    force_sign: int = param(-1, **FORCE_SIGN)
    gate: str = param('contact', **GATE)
    contact_on: float = param(0.2, **CONTACT_ON)
    contact_off: float = param(0.1, **CONTACT_OFF)
    rest_speed: float = param(0.001, **REST_SPEED)

    def __post_init__(self):
        check_params(self)


class SerajiAdaptiveAdmittanceController(ForceController):
    """Seraji 1994 adaptive admittance: Xr = Xd + d + kp e + kd ė (adaptive PID on e).

    Integrals are rectangle sums over the period (input at the current sample); ė is
    (e_k - e_{k-1})/dt low-passed exactly (ZOH) with time constant tau_d. Gated like the
    adaptive law: with the gate closed the integrals freeze, the output uses the frozen gains. State (SI):
    ``d`` (3,) m, ``kp`` (3,) m/N, ``kd`` (3,) m·s/N, ``e_dot`` (3,) N/s, ``q`` (3,) N.
    """

    name = 'seraji'

    def _reset(self):
        p = self.params
        self.d_int = (float(p.d0),) * 3      # d0 + δ1 ∫ q
        self.kp_int = (float(p.kp0),) * 3    # kp0 + α1 ∫ q e
        self.kd_int = (float(p.kd0),) * 3    # kd0 + γ1 ∫ q ė
        self.d, self.kp, self.kd = self.d_int, self.kp_int, self.kd_int
        self.e_dot = (0.0, 0.0, 0.0)
        self.q = (0.0, 0.0, 0.0)
        self._e_prev = None
        self._out = (0.0, 0.0, 0.0)

    def _step(self, e, x, xdot, dt, active):
        p = self.params
        if self._e_prev is not None:
            a = math.exp(-dt / p.tau_d)
            b = 1.0 - a
            self.e_dot = tuple(a * v + b * (ek - ep) / dt
                               for v, ek, ep in zip(self.e_dot, e, self._e_prev))
        self._e_prev = e
        ed = self.e_dot
        q = tuple(p.w_p * ek + p.w_d * v for ek, v in zip(e, ed))
        if active:
            c1, c2, c3 = dt * p.delta1, dt * p.alpha1, dt * p.gamma1
            self.d_int = tuple(s + c1 * qk for s, qk in zip(self.d_int, q))
            self.kp_int = tuple(s + c2 * qk * ek for s, qk, ek in zip(self.kp_int, q, e))
            self.kd_int = tuple(s + c3 * qk * v for s, qk, v in zip(self.kd_int, q, ed))
        self.d = tuple(s + p.delta2 * qk for s, qk in zip(self.d_int, q))
        self.kp = tuple(s + p.alpha2 * qk * ek for s, qk, ek in zip(self.kp_int, q, e))
        self.kd = tuple(s + p.gamma2 * qk * v for s, qk, v in zip(self.kd_int, q, ed))
        self.q = q
        self._out = tuple(d + kp * ek + kd * v for d, kp, ek, kd, v in zip(self.d, self.kp, e, self.kd, ed))
        return self._out

    def _set_params(self, p):
        pass                      # gains are read from self.params at every step

    def _state(self):
        u = self._u
        return {'d': [v * u for v in self.d], 'kp': [v * u for v in self.kp],
                'kd': [v * u for v in self.kd], 'e_dot': self.e_dot, 'q': self.q}
