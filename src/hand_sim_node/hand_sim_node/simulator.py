"""ROS-free MuJoCo simulator of the tendon-driven finger and its environment.

``FingerSimulator`` is the only code of the project that touches ``MjModel``/``MjData``.
It loads ``models/scene.xml`` (the finger of ``models/finger.xml`` plus the spring-mounted
cylinder), or the scene of ``SimConfig.model_file``, checks that the model's kinematics,
tendon routing and coupling are the ones of ``finger_core`` (Eq. 12, Eq. 3, Eq. 17; the
coupling against the stored fit of ``models/dip_coupling_fit.yaml``, without solving its
linear programme: see ``check_coupling_fit``), writes the configured physical values into
the model (``sim_config.SimConfig``), and advances it one control period at a time:

* ``set_spool_command(s)``: spool (lead-screw carriage) positions s (4,) m, held constant
  over the period (zero-order hold); the carriage is ideal: its position is the command.
* ``step()``: ``substeps`` MuJoCo steps in C (``mj_step2`` + ``mj_step(nstep=substeps-1)``),
  then the prescribed environment motion is applied and ``mj_forward`` makes every reported
  quantity consistent with the new state (and serves as the first half of the next step).
* ``state()``: a frozen ``SimState`` at t = k · control_dt.

Tendon model (Eqs. 3, 4): stretch δ = f_pre/k + s - Rᵀθ[:3], tension
f = clip(k δ + c dδ/dt, 0, max_tension), joint torque τ = R f, motor torque τm = d f / 2π.
Within a control period ds/dt = 0, so dδ/dt = -Rᵀ dθ/dt.
"""
from __future__ import annotations

import functools
import math
import os
from dataclasses import dataclass

import mujoco
import numpy as np

from finger_core.config import load_yaml
from finger_core.coupling import theta4_from_theta3
from finger_core.errors import ConfigError, SimulationInstabilityError
from finger_core.geometry import (BASE_FRAME, CouplingParams, FingerGeometry, JOINT_NAMES,
                                  TENDON_NAMES)
from finger_core.tendons import motor_torque, nullspace_pretension, tendon_matrix
from finger_core.validation import finite_array, finite_floats

from .sim_config import SimConfig

#: Directory of the MJCF files.
MODEL_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'models')
#: The scene the simulator loads (it includes finger.xml).
SCENE_XML = os.path.join(MODEL_DIR, 'scene.xml')
#: The robot file alone.
FINGER_XML = os.path.join(MODEL_DIR, 'finger.xml')
#: The stored Eq. 17 minimax fit the DIP coupling's polycoef must be (``coupling_fit_yaml``).
COUPLING_FIT_FILE = os.path.join(MODEL_DIR, 'dip_coupling_fit.yaml')

#: MJCF names the simulator relies on.
ACTUATOR_NAMES = tuple(f'spool_{t}' for t in TENDON_NAMES)
LINK_BODIES = ('knuckle', 'proximal', 'middle', 'distal')
FINGERTIP_SITE = 'fingertip'
PAD_GEOM = 'fingertip_pad'
SURFACE_GEOM = 'env_surface'
COUPLING_EQ = 'dip_coupling'
CONTACT_PAIR = 'fingertip_contact'
HOME_KEY = 'home'
ENV_JOINTS = ('env_normal', 'env_axial', 'env_spring')

#: θ3 range (rad) over which the Eq. 17 quartic of the DIP coupling is fitted.
COUPLING_FIT_RANGE = (-1.6, 0.0)
#: Samples of that range the fit is a minimax fit on.
COUPLING_FIT_SAMPLES = 3201
#: A polycoef may differ from the stored fit by this much per coefficient (as the MJCF's
#: 12 significant digits do).
COUPLING_COEF_TOL = 1e-9
#: The stored fit's worst error may exceed the best error any quartic can reach on the
#: samples (its alternation lower bound) by this much (rad); HiGHS's feasibility tolerance.
COUPLING_OPTIMALITY_TOL = 1e-7

_INTEGRATORS = {
    'Euler': mujoco.mjtIntegrator.mjINT_EULER,
    'RK4': mujoco.mjtIntegrator.mjINT_RK4,
    'implicit': mujoco.mjtIntegrator.mjINT_IMPLICIT,
    'implicitfast': mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
}
_WARNING_NAMES = {int(getattr(mujoco.mjtWarning, n)): n for n in dir(mujoco.mjtWarning)
                  if n.startswith('mjWARN_')}


