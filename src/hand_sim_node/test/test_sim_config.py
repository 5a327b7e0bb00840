"""SimConfig: defaults, validation, from_dict/from_yaml errors that name the key."""
import dataclasses

import numpy as np
import pytest

from finger_core.config import dataclass_from_dict
from finger_core.errors import ConfigError
from hand_sim_node.sim_config import (PAPER_CONTACT_TIME, MotionConfig, PhysicsConfig,
                                      PlacementConfig, SimConfig, StepMotion, TendonConfig,
                                      VelocityMotion, tip_on_min_jerk)


def test_defaults_are_the_paper_case():
    c = SimConfig()
    assert c.physics.control_dt == 0.001
    assert c.physics.timestep == pytest.approx(0.00025)
    assert c.environment.stiffness == 10000.0
    assert c.environment.friction == 0.28
    assert c.environment.motion.kind == 'static'
    assert c.sensor.lowpass_cutoff == 0.0 and c.sensor.noise_std == (0.0, 0.0, 0.0)
    # the default placement is the Section 4.2 trajectory at 0.48 s
    assert np.allclose(c.environment.placement.tip_at_contact, tip_on_min_jerk(PAPER_CONTACT_TIME),
                       rtol=0.0, atol=1e-15)
    n = c.environment.placement.unit_normal
    assert np.allclose(n, np.array([-3.0, 6.0, 0.0]) / np.sqrt(45.0))


def test_every_leaf_is_a_ros_parameter_type():
    def leaves(obj, prefix=''):
        for f in dataclasses.fields(obj):
            v = getattr(obj, f.name)
            if dataclasses.is_dataclass(v):
                yield from leaves(v, f'{prefix}{f.name}.')
            else:
                yield f'{prefix}{f.name}', v
    for name, v in leaves(SimConfig()):
        assert isinstance(v, (bool, int, float, str, tuple)), name
        if isinstance(v, tuple):
            assert all(isinstance(x, float) for x in v), name


def test_from_dict_overrides_and_coerces():
    c = SimConfig.from_dict({'environment': {'stiffness': 80000, 'motion': {'kind': 'step'}},
                             'sensor': {'noise_std': [0.1, 0.1, 0], 'seed': 3}})
    assert c.environment.stiffness == 80000.0 and isinstance(c.environment.stiffness, float)
    assert c.environment.motion.kind == 'step'
    assert c.sensor.noise_std == (0.1, 0.1, 0.0)
    assert c.tendons == SimConfig().tendons


@pytest.mark.parametrize('data, key', [
    ({'environment': {'stifness': 1.0}}, 'environment.stifness'),
    ({'physic': {}}, 'physic'),
    ({'environment': {'stiffness': 'stiff'}}, 'environment.stiffness'),
    ({'environment': {'stiffness': -1.0}}, 'environment.stiffness'),
    ({'environment': {'friction': float('nan')}}, 'environment.friction'),
    ({'physics': {'substeps': 2.5}}, 'physics.substeps'),
    ({'physics': {'substeps': 0}}, 'physics.substeps'),
    ({'physics': {'integrator': 'verlet'}}, 'physics.integrator'),
    ({'physics': {'gravity': [0, 0]}}, 'physics.gravity'),
    ({'tendons': {'max_tension': 10.0}}, 'tendons.max_tension'),
    ({'tendons': {'screw_pitch': 0.0}}, 'tendons.screw_pitch'),
    ({'tendons': {'damping': -1.0}}, 'tendons.damping'),
    ({'environment': {'placement': {'normal': [0, 0, 1]}}}, 'environment.placement.normal'),
    ({'environment': {'placement': {'normal': [0, 0, 0]}}}, 'environment.placement.normal'),
    ({'environment': {'placement': {'tip_at_contact': [0, 'a', 0]}}},
     'environment.placement.tip_at_contact'),
    ({'environment': {'motion': {'kind': 'wobble'}}}, 'environment.motion.kind'),
    ({'environment': {'motion': {'step': {'duration': 0.0}}}}, 'environment.motion.step.duration'),
    ({'environment': {'motion': {'step': {'distance': 0.5}}}}, 'environment.motion.step.distance'),
    ({'environment': {'motion': {'velocity': {'start_time': -1.0}}}},
     'environment.motion.velocity.start_time'),
    ({'sensor': {'noise_std': [0.1, -0.1, 0.0]}}, 'sensor.noise_std'),
    ({'sensor': {'seed': -1}}, 'sensor.seed'),
    ({'sensor': {'lowpass_cutoff': -5.0}}, 'sensor.lowpass_cutoff'),
])
def test_errors_name_the_key(data, key):
    with pytest.raises(ConfigError) as exc:
        SimConfig.from_dict(data, source='scenario.yaml')
    assert exc.value.key == key
    assert str(exc.value).startswith(f'scenario.yaml: {key}: ')


