"""The classical impedance controller: Eq. 8 alone (ΔX = 0), Xr = Xd + Xf."""
from __future__ import annotations

from dataclasses import dataclass

from finger_core.validation import param

from .base import ForceController, LawParams
from .common import DIAGONAL_KEYS, check_params
from .impedance import BD, DISCRETIZATION, KD, MD, ImpedanceFilter


@dataclass(frozen=True)
class ImpedanceParams(LawParams):
    """Classical impedance controller (Eqs. 7-8 with ΔX = 0); defaults are Section 4.1's.

    Md, Bd, Kd: diagonal desired inertia, damping, stiffness per axis (a scalar in YAML is
    expanded to the 3 axes), in N·s²/u, N·s/u, N/u with u = ``length_unit`` (all > 0).
    ``discretization``: 'zoh' (exact) or 'tustin'. ``length_unit``, ``force_sign``:
    ``base.LawParams``.
    """

    Md: tuple = param((200.0, 200.0, 200.0), **MD)
    Bd: tuple = param((3000.0, 3000.0, 3000.0), **BD)
    Kd: tuple = param((100.0, 100.0, 100.0), **KD)
    discretization: str = param('zoh', **DISCRETIZATION)

    def __post_init__(self):
        check_params(self, DIAGONAL_KEYS)


class ClassicalImpedanceController(ForceController):
    """Classical impedance control: Xr = Xd + Xf, Xf from Eq. 8 (ΔX = 0), no contact gate.

    State (SI): ``xf`` (3,) m, ``xf_dot`` (3,) m/s.
    """

    name = 'classical'
    params_class = ImpedanceParams

    def __init__(self, params: ImpedanceParams | None = None):
        params = ImpedanceParams() if params is None else params
        self.filter = ImpedanceFilter(params.Md, params.Bd, params.Kd, params.discretization)
        super().__init__(params)

    def _reset(self):
        self.filter.reset()

    def _step(self, e, x, xdot, dt, active):
        return self.filter.step(e, dt)

    def _state(self):
        u = self._u
        return {'xf': [v * u for v in self.filter.y], 'xf_dot': [v * u for _, v in self.filter._z]}

    def _set_params(self, p):
        self.filter.set_gains(p.Md, p.Bd, p.Kd, p.discretization)