@functools.lru_cache(maxsize=8)
def coupling_polycoef(lo: float = COUPLING_FIT_RANGE[0], hi: float = COUPLING_FIT_RANGE[1],
                      samples: int = COUPLING_FIT_SAMPLES,
                      params: CouplingParams = CouplingParams()) -> tuple[tuple[float, ...], float]:
    """Minimax (Chebyshev) quartic θ4 ≈ Σ c_i θ3^i of Eq. 17 over θ3 in [lo, hi] rad.

    Uses ``finger_core.coupling.theta4_from_theta3`` (branch ``params.branch``) on ``samples``
    points and a linear programme minimising the largest error. Returns
    ``(coeffs, max_error)``: 5 coefficients lowest order first (MuJoCo ``polycoef``) and the
    maximum absolute fit error (rad) over the samples. A least-squares fit
    (``finger_core.coupling.fit_polynomial``) has 7.1e-4 rad over [-1.6, 0]; this one 3.0e-4.

    The simulator does not call this (``import scipy.optimize`` is ~47 MB of RSS and the LP
    ~0.3 s): it checks the model against the stored result, ``models/dip_coupling_fit.yaml``
    (``coupling_fit_yaml`` writes it; a test re-derives it with this function).
    """
    from scipy.optimize import linprog  # lazily: only the tests and coupling_fit_yaml need scipy
    x = np.linspace(lo, hi, samples)
    y = np.array([theta4_from_theta3(t, params) for t in x])
    v = np.vander(x, 5, increasing=True)
    ones = np.ones((samples, 1))
    a_ub = np.block([[v, -ones], [-v, -ones]])
    b_ub = np.concatenate([y, -y])
    res = linprog(np.r_[np.zeros(5), 1.0], A_ub=a_ub, b_ub=b_ub, bounds=[(None, None)] * 6,
                  method='highs')
    if not res.success:  # pragma: no cover - HiGHS solves this small LP
        raise RuntimeError(f'coupling fit failed: {res.message}')
    c = res.x[:5]
    err = float(np.max(np.abs(np.polynomial.polynomial.polyval(x, c) - y)))
    return tuple(float(ci) for ci in c), err


_COUPLING_FIELDS = ('rho', 'rp', 'Lg', 'rt', 'L3', 'branch')


def coupling_fit_yaml(params: CouplingParams = CouplingParams()) -> str:
    """Text of ``models/dip_coupling_fit.yaml`` for ``params``, from the LP (needs scipy).

    After a change of ``finger_core.geometry.CouplingParams`` (or of Eq. 17's code), write
    this to ``COUPLING_FIT_FILE`` and put its polycoef into finger.xml (``dip_coupling``)
    and its constant term into the ``home`` keyframe's θ4.
    """
    lo, hi = COUPLING_FIT_RANGE
    c, err = coupling_polycoef(lo, hi, COUPLING_FIT_SAMPLES, params)
    p = ', '.join(f'{f}: {getattr(params, f)!r}' for f in _COUPLING_FIELDS)
    return ('# Eq. 17 minimax quartic of the DIP coupling, theta4 = sum_i polycoef[i] theta3^i, written by\n'
            '# hand_sim_node.simulator.coupling_fit_yaml() (a linear programme, scipy HiGHS). The simulator\n'
            "# checks finger.xml's dip_coupling polycoef against it at start-up (no LP, no scipy);\n"
            '# test_model.py re-derives it. Regenerate after any change of the coupling geometry.\n'
            f'coupling: {{{p}}}   # finger_core.geometry.CouplingParams\n'
            f'range: [{lo!r}, {hi!r}]   # theta3 (rad)\n'
            f'samples: {COUPLING_FIT_SAMPLES}\n'
            f'polycoef: [{", ".join(repr(x) for x in c)}]\n'
            f'max_error: {err!r}   # rad over the samples\n')


@functools.lru_cache(maxsize=4)
def stored_coupling_fit(path: str = COUPLING_FIT_FILE) -> dict:
    """The stored Eq. 17 fit (``models/dip_coupling_fit.yaml``) as a dict, validated in shape.

    Keys: ``coupling`` (dict of the CouplingParams fields it was derived for), ``range``
    (lo, hi) rad, ``samples``, ``polycoef`` (5 floats, lowest order first), ``max_error`` rad.
    """
    d = load_yaml(path)
    try:
        rec = {'coupling': {f: d['coupling'][f] for f in _COUPLING_FIELDS},
               'range': tuple(float(x) for x in d['range']), 'samples': int(d['samples']),
               'polycoef': tuple(float(x) for x in d['polycoef']), 'max_error': float(d['max_error'])}
    except (KeyError, TypeError, ValueError) as exc:
        raise ConfigError('model.dip_coupling', f'malformed stored fit ({exc!r})', path) from None
    if len(rec['range']) != 2 or len(rec['polycoef']) != 5:
        raise ConfigError('model.dip_coupling', 'malformed stored fit (range: 2, polycoef: 5 numbers)', path)
    return rec


def _alternation_bound(err: np.ndarray, points: int = 6) -> float:
    """Largest m such that ``err`` has ``points`` entries, in order, of alternating sign and
    |err| >= m (0.0 if it has none)."""
    runs = []   # [sign, largest |err|] of each maximal run of one sign
    for e in err.tolist():
        sg = (e > 0.0) - (e < 0.0)
        if sg == 0:
            continue
        if runs and runs[-1][0] == sg:
            if abs(e) > runs[-1][1]:
                runs[-1][1] = abs(e)
        else:
            runs.append([sg, abs(e)])
    for m in sorted({r[1] for r in runs}, reverse=True):
        count, last = 0, 0
        for sg, a in runs:
            if a >= m and sg != last:
                count, last = count + 1, sg
        if count >= points:
            return m
    return 0.0