def test_errors_under_a_prefix_keep_the_full_key():
    # the scenario loader builds SimConfig under the node's section
    with pytest.raises(ConfigError) as exc:
        dataclass_from_dict(SimConfig, {'environment': {'motion': {'step': {'duration': -1.0}}}},
                            prefix='hand_sim_node', source='s.yaml')
    assert exc.value.key == 'hand_sim_node.environment.motion.step.duration'


def test_direct_construction_validates_and_normalizes():
    with pytest.raises(ConfigError, match='physics.control_dt'):
        PhysicsConfig(control_dt=0.0)
    with pytest.raises(ConfigError, match='environment.motion.step.time'):
        StepMotion(time=-1.0)
    with pytest.raises(ConfigError, match='environment.motion.velocity.velocity'):
        VelocityMotion(velocity=2.0)
    p = PlacementConfig(tip_at_contact=np.array([0.05, 0.07, 0.0]), normal=[-1, 2, 0])
    assert p.tip_at_contact == (0.05, 0.07, 0.0) and p.normal == (-1.0, 2.0, 0.0)
    assert isinstance(TendonConfig(stiffness=100000).stiffness, float)
    with pytest.raises(ConfigError, match='physics.control_dt'):
        PhysicsConfig(control_dt=1)  # longer than 0.1 s


def test_motion_offsets():
    step = MotionConfig(kind='step', step=StepMotion(time=0.65, distance=0.0005, duration=0.005))
    assert step.offsets(0.6) == (0.0, 0.0)
    assert step.offsets(0.6525)[0] == pytest.approx(0.00025)
    assert step.offsets(0.7) == (0.0005, 0.0)
    vel = MotionConfig(kind='velocity', velocity=VelocityMotion(velocity=-0.025, start_time=0.5))
    assert vel.offsets(0.4) == (0.0, 0.0)
    assert vel.offsets(1.5) == (0.0, pytest.approx(-0.025))
    assert MotionConfig().offsets(3.0) == (0.0, 0.0)


def test_from_yaml(tmp_path):
    p = tmp_path / 'sim.yaml'
    p.write_text('hand_sim_node:\n  environment:\n    stiffness: 80000.0\n    frictoin: 0.3\n')
    with pytest.raises(ConfigError) as exc:
        SimConfig.from_yaml(p, section='hand_sim_node')
    assert exc.value.key == 'environment.frictoin' and exc.value.source == str(p)
    p.write_text('environment:\n  stiffness: 80000.0\n')
    assert SimConfig.from_yaml(p).environment.stiffness == 80000.0


def test_the_config_compiles_a_model_file_through_the_model_module_without_a_cycle():
    """sim_config checks model_file with model.verify_model_file; no simulator-side module
    imports sim_config's importer back (the old sim_config <-> simulator cycle)."""
    import ast
    import os

    import hand_sim_node

    pkg = os.path.dirname(hand_sim_node.__file__)

    def imports(name):
        tree = ast.parse(open(os.path.join(pkg, f'{name}.py'), encoding='utf-8').read())
        return {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.level == 1}

    assert 'model' in imports('sim_config') and 'simulator' not in imports('sim_config')
    assert imports('model') == set()      # model.py depends on finger_core only
    for name in ('drive', 'environment', 'live', 'sensor', 'state', 'tendon_model'):
        assert 'simulator' not in imports(name), name
