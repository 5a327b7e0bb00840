"""FingerSimulator: API, tendon model (Eqs. 3, 4), coupling in motion (Eq. 17), contact
stiffness and friction of the environment, sensor model, determinism, instability."""
import dataclasses
import math

import numpy as np
import pytest

from finger_core.coupling import theta4_from_theta3
from finger_core.errors import ConfigError, InputError, SimulationInstabilityError
from finger_core.kinematics import coupled_joints
from finger_core.tendons import motor_torque, nullspace_pretension
from finger_core.profile import min_jerk_fraction as min_jerk
from hand_sim_node.sim_config import SimConfig
from hand_sim_node.simulator import FINGER_XML, SCENE_XML, FingerSimulator, SimState
from sim_helpers import R, THETA_F, along_normal, make, paper_push, radial, run


# ---------------------------------------------------------------------------------- API
def test_initial_state():
    sim = FingerSimulator()
    s = sim.state()
    assert isinstance(s, SimState) and s.k == 0 and s.t == 0.0
    for name, shape in (('q', 4), ('qd', 4), ('effort', 4), ('tendon_length', 4),
                        ('tendon_stretch', 4), ('spool', 4), ('tension', 4), ('motor_torque', 4),
                        ('wrench', 6), ('wrench_true', 6), ('fingertip', 3), ('env_pose', 7)):
        v = getattr(s, name)
        assert v.shape == (shape,) and v.dtype == float, name
        with pytest.raises(ValueError):
            v[0] = 1.0  # read-only
    for name in ('slack', 'overtension', 'spool_at_limit'):
        assert getattr(s, name).dtype == bool and getattr(s, name).shape == (4,)
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.k = 3
    assert np.array_equal(sim.initial_spool_command(), np.zeros(4))
    # home pose at pretension: tensions are the null-space pretension, no net joint torque
    f_pre = nullspace_pretension(R, sim.config.tendons.pretension)
    assert np.allclose(s.tension, f_pre, atol=1e-9)
    assert np.allclose(s.effort, 0.0, atol=1e-9)
    assert s.q[3] == pytest.approx(theta4_from_theta3(0.0), abs=3.1e-4)
    assert not s.in_contact and not s.slack.any() and not s.overtension.any()
    w, x, y, z = s.env_pose[3:]
    assert x == 0.0 and y == 0.0  # a rotation about the cylinder axis (z) ...
    assert np.allclose([w * w - z * z, 2 * w * z, 0.0], sim.contact_normal)  # ... taking x to n


def test_time_is_exactly_k_times_control_dt():
    sim = FingerSimulator()
    for _ in range(1234):
        sim.step()
    s = sim.state()
    assert s.k == 1234 and s.t == 1234 * 0.001
    sim.reset()
    assert sim.state().k == 0 and sim.state().t == 0.0


@pytest.mark.parametrize('bad', [np.full(4, np.nan), [0.0, 0.0, np.inf, 0.0], np.zeros(3),
                                 np.zeros((2, 2)), 'four', [0, 0, 0, None]])
def test_bad_spool_command_is_refused_and_the_last_good_one_kept(bad):
    sim = FingerSimulator()
    sim.set_spool_command([0.0002, 0.0, 0.0, 0.0])   # within the drives' rate limit
    with pytest.raises(InputError):
        sim.set_spool_command(bad)
    sim.step()
    assert np.array_equal(sim.state().spool, [0.0002, 0.0, 0.0, 0.0])


def test_spool_travel_is_clamped_and_flagged():
    sim = make(tendons={'spool_rate_limit': 1e6})   # the travel clamp alone
    travel = sim.config.tendons.spool_travel
    sim.set_spool_command([0.1, -0.1, 0.0, 0.01])
    sim.step()
    s = sim.state()
    assert np.array_equal(s.spool, [travel, -travel, 0.0, 0.01])
    assert list(s.spool_at_limit) == [True, True, False, False]
    assert not s.spool_rate_limited.any()
    assert sim.clamp_counts() == {'travel': (1, 1, 0, 0), 'rate': (0, 0, 0, 0)}