@functools.lru_cache(maxsize=8)
def coupling_fit_error(coeffs: tuple, params: CouplingParams = CouplingParams(),
                       lo: float = COUPLING_FIT_RANGE[0], hi: float = COUPLING_FIT_RANGE[1],
                       samples: int = COUPLING_FIT_SAMPLES) -> tuple[float, float]:
    """(worst error, lower bound of the minimax error) of the quartic ``coeffs`` against
    Eq. 17 (``finger_core.coupling.theta4_from_theta3``) on the fit's samples, rad.

    The lower bound is de la Vallée Poussin's: if the error of a polynomial of degree 4
    takes alternating signs at 6 ordered samples, no polynomial of degree 4 has a smaller
    worst error on the samples than the smallest of those 6 magnitudes (Chebyshev's
    alternation theorem on a finite set). worst - bound >= 0 is then how far ``coeffs`` can
    be from the minimax fit in worst error: a certificate without solving the LP.
    """
    x = np.linspace(lo, hi, samples)
    y = np.array([theta4_from_theta3(t, params) for t in x])
    err = np.polynomial.polynomial.polyval(x, np.asarray(coeffs, dtype=float)) - y
    return float(np.max(np.abs(err))), _alternation_bound(err)


def check_coupling_fit(polycoef, source: str, params: CouplingParams = CouplingParams(),
                       fit_file: str = COUPLING_FIT_FILE) -> tuple[float, ...]:
    """Refuse (ConfigError ``model.dip_coupling``) a DIP polycoef that is not the Eq. 17 fit.

    Three checks, none of which needs scipy or an LP: (1) the stored fit (``fit_file``) was
    derived for ``params`` (the finger_core geometry in use: a changed coupling geometry with
    a stale stored fit fails here, naming the ``coupling.<field>``); (2) ``polycoef`` equals
    the stored coefficients to COUPLING_COEF_TOL; (3) the stored coefficients are, for the
    Eq. 17 code in use, the minimax fit: their worst error on the samples is the stored
    max_error and within COUPLING_OPTIMALITY_TOL of the alternation lower bound
    (``coupling_fit_error``). Returns the stored coefficients.
    """
    fit = stored_coupling_fit(fit_file)
    key = f'model.{COUPLING_EQ}'
    stale = [f for f in _COUPLING_FIELDS if fit['coupling'][f] != getattr(params, f)]
    if stale:
        f = stale[0]
        raise ConfigError(key, f'the stored Eq. 17 fit {fit_file} was derived for coupling.{f} = '
                          f'{fit["coupling"][f]!r}, but finger_core.geometry.CouplingParams has '
                          f'coupling.{f} = {getattr(params, f)!r}: regenerate it '
                          '(hand_sim_node.simulator.coupling_fit_yaml) and the polycoef of finger.xml',
                          source)
    if fit['range'] != COUPLING_FIT_RANGE or fit['samples'] != COUPLING_FIT_SAMPLES:
        raise ConfigError(key, f'the stored Eq. 17 fit {fit_file} is over {fit["range"]} with '
                          f'{fit["samples"]} samples, expected {COUPLING_FIT_RANGE} with '
                          f'{COUPLING_FIT_SAMPLES}', source)
    c = fit['polycoef']
    got = np.asarray(polycoef, dtype=float)
    if got.shape != (5,) or np.abs(got - c).max() > COUPLING_COEF_TOL:
        raise ConfigError(key, f'polycoef must be the Eq. 17 fit {list(c)} ({fit_file}), '
                          f'got {got.tolist()}', source)
    worst, bound = coupling_fit_error(c, params, *COUPLING_FIT_RANGE, COUPLING_FIT_SAMPLES)
    if abs(worst - fit['max_error']) > 1e-12 or worst - bound > COUPLING_OPTIMALITY_TOL:
        raise ConfigError(key, f'the stored fit {fit_file} is not the minimax fit of Eq. 17 as '
                          f'finger_core computes it: worst error {worst:.6g} rad (stored '
                          f'{fit["max_error"]:.6g}), best possible >= {bound:.6g} rad; regenerate it '
                          '(hand_sim_node.simulator.coupling_fit_yaml)', source)
    return c


_ZERO1 = np.zeros(1)
_ZERO2 = np.zeros(2)
_ZERO4 = np.zeros(4)
_TWO_PI = 2.0 * math.pi
_new_object = object.__new__


def _contiguous(idx, source: str) -> slice:
    idx = [int(i) for i in idx]
    if idx != list(range(idx[0], idx[0] + len(idx))):
        raise ConfigError('model', f'finger joints/actuators must be contiguous, got {idx}', source)
    return slice(idx[0], idx[0] + len(idx))


def verify_model_file(path: str):
    """Compile the MJCF at ``path`` and check it is a scene the simulator can run (the checks
    of ``FingerSimulator`` that need no configuration), or raise ConfigError."""
    sim = FingerSimulator.__new__(FingerSimulator)
    sim._load(path)


