"""The MJCF model: conventions, Eq. 12 kinematics, Eq. 3 routing, Eq. 17 coupling fit (the
stored fit re-derived by the LP; the start-up check without it), and every scene stepping
10 s of random spool commands without a MuJoCo warning."""

import mujoco
import numpy as np
import pytest
import yaml

from finger_core.coupling import fit_polynomial, theta4_from_theta3
from finger_core.errors import ConfigError
from finger_core.geometry import BASE_FRAME, JOINT_NAMES, TENDON_NAMES, CouplingParams, FingerGeometry
from finger_core.kinematics import forward_kinematics
from finger_core.testing import ASSERT_NO_SCIPY, run_python
from finger_core.tendons import tendon_matrix
from hand_sim_node.sim_config import SimConfig
from finger_core.coupling_fit import (COUPLING_COEF_TOL, COUPLING_FIT_RANGE, COUPLING_FIT_SAMPLES,
                                      COUPLING_OPTIMALITY_TOL, coupling_fit_error, coupling_fit_yaml,
                                      coupling_polycoef, stored_coupling_fit)
from hand_sim_node.model import (ACTUATOR_NAMES, COUPLING_FIT_FILE, FINGER_XML, SCENE_XML,
                                 verify_model)
from hand_sim_node.simulator import FingerSimulator

SCENES = (FINGER_XML, SCENE_XML)


@pytest.fixture(scope='module')
def scene():
    m = mujoco.MjModel.from_xml_path(SCENE_XML)
    return m, mujoco.MjData(m)


@pytest.mark.parametrize('path', SCENES)
def test_menagerie_conventions(path):
    m = mujoco.MjModel.from_xml_path(path)
    text = open(path, encoding='utf-8').read()
    assert '\t' not in text
    for i, line in enumerate(text.splitlines(), 1):
        indent = len(line) - len(line.lstrip(' '))
        stripped = line.strip()
        if stripped and not stripped.startswith(('<', '-->')):
            continue  # continuation of an attribute list or a comment
        assert indent % 2 == 0, f'{path}:{i}: indent {indent} is not a multiple of 2'
    for n in JOINT_NAMES:
        assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) >= 0, n
    for n in TENDON_NAMES:
        assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, n) >= 0, n
    for n in ACTUATOR_NAMES:
        assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, n) >= 0, n
    for n in ('fingertip', BASE_FRAME):
        assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, n) >= 0, n
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, 'home') >= 0
    # the home keyframe satisfies the coupling: theta4 = poly(0)
    k = m.key('home')
    assert k.qpos[3] == pytest.approx(stored_coupling_fit(COUPLING_FIT_FILE)['polycoef'][0], abs=1e-12)


def test_forward_kinematics_equals_the_fingertip_site(scene):
    """Eq. 12 (finger_core) vs MuJoCo's fingertip site: < 1e-9 m over 1,000 random poses."""
    m, d = scene
    rng = np.random.default_rng(12)
    site = m.site('fingertip').id
    lo, hi = m.jnt_range[:4, 0], m.jnt_range[:4, 1]
    worst = 0.0
    for _ in range(1000):
        q = rng.uniform(lo - 0.2, hi + 0.2)  # a little beyond the limits too
        d.qpos[:4] = q
        mujoco.mj_kinematics(m, d)
        worst = max(worst, float(np.abs(d.site_xpos[site] - forward_kinematics(q)).max()))
    assert worst < 1e-9
    g = FingerGeometry()
    assert np.allclose(m.site('fingertip').pos, [0.0, g.L4, 0.0])


def test_tendon_coefficients_are_minus_R(scene):
    m, _ = scene
    R = tendon_matrix()
    for j, name in enumerate(TENDON_NAMES):
        t = m.tendon(name).id
        coef = np.zeros(4)
        for w in range(m.tendon_adr[t], m.tendon_adr[t] + m.tendon_num[t]):
            coef[m.wrap_objid[w]] += m.wrap_prm[w]
        assert np.array_equal(coef[:3], -R[:, j]), name
        assert coef[3] == 0.0


def test_joint_limits_cover_the_paper_pose(scene):
    m, _ = scene
    target = np.array([0.0, -0.17, -1.25, theta4_from_theta3(-1.25)])
    assert np.all(m.jnt_range[:4, 0] < target) and np.all(target < m.jnt_range[:4, 1])
    assert tuple(m.jnt_range[2]) == COUPLING_FIT_RANGE


def test_stored_coupling_fit_is_the_lp_fit_of_the_current_geometry():
    """models/dip_coupling_fit.yaml, which the simulator checks the MJCF against at start-up,
    is what the LP gives for finger_core's CouplingParams today: a change of the coupling
    geometry (or of Eq. 17's code) without regenerating the stored fit fails here."""
    fit = stored_coupling_fit(COUPLING_FIT_FILE)
    p = CouplingParams()
    assert fit['coupling'] == {f: getattr(p, f) for f in ('rho', 'rp', 'Lg', 'rt', 'L3', 'branch')}
    assert fit['range'] == COUPLING_FIT_RANGE and fit['samples'] == COUPLING_FIT_SAMPLES
    # to the tolerance the start-up check allows between the MJCF and the stored fit (the
    # pinned scipy reproduces the file to the last bit)
    coeffs, err = coupling_polycoef(*COUPLING_FIT_RANGE, COUPLING_FIT_SAMPLES, p)
    assert np.abs(np.subtract(fit['polycoef'], coeffs)).max() < COUPLING_COEF_TOL
    assert fit['max_error'] == pytest.approx(err, abs=COUPLING_COEF_TOL)
    # coupling_fit_yaml (the regeneration tool) reproduces the file's numbers
    regenerated = yaml.safe_load(coupling_fit_yaml(p))
    assert np.abs(np.subtract(regenerated['polycoef'], fit['polycoef'])).max() < COUPLING_COEF_TOL
    assert regenerated['coupling'] == fit['coupling']