def test_spool_rate_is_limited_per_step_and_counted():
    """A motor driver's top speed: a 1 mm jump moves each spool by at most
    spool_rate_limit * control_dt per step, around the last applied command, and every
    clamped step is counted per spool; commands within the rate pass bit for bit."""
    sim = FingerSimulator()
    dmax = sim.config.tendons.spool_rate_limit * sim.control_dt
    assert dmax == pytest.approx(0.25e-3)
    target = np.array([0.001, -0.001, 0.0, 0.5 * dmax])
    sim.set_spool_command(target)
    seen = []
    for _ in range(6):
        sim.step()
        seen.append(sim.state().spool.copy())
        assert np.all(np.abs(np.diff([np.zeros(4)] + seen, axis=0)[-1]) <= dmax * (1 + 1e-12))
    assert list(seen[0]) == [dmax, -dmax, 0.0, 0.5 * dmax]
    assert list(sim.state().spool) == list(target)   # reached after ceil(1 mm / dmax) = 4 steps
    assert sim.clamp_counts() == {'travel': (0, 0, 0, 0), 'rate': (3, 3, 0, 0)}
    # the flags belong to the step: clamped in the first three, not after
    sim.reset()
    sim.set_spool_command(target)
    sim.step()
    assert list(sim.state().spool_rate_limited) == [True, True, False, False]
    for _ in range(3):
        sim.step()
    assert not sim.state().spool_rate_limited.any()
    # a travel clamp and a rate clamp in one command: travel first, then rate
    sim = make(tendons={'spool_travel': 0.0001})
    sim.set_spool_command([0.01, 0.0, 0.0, 0.0])
    sim.step()
    assert sim.state().spool[0] == 0.0001 and sim.state().spool_at_limit[0]
    assert sim.clamp_counts() == {'travel': (1, 0, 0, 0), 'rate': (0, 0, 0, 0)}
    # reset clears the counts; a teleport (set_joint_state) applies the command unlimited
    sim = FingerSimulator()
    sim.set_spool_command([0.002, 0.0, 0.0, 0.0])
    sim.set_joint_state(sim.state().q)
    assert sim.state().spool[0] == 0.002
    sim.step()
    assert sim.state().spool[0] == 0.002 and sim.clamp_counts()['rate'] == (0, 0, 0, 0)
    with pytest.raises(ConfigError, match='tendons.spool_rate_limit'):
        make(tendons={'spool_rate_limit': 0.0})


def test_set_joint_state_validates():
    sim = FingerSimulator()
    with pytest.raises(InputError):
        sim.set_joint_state([0.0, np.nan, 0.0, 0.0])
    with pytest.raises(InputError):
        sim.set_joint_state([0.0, 0.0, 0.0])


# ---------------------------------------------------------------------------------- tendons
def test_generalized_forces_are_R_f():
    """τ = R f (Eq. 3) to < 1e-9 N·m, and f = clip(k δ + c δ̇, 0, max) with the spool's δ."""
    sim = FingerSimulator()
    td = sim.config.tendons
    f_pre = nullspace_pretension(R, td.pretension)
    rng = np.random.default_rng(5)
    lo, hi = sim.model.jnt_range[:4, 0], sim.model.jnt_range[:4, 1]
    worst = 0.0
    clamped = slack = 0
    for _ in range(300):
        q = rng.uniform(lo, hi)
        qd = rng.normal(0.0, 2.0, 4)
        sim.set_spool_command(R.T @ q[:3] + rng.normal(0.0, 0.002, 4))
        sim.set_joint_state(q, qd)
        s = sim.state()
        worst = max(worst, float(np.abs(s.effort[:3] - R @ s.tension).max()))
        assert s.effort[3] == 0.0
        stretch = f_pre / td.stiffness + s.spool - R.T @ q[:3]
        assert np.allclose(s.tendon_stretch, stretch, atol=1e-15)
        assert np.allclose(s.tendon_length, -R.T @ q[:3], atol=1e-15)
        demand = td.stiffness * stretch + td.damping * (-R.T @ qd[:3])
        assert np.allclose(s.tension, np.clip(demand, 0.0, td.max_tension), atol=1e-9)
        assert np.array_equal(s.overtension, demand > td.max_tension)
        assert np.array_equal(s.slack, s.tension < td.slack_threshold)
        assert np.allclose(s.motor_torque, motor_torque(s.tension, td.screw_pitch), atol=1e-15)
        clamped += s.overtension.any()
        slack += s.slack.any()
    assert worst < 1e-9
    assert clamped and slack  # both clamps were exercised