@dataclass(frozen=True)
class SimState:
    """Snapshot of the simulator after step ``k`` (arrays are read-only copies).

    Joint arrays in ``JOINT_NAMES`` order, tendon arrays in ``TENDON_NAMES`` order, Cartesian
    quantities in ``finger_base``.
    """

    k: int                    #: control step index
    t: float                  #: sim time (s), exactly k * control_dt
    q: np.ndarray             #: (4,) rad joint angles θ1..θ4
    qd: np.ndarray            #: (4,) rad/s joint velocities
    effort: np.ndarray        #: (4,) N·m tendon torques on the joints, (R f, 0): Eq. 3; θ4 has no tendon
    tendon_length: np.ndarray  #: (4,) m joint-side path length -Rᵀθ[:3] relative to θ = 0
    tendon_stretch: np.ndarray  #: (4,) m elastic stretch δ = f_pre/k + s - Rᵀθ[:3]
    spool: np.ndarray         #: (4,) m spool (carriage) positions applied over the last period
    spool_at_limit: np.ndarray  #: (4,) bool the command was clamped to the travel limit
    tension: np.ndarray       #: (4,) N tendon tensions f ≥ 0
    motor_torque: np.ndarray  #: (4,) N·m lead-screw motor torques d f / 2π (Eq. 4)
    slack: np.ndarray         #: (4,) bool tension below tendons.slack_threshold
    overtension: np.ndarray   #: (4,) bool elastic demand k δ + c δ̇ above tendons.max_tension
    wrench: np.ndarray        #: (6,) [F N, T N·m] environment on fingertip, sensor model applied
    wrench_true: np.ndarray   #: (6,) the same without noise, bias or filter
    in_contact: bool          #: the fingertip pad touches the surface
    link_contact: bool        #: some other finger link touches the surface
    fingertip: np.ndarray     #: (3,) m fingertip site position (Eq. 12 point)
    env_pose: np.ndarray      #: (7,) cylinder position (m) and orientation quaternion (w, x, y, z)


