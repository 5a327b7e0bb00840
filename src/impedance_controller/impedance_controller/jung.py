"""Force law ``jung``, a published baseline on the paper's interface:

S. Jung, T. C. Hsia, R. G. Bonitz, "Force tracking impedance control of robot manipulators
under unknown environment", IEEE Trans. Control Systems Technology 12(3), 474-483, 2004:
target stiffness k = 0 in the force-tracked directions and an adaptive
term Φ in the damping channel, updated from the previous sample's force error,
    f_d - f_e = m ë + b (ė + Φ(t)),   Φ(t) = Φ(t - λ) + η (f_d(t - λ) - f_e(t - λ)) / b
(λ the sampling period, η the update rate; Sec. IV "adaptive impedance").

Quoted in the paper's form and our notes (Jung's equation numbers were not checked here).
The signs are those of the applied-force error e = force_sign·(Fd - Fe) of
``base.ForceController``, with which the law is stable on a spring."""
from __future__ import annotations

from dataclasses import dataclass

from finger_core.validation import param

from .base import ForceController, GatedLawParams
from .common import DIAGONAL_KEYS, NONNEGATIVE, check_params
from .impedance import BD, DISCRETIZATION, MD, ImpedanceFilter


@dataclass(frozen=True)
class JungParams(GatedLawParams):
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
    discretization: str = param('zoh', **DISCRETIZATION)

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
    params_class = JungParams

    def __init__(self, params: JungParams | None = None):
        params = JungParams() if params is None else params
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