def test_a_commanded_push_gives_zero_tension():
    sim = FingerSimulator()
    push = np.array([-0.01, 0.0, -0.004, 0.0])  # carriages 1 and 3 pushed out (extended)
    sim.set_spool_command(push)
    sim.set_joint_state(sim.state().q)
    s = sim.state()
    assert s.tension[0] == 0.0 and s.tension[2] == 0.0
    assert s.slack[0] and s.slack[2] and not s.slack[1] and not s.slack[3]
    assert np.allclose(s.effort[:3], R[:, [1, 3]] @ s.tension[[1, 3]], atol=1e-12)
    for _ in range(50):  # and it stays so while the finger moves
        sim.step()
        st = sim.state()
        assert np.all(st.tension >= 0.0)
        assert np.allclose(st.effort[:3], R @ st.tension, atol=1e-9)


def test_over_tension_is_flagged_and_the_drive_saturates():
    sim = FingerSimulator()
    sim.set_spool_command([0.0, 0.0, 0.0, 0.02])  # 20 mm retraction: k δ ≈ 2,000 N
    sim.set_joint_state(sim.state().q)
    s = sim.state()
    assert s.overtension[3] and not s.overtension[:3].any()
    assert s.tension[3] == sim.config.tendons.max_tension


def test_hold_command_holds_the_pose():
    sim = make(environment={'placement': {'tip_at_contact': [0.3, 0.3, 0.0]}})  # out of reach
    q = coupled_joints(THETA_F)
    sim.set_spool_command(R.T @ q[:3])
    sim.set_joint_state(q)
    for _ in range(1000):
        sim.step()
    s = sim.state()
    # only gravity (about the abduction axis, -z) loads the finger
    assert np.abs(s.q[1:3] - q[1:3]).max() < 1e-5
    assert abs(s.q[0]) < 3e-3
    assert np.abs(s.qd).max() < 1e-3


# ---------------------------------------------------------------------------------- coupling
def test_theta4_follows_eq17_in_motion():
    """|θ4 - Eq. 17(θ3)| < 1e-3 rad while θ3 sweeps the joint range at up to ~14 rad/s.

    The surface is moved out of reach: an impact of the fingertip at 14 rad/s adds a
    transient constraint violation of ~4e-4 rad (still < 1e-3 in total, docs/model.md)."""
    sim = make(environment={'placement': {'tip_at_contact': [0.3, 0.3, 0.0]}})

    def command(t):
        r = min_jerk(t, 0.3)
        th = r * np.array([0.1 * math.sin(2 * math.pi * 1.3 * t),
                           -0.6 - 0.5 * math.sin(2 * math.pi * 0.7 * t),
                           -0.8 - 0.75 * math.sin(2 * math.pi * 3.0 * t)])
        return R.T @ th

    worst, q3, qd3 = 0.0, [], 0.0
    for _ in range(2500):
        sim.set_spool_command(command(sim.state().t))
        sim.step()
        s = sim.state()
        worst = max(worst, abs(s.q[3] - theta4_from_theta3(s.q[2])))
        q3.append(s.q[2])
        qd3 = max(qd3, abs(s.qd[2]))
    assert min(q3) < -1.5 and max(q3) > -0.05  # the whole range was swept
    assert qd3 > 10.0                          # in motion
    assert worst < 1e-3


# ---------------------------------------------------------------------------------- environment
def test_free_space_trajectory_touches_the_surface_at_about_0_48_s():
    sim = FingerSimulator()
    command = paper_push(sim)
    first = None
    for _ in range(600):
        sim.set_spool_command(command(sim.state().t))
        sim.step()
        if sim.state().in_contact and first is None:
            first = sim.state().t
    assert first is not None and 0.47 <= first <= 0.50
    s = sim.state()
    assert s.wrench_true[:3] @ sim.contact_normal > 0.0  # the environment pushes along +n


