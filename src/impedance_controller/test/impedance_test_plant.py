"""Shared test plant: a frictionless plane spring of unknown stiffness behind a first-order lag."""
import numpy as np

FD = np.array([-3.0, 6.0, 0.0])          # the paper's desired force (N), on the fingertip
NORMAL = FD / np.linalg.norm(FD)          # outward surface normal (the surface pushes along +n)
SURFACE = np.array([0.05, 0.07, 0.0])     # a point of the plane (m), near the paper's contact


class SpringPlant:
    """Position-to-force plant: the fingertip follows xr through a first-order lag ``tau``;
    the plane through SURFACE with normal NORMAL pushes back with Fe = k·max(0, depth)·n.
    Starts at rest at ``x0``. All SI, (3,) arrays."""

    def __init__(self, k, x0, tau=0.01, dt=1e-3):
        self.k, self.tau, self.dt = k, tau, dt
        self.a = np.exp(-dt / tau)
        self.x = np.array(x0, dtype=float)
        self.v = np.zeros(3)

    @property
    def force(self):
        depth = float((SURFACE - self.x) @ NORMAL)
        return self.k * max(0.0, depth) * NORMAL

    def step(self, xr):
        xn = self.a * self.x + (1.0 - self.a) * np.asarray(xr)
        self.v = (xn - self.x) / self.dt
        self.x = xn


def run_spring(ctrl, k, depth=1e-4, T=3.0, dt=1e-3, tau=0.01, fd=FD, disturbance=None):
    """Close the loop of ``ctrl`` (a ForceController) on a SpringPlant of stiffness ``k`` N/m.

    xd is ``depth`` m inside the surface (constant), the plant starts at rest at xd.
    Returns (force-error norms (n,), list of ctrl.state() per step).
    """
    xd = SURFACE - depth * NORMAL
    plant = SpringPlant(k, xd, tau, dt)
    zero = np.zeros(3)
    errs, states = [], []
    for i in range(int(round(T / dt))):
        fe = plant.force
        meas = fe if disturbance is None else fe + disturbance(i * dt)
        xr = ctrl.step(fd, meas, xd, plant.x, zero, plant.v, dt)
        plant.step(xr)
        errs.append(float(np.linalg.norm(fd - plant.force)))
        states.append(ctrl.state())
    return np.array(errs), states
