"""The environment of the finger: a rigid cylinder on a spring along the contact normal
(docs/model.md), its placement, its surface values and its prescribed motion.

* ``place(model, ix, env)``: mass, friction, damping and pose of the cylinder (before
  ``mj_setConst``, which the moving mass enters);
* ``contact_compliance(model, ix)``: MuJoCo's own compliance of the pad-surface contact
  (after ``mj_setConst``);
* ``set_surface(model, ix, env, compliance)``: stiffness, damping and friction of the
  surface, the part that can change at run time;
* ``SurfaceMotion``: pins the cylinder's carriage to the prescribed motion each period.
"""
from __future__ import annotations

import math

import mujoco
import numpy as np

from finger_core.errors import ConfigError

from .model import CONTACT_PAIR, ModelIndex
from .sim_config import EnvironmentConfig

_ZERO2 = np.zeros(2)


def place(model: mujoco.MjModel, ix: ModelIndex, env: EnvironmentConfig) -> dict:
    """Write the cylinder's spring rest position, damping, mass, sliding friction and pose
    (env_base on the cylinder axis, its x axis along n̂). Returns the placement's geometry:
    ``contact_normal`` n̂ (3,), ``cylinder_radius``, ``pad_radius`` (m), ``surface_axis`` (3,) m."""
    m = model
    m.qpos_spring[ix.env_q[2]] = 0.0
    _write_damping_friction(m, ix, env)
    m.body_mass[ix.body_cyl] = env.mass
    n = env.placement.unit_normal
    cylinder_radius = float(m.geom_size[ix.surface, 0])
    pad_radius = float(m.geom_size[ix.pad, 0])
    axis = np.asarray(env.placement.tip_at_contact) - (cylinder_radius + pad_radius) * n
    phi = math.atan2(n[1], n[0])
    m.body_pos[ix.body_env_base] = axis
    m.body_quat[ix.body_env_base] = (math.cos(phi / 2), 0.0, 0.0, math.sin(phi / 2))
    return {'contact_normal': n, 'cylinder_radius': cylinder_radius, 'pad_radius': pad_radius,
            'surface_axis': axis}


def _write_damping_friction(m: mujoco.MjModel, ix: ModelIndex, env: EnvironmentConfig) -> None:
    m.dof_damping[ix.env_v[2]] = env.damping
    mu = env.friction
    pf = m.pair_friction[ix.pair]
    m.pair_friction[ix.pair] = (mu, mu, pf[2], pf[3], pf[4])


def contact_compliance(model: mujoco.MjModel, ix: ModelIndex) -> float:
    """Static compliance (m/N) of MuJoCo's soft fingertip contact along its normal.

    With constant impedance d (solimp d0 = dmax), MuJoCo's contact acts as a spring whose
    penetration per newton is R / (K d) = (1 - d) Â tc² ζ², with Â the model's diagonal
    inertia approximation (the two bodies' translational invweight0, a model constant set
    by ``mj_setConst``) and (tc, ζ) = solref. It sits in series with env_spring, whose
    stiffness is chosen so that the series stiffness is exactly environment.stiffness.
    """
    m = model
    d0, dmax = m.pair_solimp[ix.pair, 0], m.pair_solimp[ix.pair, 1]
    if abs(d0 - dmax) > 1e-12:
        raise ConfigError(f'model.{CONTACT_PAIR}', 'solimp must have d0 = dmax (constant impedance)',
                          ix.source)
    tc, zeta = m.pair_solref[ix.pair]
    a_hat = (m.body_invweight0[m.geom_bodyid[ix.pad], 0]
             + m.body_invweight0[m.geom_bodyid[ix.surface], 0])
    return float((1.0 - dmax) * a_hat * tc * tc * zeta * zeta)


def spring_stiffness(stiffness: float, compliance: float) -> float:
    """Stiffness (N/m) of env_spring that, in series with the contact's own ``compliance``
    (m/N), gives the surface ``stiffness`` (N/m); ConfigError ``environment.stiffness`` if
    the contact alone is already softer than about that."""
    spring_compliance = 1.0 / stiffness - compliance
    if spring_compliance < 0.1 / stiffness:  # the spring would be > 10x the surface
        raise ConfigError('environment.stiffness',
                          f'{stiffness} N/m is stiffer than this contact model can represent '
                          f'(its own compliance is {compliance:.3g} m/N at this '
                          f'timestep; at most {0.9 / compliance:.3g} N/m)')
    return 1.0 / spring_compliance


def set_surface(model: mujoco.MjModel, ix: ModelIndex, env: EnvironmentConfig,
                compliance: float) -> float:
    """Write environment.stiffness (as env_spring's stiffness, see ``spring_stiffness``),
    damping and friction; valid at any time (no ``mj_setConst`` needed). Returns the spring
    stiffness (N/m). Nothing is written if the stiffness is refused."""
    k = spring_stiffness(env.stiffness, compliance)
    _write_damping_friction(model, ix, env)
    model.jnt_stiffness[ix.env_spring_jnt] = k
    return k


class SurfaceMotion:
    """Prescribed motion of the surface (``environment.motion``) over control periods of
    ``dt`` s, written into the carriage joints env_normal, env_axial of ``data``."""

    def __init__(self, data: mujoco.MjData, ix: ModelIndex, env: EnvironmentConfig, dt: float):
        self._q, self._v = data.qpos[ix.env_qslice], data.qvel[ix.env_vslice]   # live views
        self._qd_all = data.qvel
        self._spring_dof = ix.env_spring_dof
        self._offsets = env.motion.offsets
        self._static = env.motion.kind == 'static'
        self._dt = dt

    def pin(self, k: int) -> None:
        """Prescribed surface motion over [t_k, t_k+1]: pose at t_k, mean velocity of the period."""
        if self._static:
            # static surface: pose and velocity are zero at every step
            self._q[:] = _ZERO2
            self._v[:] = _ZERO2
            return
        dt = self._dt
        offsets = self._offsets
        n0, z0 = offsets(k * dt)
        n1, z1 = offsets((k + 1) * dt)
        self._q[:] = (n0, z0)
        self._v[:] = ((n1 - n0) / dt, (z1 - z0) / dt)

    def advance(self, k: int) -> None:
        """Pin the carriage for period k after a physics step, keeping the cylinder's own
        absolute velocity: the cylinder hangs on env_spring below the carriage, so re-pinning
        the carriage's normal velocity must not teleport the cylinder's (a 0.1 m/s jump at a
        ramp's start kicked the contact by ~2.4 N in one period); it changes only by forces."""
        v_mount = float(self._v[0])
        self.pin(k)
        self._qd_all[self._spring_dof] -= float(self._v[0]) - v_mount