@pytest.mark.parametrize('stiffness', [10000.0, 80000.0])
def test_contact_stiffness_is_the_configured_one(stiffness):
    """Static pushes of increasing depth (up to ~6.5 N): ΔF/Δx within 2% of the configured
    stiffness, both along the surface's compliance axis n̂ (measured ~0.1%) and along the
    actual contact normal (~1%: friction and the off-axis contact load the 1-DOF spring
    obliquely once the fingertip has rolled a fraction of a millimetre, docs/model.md)."""
    sim = make(environment={'stiffness': stiffness})
    run(sim, paper_push(sim), 500)
    axis, normal = [], []
    for depth in (0.02, 0.04, 0.06, 0.08):
        command = paper_push(sim, depth, t_push=sim.state().t - 1.0, push_time=1e-3)
        s = run(sim, lambda t, c=command: c(t), 400)
        assert s.in_contact and not s.link_contact
        axis.append(along_normal(sim, s))
        normal.append(radial(sim, s))
    for points, tol in ((axis, 0.005), (normal, 0.02)):
        f, x = np.array(points).T
        assert f[-1] > 5.0 and np.all(np.diff(x) > 0.0)
        k = np.diff(f) / np.diff(x)
        assert np.all(np.abs(k / stiffness - 1.0) < tol), k


def test_sliding_friction_is_mu_times_the_normal_force():
    """Surface sliding at 0.025 m/s along its axis under ~6.7 N normal force."""
    mu = 0.28
    sim = make(environment={'friction': mu, 'motion': {
        'kind': 'velocity', 'velocity': {'velocity': -0.025, 'start_time': 0.9}}})
    command = paper_push(sim, depth=0.0825)
    run(sim, command, 1200)
    normal, friction, fz = [], [], []
    for _ in range(400):
        s = run(sim, command, 1)
        fn, _ = radial(sim, s)
        f = s.wrench_true[:3]
        r = s.fingertip - s.env_pose[:3]
        r[2] = 0.0
        n_c = r / np.linalg.norm(r)
        normal.append(fn)
        friction.append(np.linalg.norm(f - fn * n_c))
        fz.append(f[2])
    fn, ft = np.mean(normal), np.mean(friction)
    assert abs(fn - 6.7) < 0.4
    assert abs(ft / (mu * fn) - 1.0) < 0.05
    assert np.mean(fz) < 0.0  # the surface moves toward -z and drags the fingertip with it
    assert abs(abs(np.mean(fz)) - ft) < 0.02 * ft


def test_surface_step_and_velocity_motion():
    sim = make(environment={'motion': {'kind': 'step', 'step': {
        'time': 0.05, 'distance': 0.0005, 'duration': 0.005}}})
    p0 = sim.state().env_pose[:3].copy()
    run(sim, lambda t: np.zeros(4), 50)
    assert np.allclose(sim.state().env_pose[:3], p0, atol=1e-12)
    run(sim, lambda t: np.zeros(4), 100)  # the free cylinder settles on its spring
    assert np.allclose(sim.state().env_pose[:3] - p0, 0.0005 * sim.contact_normal, atol=1e-7)
    sim = make(environment={'motion': {'kind': 'velocity', 'velocity': {
        'velocity': 0.025, 'start_time': 0.1}}})
    p0 = sim.state().env_pose[:3].copy()
    run(sim, lambda t: np.zeros(4), 600)
    assert sim.state().env_pose[2] - p0[2] == pytest.approx(0.025 * 0.5, abs=1e-9)
    assert np.allclose(sim.state().env_pose[:2], p0[:2], atol=1e-9)


def test_wrench_torque_is_about_the_fingertip_site():
    sim = make(environment={'motion': {'kind': 'velocity', 'velocity': {'start_time': 0.6}}})
    s = run(sim, paper_push(sim, 0.06), 900)
    f, tq = s.wrench_true[:3], s.wrench_true[3:]
    assert s.in_contact and np.linalg.norm(tq) > 0.0
    # a single point contact on the pad sphere: T = r × F with |r| = pad radius
    assert abs(tq @ f) < 1e-9 * np.linalg.norm(f) ** 2
    assert np.linalg.norm(tq) <= sim.pad_radius * np.linalg.norm(f) * (1 + 1e-6)


