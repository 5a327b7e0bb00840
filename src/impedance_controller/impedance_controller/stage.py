"""One control step of the impedance-controller node, ROS-free (shared by the node and the
embedded runner): trajectory θd(t) -> Xd = FK(θd) (Eq. 12), Xe = FK(θe), then the selected
force law (Eqs. 7-11 or a baseline) gives Xr."""
from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from finger_core.errors import ConfigError, InputError
from finger_core.geometry import FingerGeometry
from finger_core.kinematics import forward_kinematics, jacobian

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
        fd = np.asarray(self.desired_force, dtype=float)
        if fd.shape != (3,) or not np.all(np.isfinite(fd)):
            raise ConfigError('desired_force', f'must be 3 finite numbers (N), got {self.desired_force!r}')

    def law_params(self):
        return getattr(self, self.controller)


assert {f.name for f in fields(ImpedanceNodeParams)} >= set(CONTROLLERS)


@dataclass(frozen=True)
class ImpedanceOutput:
    xr: np.ndarray        # (3,) m reference fingertip position
    xd: np.ndarray        # (3,) m desired fingertip position
    theta_d: np.ndarray   # (4,) rad desired joints
    xe: np.ndarray        # (3,) m measured fingertip position
    state: dict           # the law's monitoring signals


class ImpedanceStage:
    """Xr from (k, θe, θ̇e, Fe): the impedance node's whole computation for one step."""

    def __init__(self, params: ImpedanceNodeParams, control_dt: float,
                 geometry: FingerGeometry = FingerGeometry()):
        self.control_dt = float(control_dt)
        self.geometry = geometry
        self.fd = np.asarray(params.desired_force, dtype=float)
        self.params = params
        self.trajectory = MinJerkTrajectory(params.trajectory, geometry)
        cls = CONTROLLERS[params.controller][0]
        self.law = cls(params.law_params())

    def reset(self):
        self.law.reset()

    def set_desired_force(self, fd):
        fd = np.asarray(fd, dtype=float)
        if fd.shape != (3,) or not np.all(np.isfinite(fd)):
            raise InputError(f'desired force must be 3 finite numbers, got {fd!r}')
        self.fd = fd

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
            self.fd = np.asarray(params.desired_force, dtype=float)
        self.params = params

    def step(self, k: int, theta_e, theta_e_dot, fe) -> ImpedanceOutput:
        t = k * self.control_dt
        theta_d, theta_d_dot = self.trajectory.joints(t)
        g = self.geometry
        xd = forward_kinematics(theta_d, g)
        xd_dot = jacobian(theta_d, g) @ theta_d_dot
        xe = forward_kinematics(theta_e, g)
        xe_dot = jacobian(theta_e, g) @ np.asarray(theta_e_dot, dtype=float)
        xr = self.law.step(self.fd, fe, xd, xe, xd_dot, xe_dot, self.control_dt)
        return ImpedanceOutput(xr, xd, theta_d, xe, self.law.state())
