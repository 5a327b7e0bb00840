import dataclasses

import pytest

from finger_core.errors import ConfigError
from hand_sim_node.live_params import READ_ONLY, apply_sim_change, changed_keys, check_node_change
from hand_sim_node.node_params import SimNodeParams
from hand_sim_node.sim_config import SimConfig
from hand_sim_node.watchdog import WatchdogParams


@pytest.mark.parametrize('key, value', [('mode', 'realtime'), ('real_time_factor', 0.5),
                                        ('lockstep_delay', 2)])
def test_read_only_node_parameters_are_refused_with_the_reason(key, value):
    old = SimNodeParams()
    new = dataclasses.replace(old, **{key: value})
    with pytest.raises(ConfigError) as e:
        check_node_change(old, new)
    assert e.value.key == key and 'read-only' in e.value.reason
    assert key in READ_ONLY


def test_live_node_parameters_pass():
    old = SimNodeParams()
    new = dataclasses.replace(old, stall_timeout=5.0, watchdog=WatchdogParams(timeout=0.05))
    assert check_node_change(old, new) == ['stall_timeout', 'watchdog.timeout']


class FakeSim:
    """Stands in for FingerSimulator.reconfigure(new) (issue 14: read-only keys raise)."""

    def __init__(self, read_only):
        self.read_only = read_only
        self.applied = []

    def reconfigure(self, new):
        for key in changed_keys(SimConfig(), new):
            if key in self.read_only:
                raise ConfigError(key, 'read-only while running')
        self.applied.append(new)


def _changed(**env):
    old = SimConfig()
    return old, dataclasses.replace(old, environment=dataclasses.replace(old.environment, **env))


def test_physics_changes_go_to_reconfigure():
    old, new = _changed(stiffness=80_000.0)
    sim = FakeSim(read_only={'physics.control_dt'})
    assert apply_sim_change(sim, old, new) == ['environment.stiffness']
    assert sim.applied == [new]
    assert apply_sim_change(sim, new, new) == [] and len(sim.applied) == 1


def test_reconfigure_refusal_and_missing_reconfigure_refuse():
    old = SimConfig()
    new = dataclasses.replace(old, physics=dataclasses.replace(old.physics, control_dt=0.002))
    with pytest.raises(ConfigError) as e:
        apply_sim_change(FakeSim(read_only={'physics.control_dt'}), old, new)
    assert e.value.key == 'physics.control_dt'
    old, new = _changed(stiffness=80_000.0)
    with pytest.raises(ConfigError) as e:
        apply_sim_change(object(), old, new)
    assert e.value.key == 'environment.stiffness' and 'restart' in e.value.reason
