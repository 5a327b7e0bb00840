"""One control step of the impedance-controller node, ROS-free (shared by the node and the
embedded runner): trajectory θd(t) -> Xd = FK(θd) (Eq. 12), Xe = FK(θe), then the selected
force law (Eqs. 7-11 or a baseline) gives Xr.

The step runs on plain floats (numpy calls on (3,)/(4,) arrays cost more than their
arithmetic); its inputs are validated once here, its outputs are arrays."""
from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import NamedTuple

import numpy as np

from finger_core.errors import ConfigError
from finger_core.geometry import FingerGeometry
from finger_core.kinematics import forward_kinematics_rate
from finger_core.validation import check_dt, check_fields, finite_floats

from .common import vec3
from .controller import CONTROLLERS
from .trajectory import MinJerkTrajectory, TrajectoryParams


def _law_params():
    return {name: cls() for name, (_, cls) in CONTROLLERS.items()}


@dataclass(frozen=True)
class ImpedanceNodeParams:
    """Parameters of the impedance-controller node; one section per force law so any law is
    selected with the single key ``controller`` and every gain can be changed at run time."""

    controller: str = field(default='adaptive', metadata={
        'description': f"force law: one of {', '.join(CONTROLLERS)}"})
    desired_force: tuple = field(default=(-3.0, 6.0, 0.0), metadata={
        'description': 'Fd (3,) N, force of the environment on the fingertip in finger_base '
                       '(the paper\'s [-3, 6, 0]); /desired_wrench overrides it while running'})
    trajectory: TrajectoryParams = field(default_factory=TrajectoryParams)
    adaptive: CONTROLLERS['adaptive'][1] = field(default_factory=CONTROLLERS['adaptive'][1])
    classical: CONTROLLERS['classical'][1] = field(default_factory=CONTROLLERS['classical'][1])
    jung: CONTROLLERS['jung'][1] = field(default_factory=CONTROLLERS['jung'][1])
    seraji: CONTROLLERS['seraji'][1] = field(default_factory=CONTROLLERS['seraji'][1])

    def __post_init__(self):
        if self.controller not in CONTROLLERS:
            raise ConfigError('controller', f'unknown force law {self.controller!r} '
                              f'(known: {", ".join(CONTROLLERS)})')
        check_fields(self)

    def law_params(self):
        return getattr(self, self.controller)


assert {f.name for f in fields(ImpedanceNodeParams)} >= set(CONTROLLERS)


class ImpedanceOutput(NamedTuple):
    """One step's outputs (immutable; a named tuple: cheaper to build than a dataclass)."""
    xr: np.ndarray        # (3,) m reference fingertip position
    xd: np.ndarray        # (3,) m desired fingertip position
    theta_d: np.ndarray   # (4,) rad desired joints
    xe: np.ndarray        # (3,) m measured fingertip position
    state: dict           # the law's monitoring signals (ForceController.state())


class ImpedanceStage:
    """Xr from (k, θe, θ̇e, Fe): the impedance node's whole computation for one step."""

    def __init__(self, params: ImpedanceNodeParams, control_dt: float,
                 geometry: FingerGeometry = FingerGeometry()):
        self.control_dt = check_dt(control_dt)
        self.geometry = geometry
        self._set_fd(params.desired_force)
        self.params = params
        self.trajectory = MinJerkTrajectory(params.trajectory, geometry)
        cls = CONTROLLERS[params.controller][0]
        self.law = cls(params.law_params())

    def _set_fd(self, fd):
        self._fd = vec3(fd, 'desired force')
        self.fd = np.array(self._fd)      # (3,) N, the Fd in use (read by the node and runners)

    def reset(self):
        self.law.reset()

    def set_desired_force(self, fd):
        """New Fd (3,) N; InputError (Fd unchanged) unless 3 finite numbers."""
        self._set_fd(fd)

    def set_params(self, params: ImpedanceNodeParams):
        """New gains while running. The same law keeps its internal state (integrators,
        filter) when it offers ``set_params``; a different law starts from its initial state."""
        same = params.controller == self.params.controller
        self.trajectory = MinJerkTrajectory(params.trajectory, self.geometry)
        if same and hasattr(self.law, 'set_params'):
            self.law.set_params(params.law_params())
        else:
            self.law = CONTROLLERS[params.controller][0](params.law_params())
        if tuple(params.desired_force) != tuple(self.params.desired_force):
            self._set_fd(params.desired_force)
        self.params = params

    def step(self, k: int, theta_e, theta_e_dot, fe, hold: bool = False) -> ImpedanceOutput:
        """Step ``k`` (t = k·control_dt) from θe (4,) rad, θ̇e (4,) rad/s and Fe (3,) N.

        ``hold=True``: the loop is open (the simulator holds the spools at pretension because
        no command reaches it): the law's states are frozen and Xr keeps its offset from Xd
        (``ForceController.step``). Malformed or non-finite input raises
        ``finger_core.errors.InputError`` and leaves the law's state unchanged."""
        theta_e = finite_floats(theta_e, 4, 'theta_e')
        theta_e_dot = finite_floats(theta_e_dot, 4, 'theta_e_dot')
        fe = vec3(fe, 'fe')
        g = self.geometry
        # finite θe, θ̇e give a finite Xe, Ẋe (|J| < L0 + ... + L4 < 1 m: no overflow), so
        # the law's own checks are not repeated (step_floats)
        xe, xe_dot = forward_kinematics_rate(theta_e, theta_e_dot, g)
        t = k * self.control_dt
        theta_d, theta_d_dot = self.trajectory.joints(t)
        xd, xd_dot = forward_kinematics_rate(theta_d, theta_d_dot, g)
        xr = self.law.step_floats(self._fd, fe, xd, xe, xd_dot, xe_dot, self.control_dt,
                                  hold, self.trajectory.motion_done(t))
        return ImpedanceOutput(np.array(xr), np.array(xd), np.array(theta_d), np.array(xe),
                               self.law.state())
