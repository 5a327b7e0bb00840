"""The node's step (ImpedanceStage): trajectory, Eq. 12, the law; input checks; outputs."""
import math

import numpy as np
import pytest
from finger_core.errors import InputError
from finger_core.kinematics import forward_kinematics, jacobian

from impedance_controller.registry import BUILTIN_LAWS
from impedance_controller.stage import ImpedanceNodeParams, ImpedanceStage

DT = 1e-3
THETA = np.array([0.02, -0.15, -1.1, -0.5])
THETA_DOT = np.array([0.01, -0.2, 0.3, 0.1])
FE = np.array([-1.0, 2.5, 0.1])


def _inputs(n, rng):
    return [(k, THETA + rng.normal(0, 1e-3, 4), THETA_DOT + rng.normal(0, 1e-2, 4),
             FE + rng.normal(0, 0.1, 3)) for k in range(n)]


@pytest.mark.parametrize('law', sorted(BUILTIN_LAWS))
def test_stage_is_the_trajectory_eq12_and_the_law(law):
    """The float path gives what the array API gives: Xd = FK(θd), Ẋd = J θ̇d, Xe = FK(θe),
    Ẋe = J θ̇e into ForceController.step (up to the order of J θ̇'s sum)."""
    params = ImpedanceNodeParams(controller=law)
    stage = ImpedanceStage(params, DT)
    ref = BUILTIN_LAWS[law](params.law_params())
    for k, q, qd, fe in _inputs(600, np.random.default_rng(1)):
        out = stage.step(k, q, qd, fe)
        th, thd = stage.trajectory.joints(k * DT)
        th, thd = np.array(th), np.array(thd)
        xr = ref.step(params.desired_force, fe, forward_kinematics(th), forward_kinematics(q),
                      jacobian(th) @ thd, jacobian(q) @ qd, DT)
        np.testing.assert_array_equal(out.theta_d, th)
        np.testing.assert_array_equal(out.xd, forward_kinematics(th))
        np.testing.assert_array_equal(out.xe, forward_kinematics(q))
        np.testing.assert_allclose(out.xr, xr, rtol=0, atol=1e-15)   # J θ̇ summation order
    for a in (out.xr, out.xd, out.xe):
        assert isinstance(a, np.ndarray) and a.shape == (3,)
    assert out.theta_d.shape == (4,)
    assert all(isinstance(v, np.ndarray) and v.ndim == 1 for v in out.state.values())
    np.testing.assert_allclose(out.state['offset'], out.xr - out.xd, rtol=0, atol=1e-16)


BAD_4 = [np.array([0.0, math.nan, 0.0, 0.0]), [0.0, 0.0, math.inf, 0.0], np.zeros(3),
         np.zeros((4, 1)), None, 'abcd']
BAD_3 = [np.array([math.nan, 0.0, 0.0]), [0.0, -math.inf, 0.0], np.zeros(4), None, 'abc']


@pytest.mark.parametrize('arg, bads', [(1, BAD_4), (2, BAD_4), (3, BAD_3)])
def test_bad_input_raises_and_leaves_the_state_unchanged(arg, bads):
    a, b = ImpedanceStage(ImpedanceNodeParams(), DT), ImpedanceStage(ImpedanceNodeParams(), DT)
    seq = _inputs(520, np.random.default_rng(2))
    for s in seq[:500]:                  # in contact, the law adapting
        a.step(*s)
        b.step(*s)
    for bad in bads:
        args = list(seq[500])
        args[arg] = bad
        with pytest.raises(InputError):
            a.step(*args)
    for s in seq[500:]:
        oa, ob = a.step(*s), b.step(*s)
        np.testing.assert_array_equal(oa.xr, ob.xr)
        for key in oa.state:
            np.testing.assert_array_equal(oa.state[key], ob.state[key])


def test_two_runs_are_bit_identical_and_reset_restarts():
    seq = _inputs(800, np.random.default_rng(3))
    a, b = ImpedanceStage(ImpedanceNodeParams(), DT), ImpedanceStage(ImpedanceNodeParams(), DT)
    ra = [a.step(*s).xr for s in seq]
    rb = [b.step(*s).xr for s in seq]
    a.reset()
    rc = [a.step(*s).xr for s in seq]
    np.testing.assert_array_equal(ra, rb)
    np.testing.assert_array_equal(ra, rc)


def test_desired_force_is_checked_and_kept_on_error():
    stage = ImpedanceStage(ImpedanceNodeParams(), DT)
    stage.set_desired_force([1.0, 2.0, 3.0])
    for bad in ([math.nan, 0.0, 0.0], [1.0, 2.0], 'xyz', None):
        with pytest.raises(InputError):
            stage.set_desired_force(bad)
    np.testing.assert_array_equal(stage.fd, [1.0, 2.0, 3.0])
    out = stage.step(0, THETA, np.zeros(4), np.zeros(3))
    np.testing.assert_array_equal(out.state['e'], [-1.0, -2.0, -3.0])   # e = -(Fd - Fe)


