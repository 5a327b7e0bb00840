"""The MJCF model: conventions, Eq. 12 kinematics, Eq. 3 routing, Eq. 17 coupling fit, and
every scene stepping 10 s of random spool commands without a MuJoCo warning."""

import mujoco
import numpy as np
import pytest

from finger_core.coupling import fit_polynomial, theta4_from_theta3
from finger_core.errors import ConfigError
from finger_core.geometry import BASE_FRAME, JOINT_NAMES, TENDON_NAMES, FingerGeometry
from finger_core.kinematics import forward_kinematics
from finger_core.tendons import tendon_matrix
from hand_sim_node.sim_config import SimConfig
from hand_sim_node.simulator import (ACTUATOR_NAMES, COUPLING_FIT_RANGE, FINGER_XML, SCENE_XML,
                                     FingerSimulator, coupling_polycoef)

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
    assert k.qpos[3] == pytest.approx(coupling_polycoef()[0][0], abs=1e-12)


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


def test_coupling_polynomial_is_the_eq17_fit(scene):
    m, _ = scene
    coeffs, err = coupling_polycoef()
    eq = m.equality('dip_coupling')
    assert np.abs(eq.data[:5] - coeffs).max() < 1e-9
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
    sim.model.site_pos[sim._site_tip, 1] = 0.021          # L4 = 21 mm instead of 20
    with pytest.raises(ConfigError, match='model.fingertip'):
        sim._verify_model()
    sim = FingerSimulator()
    sim.model.eq_data[sim._eq, 2] += 1e-6
    with pytest.raises(ConfigError, match='model.dip_coupling'):
        sim._verify_model()
    sim = FingerSimulator()
    sim.model.wrap_prm[0] = -0.0056
    with pytest.raises(ConfigError, match='model.tendon'):
        sim._verify_model()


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
    into the surface; nothing may diverge."""
    sim = FingerSimulator(SimConfig.from_dict({'environment': {'stiffness': stiffness}}))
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
