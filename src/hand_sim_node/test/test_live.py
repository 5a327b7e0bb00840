"""Run-time reconfiguration (issue 14, 'parameters that do what they say'): the keys of
LIVE_KEYS change the running physics or sensor, every other key is refused with its reason,
and a refused call changes nothing."""
import dataclasses

import numpy as np
import pytest

from finger_core.errors import ConfigError
from hand_sim_node.live import LIVE_KEYS, READ_ONLY_REASONS, changed_keys, read_only_reason
from hand_sim_node.sim_config import SimConfig
from hand_sim_node.simulator import FingerSimulator

from sim_helpers import along_normal, paper_push, run


def replace(cfg: SimConfig, key: str, value) -> SimConfig:
    """``cfg`` with the dotted ``key`` set to ``value``."""
    head, _, rest = key.partition('.')
    if not rest:
        return dataclasses.replace(cfg, **{head: value})
    return dataclasses.replace(cfg, **{head: replace(getattr(cfg, head), rest, value)})


def pressed(stiffness=10000.0, friction=0.28) -> tuple[FingerSimulator, object]:
    """A simulator whose fingertip presses ~6 N into the surface, and the command doing it."""
    sim = FingerSimulator(SimConfig.from_dict({'environment': {'stiffness': stiffness,
                                                               'friction': friction}}))
    run(sim, paper_push(sim), 500)
    command = paper_push(sim, 0.08, t_push=sim.state().t - 1.0, push_time=1e-3)
    run(sim, command, 300)
    assert sim.state().in_contact
    return sim, command


def test_a_live_stiffness_change_changes_the_contact_force():
    """Stiffening the surface mid-contact from 10 to 80 kN/m: the same push then settles at
    the force and penetration of a run configured at 80 kN/m from the start, not at the old.
    Without friction: with it the tangential load sticks and the end state depends on the
    path, so a live change and a fresh start settle ~1 N apart along n."""
    soft, command = pressed(10000.0, 0.0)
    live, _ = pressed(10000.0, 0.0)
    stiff, _ = pressed(80000.0, 0.0)
    before = live.state()
    f_before = before.wrench_true.copy()
    assert live.reconfigure(replace(live.config, 'environment.stiffness', 80000.0)) == \
        ['environment.stiffness']
    assert live.state() is before and np.array_equal(live.state().wrench_true, f_before)
    assert live.config.environment.stiffness == 80000.0
    assert live.spring_stiffness == stiff.spring_stiffness
    for sim in (soft, live, stiff):
        run(sim, command, 600)
    f_soft, x_soft = along_normal(soft, soft.state())
    f_live, x_live = along_normal(live, live.state())
    f_stiff, x_stiff = along_normal(stiff, stiff.state())
    assert f_soft > 5.0
    assert f_soft / x_soft == pytest.approx(10000.0, rel=0.02)
    assert abs(f_live - f_stiff) < 1e-3 * f_stiff          # the live change is the configured one
    assert abs(f_live - f_soft) > 0.05 * f_soft            # and it is not nothing
    assert x_live == pytest.approx(x_stiff, rel=1e-2) and x_live < 0.5 * x_soft
    assert f_live / x_live == pytest.approx(80000.0, rel=0.02)


def test_live_damping_friction_and_sensor():
    sim, command = pressed()
    new = replace(replace(sim.config, 'environment.damping', 50.0), 'environment.friction', 0.5)
    new = replace(new, 'sensor.bias', (1.0, -2.0, 0.5))
    assert sorted(sim.reconfigure(new)) == ['environment.damping', 'environment.friction', 'sensor.bias']
    ix = sim.index
    assert sim.model.dof_damping[ix.env_v[2]] == 50.0
    assert tuple(sim.model.pair_friction[ix.pair, :2]) == (0.5, 0.5)
    run(sim, command, 1)
    s = sim.state()
    assert np.allclose(s.wrench[:3] - s.wrench_true[:3], [1.0, -2.0, 0.5], atol=1e-12)
    # noise switched on live: seeded, so two simulators given the same change agree to the bit
    a, b = pressed()[0], pressed()[0]
    for sim in (a, b):
        sim.reconfigure(replace(replace(sim.config, 'sensor.noise_std', (0.2, 0.2, 0.2)),
                                'sensor.lowpass_cutoff', 100.0))
        run(sim, command, 200)
    assert np.array_equal(a.state().wrench, b.state().wrench)
    err = a.state().wrench[:3] - a.state().wrench_true[:3]
    assert np.abs(err).max() > 1e-4   # the noise really is on


@pytest.mark.parametrize('key, value', [
    ('tendons.stiffness', 1000.0), ('physics.control_dt', 0.002), ('physics.substeps', 8),
    ('environment.mass', 0.02), ('environment.placement.normal', (-3.0, 6.1, 0.0)),
    ('environment.motion.kind', 'step'), ('sensor.seed', 4), ('tendons.spool_rate_limit', 1.0)])
def test_read_only_keys_are_refused_with_their_reason_and_nothing_changes(key, value):
    sim, command = pressed()
    before = sim.config
    k_spring = sim.spring_stiffness
    # a live key changed in the same call is not applied either
    new = replace(replace(before, 'environment.stiffness', 80000.0), key, value)
    with pytest.raises(ConfigError, match=rf'^{key}: read-only while running: ') as exc:
        sim.reconfigure(new)
    assert exc.value.key == key and read_only_reason(key) in exc.value.reason
    assert sim.config is before and sim.spring_stiffness == k_spring
    run(sim, command, 1)   # still running


def test_an_unrepresentable_live_stiffness_is_refused_and_nothing_changes():
    sim, _ = pressed()
    before, k_spring = sim.config, sim.spring_stiffness
    jnt = sim.model.jnt_stiffness[sim.index.env_spring_jnt]
    with pytest.raises(ConfigError, match='environment.stiffness'):
        sim.reconfigure(replace(before, 'environment.stiffness', 1e8))
    assert sim.config is before and sim.spring_stiffness == k_spring
    assert sim.model.jnt_stiffness[sim.index.env_spring_jnt] == jnt


def test_an_unchanged_config_changes_nothing_to_the_bit():
    a, command = pressed()
    b, _ = pressed()
    assert b.reconfigure(SimConfig.from_dict({})) == []
    run(a, command, 300)
    run(b, command, 300)
    assert np.array_equal(a.state().wrench, b.state().wrench)
    assert np.array_equal(a.state().q, b.state().q)
    with pytest.raises(ConfigError, match='config: must be a SimConfig'):
        b.reconfigure({'environment': {'stiffness': 1.0}})


def test_live_keys_are_real_keys_and_every_section_has_a_reason():
    cfg = SimConfig()
    leaves = changed_keys(cfg, cfg)
    assert leaves == []
    for key in LIVE_KEYS:
        head, _, rest = key.rpartition('.')
        v = getattr(getattr(cfg, head), rest)
        other = tuple(x + 1.0 for x in v) if isinstance(v, tuple) else v * 2.0 + 1.0
        assert changed_keys(cfg, replace(cfg, key, other)) == [key]
    for section in ('model_file', 'physics', 'tendons'):
        assert section in READ_ONLY_REASONS
    assert read_only_reason('environment.motion.step.time') == READ_ONLY_REASONS['environment.motion']