@pytest.mark.parametrize('law', sorted(BUILTIN_LAWS))
def test_hold_freezes_the_law_and_keeps_the_offset(law):
    """hold=True (the simulator holds the spools): no state moves whatever Fe does, Xr keeps
    its offset from Xd, and afterwards the law continues as if the held steps never came."""
    params = ImpedanceNodeParams(controller=law)
    a, b = ImpedanceStage(params, DT), ImpedanceStage(params, DT)
    inputs = _inputs(900, np.random.default_rng(3))
    for k, q, qd, fe in inputs[:700]:
        a.step(k, q, qd, fe)
        b.step(k, q, qd, fe)
    before = {key: v.copy() for key, v in a.law.state().items()}
    last = a.step(700, *inputs[700][1:])
    b.step(700, *inputs[700][1:])
    offset = last.xr - last.xd
    for k in range(701, 800):          # the loop is open: Fe drops to zero, the pose sags
        out = a.step(k, THETA + 0.01, THETA_DOT * 0, np.zeros(3), hold=True)
        np.testing.assert_array_equal(out.xr - out.xd, offset)
    after = a.law.state()
    changed = [key for key in before if not np.array_equal(after[key], b.law.state()[key])]
    assert changed == [], f'states moved during the hold: {changed}'
    for k, q, qd, fe in inputs[701:]:
        np.testing.assert_array_equal(a.step(k, q, qd, fe).xr, b.step(k, q, qd, fe).xr)
    # the same steps without the hold do move the law (the check above can fail)
    c = ImpedanceStage(params, DT)
    for k, q, qd, fe in inputs[:701]:
        c.step(k, q, qd, fe)
    c.step(701, THETA + 0.01, THETA_DOT * 0, np.zeros(3))
    assert any(not np.array_equal(c.law.state()[key], b.law.state()[key]) for key in before
               if key not in ('contact', 'active'))


def test_restarted_after_the_motion_the_gate_opens_without_contact():
    """A controller (re)started after the trajectory's end adapts as one that saw the
    motion come to rest: the approach is over, an unmet force demand seeks the surface."""
    params = ImpedanceNodeParams(controller='adaptive')
    t_end = params.trajectory.t_start + params.trajectory.duration
    late = ImpedanceStage(params, DT)
    k0 = int(round(t_end / DT)) + 100
    theta, theta_dot = late.trajectory.joints(k0 * DT)
    out = late.step(k0, theta, theta_dot, np.zeros(3))
    assert out.state['active'][0] == 1.0 and out.state['contact'][0] == 0.0
    # during the motion a fresh controller out of contact does not adapt
    early = ImpedanceStage(params, DT)
    k1 = int(round((params.trajectory.t_start + 0.5 * params.trajectory.duration) / DT))
    theta, theta_dot = early.trajectory.joints(k1 * DT)
    assert early.step(k1, theta, theta_dot, np.zeros(3)).state['active'][0] == 0.0


def test_the_period_is_a_parameter():
    from finger_core.config import dataclass_from_dict
    from finger_core.errors import ConfigError
    p = dataclass_from_dict(ImpedanceNodeParams, {'control_dt': 0.002})
    stage = ImpedanceStage(p)
    assert stage.control_dt == 0.002
    th, _ = stage.trajectory.joints(0.2)
    np.testing.assert_array_equal(stage.step(100, THETA, THETA_DOT, FE).theta_d, th)   # t = 100 * 2 ms
    assert ImpedanceStage(p, DT).control_dt == DT          # an explicit period wins
    for bad in (0.0, -0.001, 1.0):
        with pytest.raises(ConfigError) as info:
            dataclass_from_dict(ImpedanceNodeParams, {'control_dt': bad}, 'impedance_controller', 's.yaml')
        assert info.value.key == 'impedance_controller.control_dt'


def test_a_desired_force_beyond_the_bound_is_refused_and_the_last_good_kept():
    from finger_core.errors import ConfigError
    stage = ImpedanceStage(ImpedanceNodeParams(max_desired_force=10.0), DT)
    stage.set_desired_force([0.0, 9.0, -4.0], '/desired_wrench')          # |Fd| = 9.85 N
    for bad in ([0.0, 9.0, -4.5], [1e6, 0.0, 0.0], [math.nan, 0.0, 0.0]):
        with pytest.raises(InputError) as info:
            stage.set_desired_force(bad, '/desired_wrench')
        assert str(info.value).startswith('/desired_wrench: ')
        np.testing.assert_array_equal(stage.fd, [0.0, 9.0, -4.0])
    with pytest.raises(InputError, match='exceeds max_desired_force = 10.0 N'):
        stage.set_desired_force([0.0, 0.0, 10.5], '/desired_wrench')
    with pytest.raises(ConfigError) as info:
        ImpedanceNodeParams(desired_force=(0.0, 25.0, 0.0))                # default bound 20 N
    assert info.value.key == 'desired_force' and '20.0 N' in info.value.reason