class FingerSimulator:
    """MuJoCo plant of the paper: the finger, its tendons and the environment (see module doc)."""

    def __init__(self, config: SimConfig | None = None):
        self.config = config if config is not None else SimConfig()
        if not isinstance(self.config, SimConfig):
            raise ConfigError('config', f'must be a SimConfig, got {type(config).__name__}')
        self._load(self.config.model_file or SCENE_XML)
        self.data = mujoco.MjData(self.model)
        self._apply_config()
        self._buf6 = np.zeros(6)
        self._zero6 = np.zeros(6)
        self._zero6.flags.writeable = False
        self._no_limit = np.zeros(4, dtype=bool)
        self._no_limit.flags.writeable = False
        self._views()
        self.reset()

    # ------------------------------------------------------------------ model set-up
    def _load(self, path: str):
        """Compile the MJCF at ``path``, index its names and verify it against finger_core."""
        self.model_file = path
        try:
            self.model = mujoco.MjModel.from_xml_path(path)
        except ValueError as exc:
            raise ConfigError('model', ' '.join(str(exc).split()), path) from None  # one line
        self.R = tendon_matrix()
        self._index()
        self._verify_model()

    def _id(self, kind, name: str) -> int:
        i = mujoco.mj_name2id(self.model, kind, name)
        if i < 0:
            raise ConfigError(f'model.{name}', f'no {kind.name[6:].lower()} of that name', self.model_file)
        return i

    def _index(self):
        m, ot = self.model, mujoco.mjtObj
        self._jnt = np.array([self._id(ot.mjOBJ_JOINT, n) for n in JOINT_NAMES])
        self._qadr = m.jnt_qposadr[self._jnt].copy()
        self._vadr = m.jnt_dofadr[self._jnt].copy()
        self._act = np.array([self._id(ot.mjOBJ_ACTUATOR, n) for n in ACTUATOR_NAMES])
        self._qslice = _contiguous(self._qadr, self.model_file)
        self._vslice = _contiguous(self._vadr, self.model_file)
        self._aslice = _contiguous(self._act, self.model_file)
        self._ten = np.array([self._id(ot.mjOBJ_TENDON, n) for n in TENDON_NAMES])
        env = [self._id(ot.mjOBJ_JOINT, n) for n in ENV_JOINTS]
        self._env_q = m.jnt_qposadr[env].copy()
        self._env_v = m.jnt_dofadr[env].copy()
        self._env_spring_jnt = env[2]
        self._site_tip = self._id(ot.mjOBJ_SITE, FINGERTIP_SITE)
        self._site_base = self._id(ot.mjOBJ_SITE, BASE_FRAME)
        self._body_base = self._id(ot.mjOBJ_BODY, BASE_FRAME)
        self._body_env_base = self._id(ot.mjOBJ_BODY, 'env_base')
        self._body_cyl = self._id(ot.mjOBJ_BODY, 'env_cylinder')
        self._links = [self._id(ot.mjOBJ_BODY, n) for n in LINK_BODIES]
        self._pad = self._id(ot.mjOBJ_GEOM, PAD_GEOM)
        self._surface = self._id(ot.mjOBJ_GEOM, SURFACE_GEOM)
        self._eq = self._id(ot.mjOBJ_EQUALITY, COUPLING_EQ)
        self._pair = self._id(ot.mjOBJ_PAIR, CONTACT_PAIR)
        self._key = self._id(ot.mjOBJ_KEY, HOME_KEY)
        finger_bodies = set()
        for b in range(m.nbody):
            p = b
            while p > 0:
                if p == self._body_base:
                    finger_bodies.add(b)
                    break
                p = m.body_parentid[p]
        self._finger_geoms = {g for g in range(m.ngeom) if m.geom_bodyid[g] in finger_bodies}

    def _views(self):
        """Live numpy views of the MjData arrays read every step (attribute access is slow)."""
        d = self.data
        qs, vs, us = self._qslice, self._vslice, self._aslice
        self._warnings = d.warning.number
        self._no_warnings = np.zeros_like(self._warnings).tobytes()
        self._v_q, self._v_qd = d.qpos[qs], d.qvel[vs]
        self._v_qall, self._v_qdall = d.qpos, d.qvel
        self._v_tau = d.qfrc_actuator[vs][:3]
        self._v_len, self._v_vel, self._v_frc = (d.actuator_length[us], d.actuator_velocity[us],
                                                 d.actuator_force[us])
        self._v_ctrl = d.ctrl[us]
        self._v_tip = d.site_xpos[self._site_tip]
        self._v_cyl_pos, self._v_cyl_quat = d.xpos[self._body_cyl], d.xquat[self._body_cyl]
        e = _contiguous(self._env_q[:2], self.model_file)
        f = _contiguous(self._env_v[:2], self.model_file)
        self._v_env_q, self._v_env_v = d.qpos[e], d.qvel[f]

    def _verify_model(self):
        """The MJCF must be the finger of finger_core: Eq. 12 frames, Eq. 3 routing, Eq. 17 fit."""
        m, g = self.model, FingerGeometry()

        def bad(key, reason):
            raise ConfigError(f'model.{key}', reason, self.model_file)

        if np.any(m.body_pos[self._body_base] != 0.0) or np.any(m.body_quat[self._body_base] != [1, 0, 0, 0]):
            bad(BASE_FRAME, 'must coincide with the world frame')
        lengths = (g.L0, g.L1, g.L2, g.L3)
        axes = ((1, 0, 0), (0, 0, 1), (0, 0, 1), (0, 0, 1))
        for j, (jid, body, length, axis) in enumerate(zip(self._jnt, self._links, lengths, axes)):
            if m.jnt_bodyid[jid] != body or m.jnt_type[jid] != mujoco.mjtJoint.mjJNT_HINGE:
                bad(JOINT_NAMES[j], f'must be the hinge of body {LINK_BODIES[j]}')
            if np.abs(m.jnt_axis[jid] - axis).max() > 1e-12 or np.abs(m.jnt_pos[jid]).max() > 1e-12:
                bad(JOINT_NAMES[j], f'must be at the body origin with axis {axis} (Eq. 12)')
            if np.abs(m.body_pos[body] - (0.0, length, 0.0)).max() > 1e-12 \
                    or np.abs(m.body_quat[body] - (1, 0, 0, 0)).max() > 1e-12:
                bad(LINK_BODIES[j], f'must sit at (0, {length}, 0) m of its parent, unrotated (Table 1)')
        if m.site_bodyid[self._site_tip] != self._links[3] \
                or np.abs(m.site_pos[self._site_tip] - (0.0, g.L4, 0.0)).max() > 1e-12:
            bad(FINGERTIP_SITE, f'must sit at (0, L4 = {g.L4}, 0) m of body distal (Eq. 12)')
        # Eq. 3: fixed tendon j has coefficient -R[i, j] on joint i (none on θ4)
        coef = np.zeros((4, 4))
        for j, t in enumerate(self._ten):
            if m.tendon_num[t] == 0 or np.any(m.wrap_type[m.tendon_adr[t]:m.tendon_adr[t] + m.tendon_num[t]]
                                              != mujoco.mjtWrap.mjWRAP_JOINT):
                bad(TENDON_NAMES[j], 'must be a fixed tendon')
            for w in range(m.tendon_adr[t], m.tendon_adr[t] + m.tendon_num[t]):
                i = list(self._jnt).index(m.wrap_objid[w]) if m.wrap_objid[w] in self._jnt else None
                if i is None:
                    bad(TENDON_NAMES[j], 'must span finger joints only')
                coef[i, j] += m.wrap_prm[w]
        if np.abs(coef[:3] + self.R).max() > 1e-15 or np.any(coef[3] != 0.0):
            bad('tendon', f'fixed-tendon coefficients must be -R of Eq. 3, got {coef[:3].tolist()}')
        for j, a in enumerate(self._act):
            if m.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_TENDON or m.actuator_trnid[a, 0] != self._ten[j]:
                bad(ACTUATOR_NAMES[j], f'must drive tendon {TENDON_NAMES[j]}')
        # Eq. 17 coupling
        e = self._eq
        if m.eq_type[e] != mujoco.mjtEq.mjEQ_JOINT or m.eq_obj1id[e] != self._jnt[3] \
                or m.eq_obj2id[e] != self._jnt[2]:
            bad(COUPLING_EQ, 'must be a joint equality j4_dip = poly(j3_pip)')
        check_coupling_fit(m.eq_data[e, :5].copy(), self.model_file)
        if np.any(m.qpos0[self._qadr] != 0.0):
            bad('qpos0', 'finger joint reference positions must be 0')
        if m.pair_geom1[self._pair] != self._pad or m.pair_geom2[self._pair] != self._surface:
            bad(CONTACT_PAIR, f'must be the pair ({PAD_GEOM}, {SURFACE_GEOM})')

    def _apply_config(self):
        m, c = self.model, self.config
        ph, td, env = c.physics, c.tendons, c.environment
        m.opt.timestep = ph.timestep
        m.opt.integrator = _INTEGRATORS[ph.integrator]
        m.opt.gravity[:] = ph.gravity
        m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
        # constraints as stiff as MuJoCo allows at this timestep (refsafe: timeconst >= 2 dt)
        tc = 2.0 * ph.timestep
        m.eq_solref[self._eq] = (tc, 1.0)
        m.pair_solref[self._pair] = (tc, 1.0)
        # tendons: force = -k ctrl - f_pre - k L - c dL/dt, clamped to [-max, 0]
        self.pretension = nullspace_pretension(self.R, td.pretension)
        for j, a in enumerate(self._act):
            m.actuator_gainprm[a, :] = 0.0
            m.actuator_gainprm[a, 0] = -td.stiffness
            m.actuator_biasprm[a, :] = 0.0
            m.actuator_biasprm[a, :3] = (-self.pretension[j], -td.stiffness, -td.damping)
            m.actuator_forcelimited[a] = 1
            m.actuator_forcerange[a] = (-td.max_tension, 0.0)
            m.actuator_ctrllimited[a] = 1
            m.actuator_ctrlrange[a] = (-td.spool_travel, td.spool_travel)
        # environment: spring-mounted rigid cylinder (stiffness set below, once the contact's
        # own compliance is known)
        m.qpos_spring[self._env_q[2]] = 0.0
        m.dof_damping[self._env_v[2]] = env.damping
        m.body_mass[self._body_cyl] = env.mass
        mu = env.friction
        m.pair_friction[self._pair] = (mu, mu, m.pair_friction[self._pair][2],
                                       m.pair_friction[self._pair][3], m.pair_friction[self._pair][4])
        # placement: env_base on the cylinder axis, its x axis along n
        n = env.placement.unit_normal
        self.contact_normal = n
        self.cylinder_radius = float(m.geom_size[self._surface, 0])
        self.pad_radius = float(m.geom_size[self._pad, 0])
        axis = np.asarray(env.placement.tip_at_contact) - (self.cylinder_radius + self.pad_radius) * n
        self.surface_axis = axis
        phi = math.atan2(n[1], n[0])
        m.body_pos[self._body_env_base] = axis
        m.body_quat[self._body_env_base] = (math.cos(phi / 2), 0.0, 0.0, math.sin(phi / 2))
        mujoco.mj_setConst(m, self.data)
        self.contact_compliance = self._contact_compliance()
        spring_compliance = 1.0 / env.stiffness - self.contact_compliance
        if spring_compliance < 0.1 / env.stiffness:  # the spring would be > 10x the surface
            raise ConfigError('environment.stiffness',
                              f'{env.stiffness} N/m is stiffer than this contact model can represent '
                              f'(its own compliance is {self.contact_compliance:.3g} m/N at this '
                              f'timestep; at most {0.9 / self.contact_compliance:.3g} N/m)')
        self.spring_stiffness = 1.0 / spring_compliance
        m.jnt_stiffness[self._env_spring_jnt] = self.spring_stiffness
        self._pre_over_k = self.pretension / td.stiffness
        self._pre_over_k_list = self._pre_over_k.tolist()
        # sensor model
        s = c.sensor
        self._noise_std = np.asarray(s.noise_std, dtype=float)
        self._noisy = bool(np.any(self._noise_std > 0.0))
        self._bias = np.asarray(s.bias, dtype=float)
        self._alpha = (1.0 - math.exp(-2.0 * math.pi * s.lowpass_cutoff * ph.control_dt)
                       if s.lowpass_cutoff > 0.0 else 1.0)
        self._ideal_sensor = not self._noisy and not np.any(self._bias) and self._alpha == 1.0
        self._split = ph.integrator != 'RK4'
        # constants read every step (attribute chains through the config dataclasses are slow)
        self._substeps = ph.substeps
        self._dt = ph.control_dt
        self._spool_travel = td.spool_travel
        motor_torque(np.zeros(4), td.screw_pitch)  # validates the pitch (ConfigError)
        self._pitch = td.screw_pitch
        self._ten_stiffness, self._ten_damping = td.stiffness, td.damping
        self._slack_threshold, self._max_tension = td.slack_threshold, td.max_tension
        self._offsets = env.motion.offsets
        self._static_env = env.motion.kind == 'static'
        self._env_spring_dof = int(self._env_v[2])

    def _contact_compliance(self) -> float:
        """Static compliance (m/N) of MuJoCo's soft fingertip contact along its normal.

        With constant impedance d (solimp d0 = dmax), MuJoCo's contact acts as a spring whose
        penetration per newton is R / (K d) = (1 - d) Â tc² ζ², with Â the model's diagonal
        inertia approximation (the two bodies' translational invweight0, a model constant)
        and (tc, ζ) = solref. It sits in series with env_spring, whose stiffness is chosen so
        that the series stiffness is exactly environment.stiffness.
        """
        m = self.model
        d0, dmax = m.pair_solimp[self._pair, 0], m.pair_solimp[self._pair, 1]
        if abs(d0 - dmax) > 1e-12:
            raise ConfigError(f'model.{CONTACT_PAIR}', 'solimp must have d0 = dmax (constant impedance)',
                              self.model_file)
        tc, zeta = m.pair_solref[self._pair]
        a_hat = (m.body_invweight0[m.geom_bodyid[self._pad], 0]
                 + m.body_invweight0[m.geom_bodyid[self._surface], 0])
        return float((1.0 - dmax) * a_hat * tc * tc * zeta * zeta)

    # ------------------------------------------------------------------ public API
    @property
    def control_dt(self) -> float:
        return self.config.physics.control_dt

    def initial_spool_command(self) -> np.ndarray:
        """Spool command (4,) m that holds the initial (home) pose at pretension: Rᵀθ0[:3] (Eq. 18)."""
        q0 = self.model.key_qpos[self._key][self._qadr]
        return self.R.T @ q0[:3]

    def reset(self):
        """Back to the home keyframe at k = 0 with the hold command; reseeds the sensor noise."""
        m, d = self.model, self.data
        mujoco.mj_resetDataKeyframe(m, d, self._key)
        self._k = 0
        self._rng = np.random.default_rng(self.config.sensor.seed)
        self._spool = self.initial_spool_command()
        self._at_limit = self._no_limit
        self._apply_command()
        self._pin_environment(0)
        mujoco.mj_forward(m, d)
        self._check()
        self._wrench_true, self._in_contact, self._link_contact = self._contact_wrench()
        self._filtered = self._wrench_true.copy()
        self._filtered[:3] += self._bias  # the filter starts at the (noise-free) first reading
        self._state = None

    def set_spool_command(self, s):
        """Spool positions s (4,) m for the next step() (ZOH); clamped to ±tendons.spool_travel.

        Raises InputError for anything that is not 4 finite numbers; the previous command stays.
        """
        vals = finite_floats(s, 4, 'spool command (m)')
        lim = self._spool_travel
        if max(vals) > lim or min(vals) < -lim:
            a = np.array(vals)
            self._at_limit = np.abs(a) > lim
            a = np.clip(a, -lim, lim)
        else:
            a = np.array(vals)
            self._at_limit = self._no_limit
        self._spool = a

    def set_joint_state(self, q, qd=None):
        """Teleport the finger joints to q (4,) rad (and qd (4,) rad/s, default 0), then forward.

        For tests and initial poses; the DIP coupling is not enforced by this call (pass a
        consistent θ4, e.g. from ``finger_core.kinematics.coupled_joints``). The pending spool
        command is applied too, so the returned state's tensions belong to it.
        """
        q = finite_array(q, 4, 'joint state q (rad)')
        qd = np.zeros(4) if qd is None else finite_array(qd, 4, 'joint state qd (rad/s)')
        self.data.qpos[self._qadr] = q
        self.data.qvel[self._vadr] = qd
        self._apply_command()
        mujoco.mj_forward(self.model, self.data)
        self._check()
        self._wrench_true, self._in_contact, self._link_contact = self._contact_wrench()
        self._state = None

    def step(self):
        """Advance one control period (substeps MuJoCo steps with the current spool command).

        Raises SimulationInstabilityError on any MuJoCo warning (bad acceleration, ...) or a
        non-finite state; the simulator is then left as it is (never silently reset).
        """
        m, d = self.model, self.data
        # _apply_command(), inlined: this runs every control period
        self._applied = self._spool
        self._applied_at_limit = self._at_limit
        self._v_ctrl[:] = self._spool
        n = self._substeps
        if self._split:
            # mj_forward of the previous step() holds the position/velocity stage: finish it
            mujoco.mj_step2(m, d)
            if n > 1:
                mujoco.mj_step(m, d, nstep=n - 1)
        else:
            mujoco.mj_step(m, d, nstep=n)
        self._k += 1
        env_v = self._v_env_v
        v_mount = float(env_v[0])
        self._pin_environment(self._k)
        # The cylinder hangs on env_spring below the carriage: re-pinning the carriage's normal
        # velocity must not teleport the cylinder's (a 0.1 m/s jump at a ramp's start kicked
        # the contact by ~2.4 N in one period); its absolute velocity changes only by forces.
        self._v_qdall[self._env_spring_dof] -= float(env_v[0]) - v_mount
        mujoco.mj_forward(m, d)
        self._check()
        self._update_sensor()
        self._state = None

    def state(self) -> SimState:
        """The current state (cached until the next step/reset)."""
        if self._state is None:
            self._state = self._make_state()
        return self._state

    def render(self, path: str, camera: str = 'contact', width: int = 960, height: int = 720):
        """Write a PNG of the current state seen from ``camera`` (MUJOCO_GL=egl works headless)."""
        from PIL import Image
        renderer = mujoco.Renderer(self.model, height=height, width=width)
        try:
            renderer.update_scene(self.data, camera=camera)
            Image.fromarray(renderer.render()).save(path)
        finally:
            renderer.close()
        return path

    # ------------------------------------------------------------------ internals
    def _apply_command(self):
        """The pending spool command becomes the one in MuJoCo's ctrl (and in the state)."""
        self._applied = self._spool
        self._applied_at_limit = self._at_limit
        self._v_ctrl[:] = self._spool

    def _pin_environment(self, k: int):
        """Prescribed surface motion over [t_k, t_k+1]: pose at t_k, mean velocity of the period."""
        if self._static_env:
            # static surface: pose and velocity are zero at every step
            self._v_env_q[:] = _ZERO2
            self._v_env_v[:] = _ZERO2
            return
        dt = self._dt
        offsets = self._offsets
        n0, z0 = offsets(k * dt)
        n1, z1 = offsets((k + 1) * dt)
        self._v_env_q[:] = (n0, z0)
        self._v_env_v[:] = ((n1 - n0) / dt, (z1 - z0) / dt)

    def _check(self):
        d = self.data
        if self._warnings.tobytes() != self._no_warnings:
            texts = [f'{_WARNING_NAMES.get(i, str(i))} ({mujoco.mju_warningText(i, d.warning[i].lastinfo)})'
                     for i in np.flatnonzero(self._warnings)]
            raise SimulationInstabilityError(
                f'MuJoCo warning {"; ".join(texts)} at step {self._k} '
                f'(t = {self._k * self.control_dt:.4f} s): the physics diverged; reduce '
                'physics.control_dt/substeps or the stiffness')
        # a NaN/Inf anywhere reaches qvel within one step (and MuJoCo flags qacc itself)
        qd, q = self._v_qdall, self._v_qall
        if not (math.isfinite(float(qd @ qd)) and math.isfinite(float(q @ q))):
            raise SimulationInstabilityError(
                f'non-finite state at step {self._k} (t = {self._k * self.control_dt:.4f} s)')

    def _contact_wrench(self):
        """(6,) wrench of the environment on the fingertip pad about the fingertip site, in
        finger_base (= world), from MuJoCo's contact forces; plus in_contact, link_contact.

        Plain float arithmetic: this runs every control step on one or two contacts.
        """
        d = self.data
        ncon = d.ncon
        if not ncon:
            return self._zero6, False, False
        fx = fy = fz = tx = ty = tz = 0.0
        touching = link = False
        con = d.contact
        geoms = con.geom.tolist()
        pad, surface = self._pad, self._surface
        for i, (a, b) in enumerate(geoms):
            if (a == pad and b == surface) or (a == surface and b == pad):
                touching = True
                mujoco.mj_contactForce(self.model, d, i, self._buf6)
                f0, f1, f2, m0, m1, m2 = self._buf6.tolist()
                r = con.frame[i].tolist()   # rows: normal, tangent 1, tangent 2
                sgn = -1.0 if a == pad else 1.0  # the force acts on geom2; the pad gets its opposite
                gx = sgn * (r[0] * f0 + r[3] * f1 + r[6] * f2)
                gy = sgn * (r[1] * f0 + r[4] * f1 + r[7] * f2)
                gz = sgn * (r[2] * f0 + r[5] * f1 + r[8] * f2)
                px, py, pz = (con.pos[i] - self._v_tip).tolist()
                fx += gx
                fy += gy
                fz += gz
                tx += py * gz - pz * gy + sgn * (r[0] * m0 + r[3] * m1 + r[6] * m2)
                ty += pz * gx - px * gz + sgn * (r[1] * m0 + r[4] * m1 + r[7] * m2)
                tz += px * gy - py * gx + sgn * (r[2] * m0 + r[5] * m1 + r[8] * m2)
            elif (a == surface and b in self._finger_geoms) or (b == surface and a in self._finger_geoms):
                link = True
        return np.array((fx, fy, fz, tx, ty, tz)), touching, link

    def _update_sensor(self):
        """Fingertip force sensor: lowpass(true + bias + noise) on the force, lowpass(true) on
        the torque (first-order, y += a (x - y), a = 1 - exp(-2π fc dt)); seeded noise."""
        self._wrench_true, self._in_contact, self._link_contact = self._contact_wrench()
        if self._ideal_sensor:
            self._filtered = self._wrench_true
            return
        raw = self._wrench_true.copy()
        raw[:3] += self._bias
        if self._noisy:
            raw[:3] += self._rng.standard_normal(3) * self._noise_std
        self._filtered = self._filtered + self._alpha * (raw - self._filtered)

    def _make_state(self) -> SimState:
        # Plain floats for the (4,) tendon quantities (each numpy call on a (4,) array costs
        # more than the arithmetic), then one float block whose read-only slices are the
        # state's arrays. Same operations in the same order as the array form, so the same bits.
        ln = self._v_len.tolist()
        ap = self._applied.tolist()
        pre = self._pre_over_k_list
        ten = [-f for f in self._v_frc.tolist()]
        st = [ln[i] + pre[i] + ap[i] for i in range(4)]   # δ = f_pre/k + s - Rᵀθ[:3]
        pitch, c, kk = self._pitch, self._ten_damping, self._ten_stiffness
        tq = [f * pitch / _TWO_PI for f in ten]            # Eq. 4: d f / 2π
        dem = [v * c + kk * x for v, x in zip(self._v_vel.tolist(), st)]  # k δ + c δ̇
        b = np.array(self._v_q.tolist() + self._v_qd.tolist() + self._v_tau.tolist() + [0.0]
                     + ln + st + ap + ten + tq + self._filtered.tolist()
                     + self._wrench_true.tolist() + self._v_tip.tolist()
                     + self._v_cyl_pos.tolist() + self._v_cyl_quat.tolist())
        thr, fmax = self._slack_threshold, self._max_tension
        flags = np.array(self._applied_at_limit.tolist() + [f < thr for f in ten]
                         + [x > fmax for x in dem], dtype=bool)
        b.flags.writeable = False  # views taken from here on are read-only too
        flags.flags.writeable = False
        k = self._k
        # SimState(...) without the frozen dataclass __init__ (19 object.__setattr__ calls):
        # the instance is the same frozen SimState, built by filling its __dict__
        state = _new_object(SimState)
        state.__dict__.update(
            k=k, t=k * self._dt, q=b[0:4], qd=b[4:8], effort=b[8:12], tendon_length=b[12:16],
            tendon_stretch=b[16:20], spool=b[20:24], spool_at_limit=flags[0:4], tension=b[24:28],
            motor_torque=b[28:32], slack=flags[4:8], overtension=flags[8:12], wrench=b[32:38],
            wrench_true=b[38:44], in_contact=bool(self._in_contact),
            link_contact=bool(self._link_contact), fingertip=b[44:47], env_pose=b[47:54])
        return state