def test_unrepresentable_surface_stiffness_is_a_config_error():
    with pytest.raises(ConfigError, match='environment.stiffness'):
        make(environment={'stiffness': 1e8})


# ---------------------------------------------------------------------------------- sensor
def test_sensor_noise_bias_and_filter():
    noise, bias = np.array([0.1, 0.2, 0.3]), np.array([0.5, -0.5, 0.0])
    sim = make(sensor={'noise_std': noise.tolist(), 'bias': bias.tolist(), 'seed': 7})
    err = []
    for _ in range(4000):
        sim.step()
        s = sim.state()
        err.append(s.wrench[:3] - s.wrench_true[:3])
        assert np.array_equal(s.wrench[3:], s.wrench_true[3:])
    err = np.array(err)
    assert np.allclose(err.mean(0), bias, atol=4 * noise.max() / math.sqrt(4000))
    assert np.allclose(err.std(0), noise, rtol=0.06)
    # first-order low-pass: white-noise variance shrinks by a / (2 - a)
    fc = 50.0
    sim = make(sensor={'noise_std': [1.0, 1.0, 1.0], 'lowpass_cutoff': fc, 'seed': 7})
    out = []
    for _ in range(6000):
        sim.step()
        out.append(sim.state().wrench[0])
    a = 1.0 - math.exp(-2 * math.pi * fc * 0.001)
    assert np.std(out[500:]) == pytest.approx(math.sqrt(a / (2 - a)), rel=0.1)


# ---------------------------------------------------------------------------------- determinism
def _trace(sim, steps=1500, seed=11):
    rng = np.random.default_rng(seed)
    command = paper_push(sim, 0.05)
    out = []
    for _ in range(steps):
        sim.set_spool_command(command(sim.state().t) + rng.normal(0.0, 2e-5, 4))
        sim.step()
        s = sim.state()
        out.append(np.concatenate([s.q, s.qd, s.tension, s.wrench, s.wrench_true, s.env_pose]))
    return np.array(out)


def test_bit_identical_runs():
    cfg = {'sensor': {'noise_std': [0.05, 0.05, 0.05], 'lowpass_cutoff': 100.0, 'seed': 3},
           'environment': {'motion': {'kind': 'step', 'step': {'time': 0.65}}}}
    a, b = make(**cfg), make(**cfg)
    ta, tb = _trace(a), _trace(b)
    assert np.array_equal(ta, tb)
    assert np.abs(ta[-1, 12:15]).max() > 1.0  # the run really was in contact
    a.reset()
    assert np.array_equal(_trace(a), ta)  # reset reproduces the run, noise included