def test_coupling_fit_certificate_without_lp():
    """The start-up check's optimality certificate (de la Vallée Poussin bound): the stored
    fit is within COUPLING_OPTIMALITY_TOL of the best quartic; a perturbed one, or the right
    coefficients for a changed geometry, is not."""
    c = stored_coupling_fit(COUPLING_FIT_FILE)['polycoef']
    worst, bound = coupling_fit_error(c)
    assert 0.0 <= worst - bound < COUPLING_OPTIMALITY_TOL
    assert worst == stored_coupling_fit(COUPLING_FIT_FILE)['max_error']
    bumped = (c[0], c[1], c[2] + 1e-6, c[3], c[4])
    worst, bound = coupling_fit_error(bumped)
    assert worst - bound > 10 * COUPLING_OPTIMALITY_TOL
    worst, bound = coupling_fit_error(c, CouplingParams(rho=1.53))
    assert worst - bound > 10 * COUPLING_OPTIMALITY_TOL


def test_simulator_start_imports_no_scipy():
    """Issue 7's memory budget: the simulator node checks the coupling without the LP."""
    run_python('import hand_sim_node.node\n'
               'from hand_sim_node.simulator import FingerSimulator\n'
               'FingerSimulator()\n' + ASSERT_NO_SCIPY, timeout=120)


def test_coupling_polynomial_is_the_eq17_fit(scene):
    m, _ = scene
    coeffs, err = coupling_polycoef()
    eq = m.equality('dip_coupling')
    assert np.abs(eq.data[:5] - coeffs).max() < COUPLING_COEF_TOL
    assert np.abs(eq.data[:5] - stored_coupling_fit(COUPLING_FIT_FILE)['polycoef']).max() < COUPLING_COEF_TOL
    # minimax fit beats finger_core's least-squares fit and stays well inside the 1e-3 budget
    _, lsq_err = fit_polynomial(lo=COUPLING_FIT_RANGE[0], hi=COUPLING_FIT_RANGE[1])
    assert err < 3.1e-4 < lsq_err
    x = np.linspace(*COUPLING_FIT_RANGE, 777)
    fit = np.polynomial.polynomial.polyval(x, coeffs)
    exact = np.array([theta4_from_theta3(t) for t in x])
    assert np.abs(fit - exact).max() <= err + 1e-9
    # branch -1: the distal joint flexes with the middle one
    assert np.polynomial.polynomial.polyval(-1.25, coeffs) == pytest.approx(-0.6119, abs=5e-4)


def test_simulator_refuses_a_model_that_drifted_from_finger_core():
    sim = FingerSimulator()
    verify_model(sim.model, sim.index)   # as loaded: accepted
    sim.model.site_pos[sim.index.site_tip, 1] = 0.021          # L4 = 21 mm instead of 20
    with pytest.raises(ConfigError, match='model.fingertip'):
        verify_model(sim.model, sim.index)
    sim = FingerSimulator()
    sim.model.eq_data[sim.index.eq, 2] += 1e-6
    with pytest.raises(ConfigError, match='model.dip_coupling'):
        verify_model(sim.model, sim.index)
    sim = FingerSimulator()
    sim.model.wrap_prm[0] = -0.0056
    with pytest.raises(ConfigError, match='model.tendon'):
        verify_model(sim.model, sim.index)


def test_finger_alone_steps_10_s_of_random_spool_commands():
    m = mujoco.MjModel.from_xml_path(FINGER_XML)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key('home').id)
    rng = np.random.default_rng(3)
    lo, hi = m.actuator_ctrlrange[:, 0], m.actuator_ctrlrange[:, 1]
    for _ in range(10000):
        d.ctrl[:] = rng.uniform(lo, hi)
        mujoco.mj_step(m, d, nstep=5)
    assert not d.warning.number.any()
    assert np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))


@pytest.mark.parametrize('stiffness', [10000.0, 80000.0])
def test_scene_steps_10_s_of_random_spool_commands(stiffness):
    """Through the simulator (which raises on any MuJoCo warning): uniform random spool
    commands over the whole travel, redrawn every 1 ms, slam the finger into its limits and
    into the surface; nothing may diverge. The drives' rate limit is lifted (it would turn the
    jumps into a slow random walk that never reaches the surface)."""
    sim = FingerSimulator(SimConfig.from_dict({'environment': {'stiffness': stiffness},
                                               'tendons': {'spool_rate_limit': 1e6}}))
    rng = np.random.default_rng(4)
    travel = sim.config.tendons.spool_travel
    touched = 0
    for _ in range(10000):
        sim.set_spool_command(rng.uniform(-travel, travel, 4))
        sim.step()
        touched += sim.state().in_contact or sim.state().link_contact
    assert sim.state().t == 10.0
    assert touched > 0  # the random motion did reach the surface
    assert not sim.data.warning.number.any()