# ---------------------------------------------------------------------------------- instability
def test_absurd_tendon_stiffness_raises_the_instability_error(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo appends its warnings to ./MUJOCO_LOG.TXT
    # (with the default 250 N drive limit the clamped tension cannot diverge)
    sim = make(tendons={'stiffness': 1e10, 'damping': 0.0, 'max_tension': 1e7})
    with pytest.raises(SimulationInstabilityError, match='mjWARN_BAD.*at step'):
        run(sim, paper_push(sim), 500)
    with pytest.raises(SimulationInstabilityError):  # and it stays so: no silent reset
        sim.step()


def test_absurd_surface_stiffness_raises_the_instability_error(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    sim = make(environment={'stiffness': 4e5, 'damping': 0.0})  # spring 3.2e6 N/m on 10 g
    with pytest.raises(SimulationInstabilityError):
        run(sim, paper_push(sim, 0.05), 1000)


# ---------------------------------------------------------------------------------- render
def test_render_writes_a_png(tmp_path):
    sim = FingerSimulator()
    run(sim, paper_push(sim, 0.05), 600)
    path = tmp_path / 'contact.png'
    try:
        sim.render(str(path), width=320, height=240)
    except Exception as exc:  # no OpenGL context on this machine
        pytest.skip(f'offscreen rendering unavailable: {exc}')
    assert path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


# ---------------------------------------------------------------------------------- model_file
def _user_scene(tmp_path, name='scene.xml', edit=lambda s: s, finger=FINGER_XML):
    """A copy of the packaged scene elsewhere, including ``finger`` (default: the packaged
    finger.xml) by absolute path, with ``edit`` applied to its text."""
    text = open(SCENE_XML, encoding='utf-8').read()
    assert '<include file="finger.xml"/>' in text
    path = tmp_path / name
    path.write_text(edit(text.replace('<include file="finger.xml"/>', f'<include file="{finger}"/>')))
    return str(path)


def test_model_file_default_and_the_packaged_scene_are_the_same_simulation(tmp_path):
    """model_file = '' is the packaged scene; a user copy of it (another surface colour) gives
    the same bits; the geometry of a user scene is used (a wider cylinder: another run)."""
    assert FingerSimulator().model_file == SCENE_XML
    ref = _trace(make())
    assert np.abs(ref[-1, 12:15]).max() > 1.0  # in contact
    recoloured = _user_scene(tmp_path, edit=lambda s: s.replace('rgba="0.9 0.55 0.2 1"', 'rgba="0.2 0.55 0.9 1"'))
    sim = FingerSimulator(SimConfig(model_file=recoloured))
    assert sim.model_file == recoloured
    assert np.array_equal(_trace(sim), ref)
    wide = _user_scene(tmp_path, 'wide.xml', edit=lambda s: s.replace('size="0.02 0.1"', 'size="0.025 0.1"'))
    sim = FingerSimulator(SimConfig(model_file=wide))
    assert sim.cylinder_radius == 0.025
    assert not np.array_equal(_trace(sim), ref)


def test_model_file_is_validated_when_the_config_is_built(tmp_path, monkeypatch):
    """Missing, not a file, unparseable, not the finger, not the environment, a coupling that
    drifted from finger_core, the finger not included: ConfigError on model_file naming the
    MJCF file, before any simulator exists."""
    monkeypatch.chdir(tmp_path)
    good = _user_scene(tmp_path)
    # relative to the working directory, stored absolute (the node may run elsewhere)
    assert SimConfig.from_dict({'model_file': 'scene.xml'}).model_file == good
    (tmp_path / 'broken.xml').write_text('<mujoco><worldbody><body></mujoco>\n')
    (tmp_path / 'empty.xml').write_text('<mujoco/>\n')
    (tmp_path / 'a_dir').mkdir()
    (tmp_path / 'copy.xml').write_text(open(SCENE_XML, encoding='utf-8').read())  # includes ./finger.xml
    _user_scene(tmp_path, 'no_surface.xml', edit=lambda s: s.replace('"env_surface"', '"surface"'))
    (tmp_path / 'finger_drifted.xml').write_text(
        open(FINGER_XML, encoding='utf-8').read().replace('-0.4362991257 ', '-0.4362991 '))
    _user_scene(tmp_path, 'drifted.xml', finger=tmp_path / 'finger_drifted.xml')
    cases = [('nope.xml', 'MJCF file not found'), ('a_dir', 'not a file'),
             ('broken.xml', 'model: XML parse error'),
             ('copy.xml', "model: XML Error: Error opening file 'finger.xml'"),
             ('empty.xml', 'model.j1_abduction: no joint of that name'),
             ('no_surface.xml', 'model.env_surface: no geom of that name'),
             ('drifted.xml', 'model.dip_coupling: polycoef must be the Eq. 17 fit')]
    for name, reason in cases:
        with pytest.raises(ConfigError) as info:
            SimConfig.from_dict({'model_file': name}, source='scenario.yaml')
        msg = str(info.value)
        assert msg.startswith('scenario.yaml: model_file: ') and str(tmp_path / name) in msg, msg
        assert reason in msg, msg
        assert '\n' not in msg
    with pytest.raises(ConfigError, match='model_file: must be a string'):
        SimConfig.from_dict({'model_file': 3})
