"""Bad configuration is refused before anything starts (issue 8): a malformed or mistyped
YAML file, a missing scenario or model file, out-of-range values (negative stiffness, zero
sample time, non-positive-definite impedance). The graph runner and the embedded runner exit
non-zero with a message naming the file and the key, and no node process is started."""
import subprocess
import sys

import pytest

from rosgraph import ros_env, unique_domain_id

CASES = [
    # (scenario text, key expected in the message)
    ('duration: 1.0\nhand_sim_node:\n  environment: {stiffness: -10000.0}\n', 'hand_sim_node.environment.stiffness'),
    ('duration: 1.0\nhand_sim_node:\n  physics: {control_dt: 0.0}\n', 'hand_sim_node.physics.control_dt'),
    ('duration: 1.0\nimpedance_controller:\n  adaptive: {Md: [200.0, -200.0, 200.0]}\n', 'impedance_controller.adaptive.Md'),
    ('duration: 1.0\nimpedance_controller:\n  adaptive: {Bd: [0.0, 3000.0, 3000.0]}\n', 'impedance_controller.adaptive.Bd'),
    ('duration: 1.0\nimpedance_controller:\n  desired_force: [1.0, "six", 0.0]\n', 'impedance_controller.desired_force'),
    ('duration: 1.0\nimpedance_controller:\n  controler: adaptive\n', 'impedance_controller.controler'),
    ('duration: 1.0\nik_solver:\n  tolerance: -1.0\n', 'ik_solver.tolerance'),
    ('duration: 1.0\ntendon_controller:\n  rate_limit: 0.0\n', 'tendon_controller.rate_limit'),
    ('duration: 0.0\n', 'duration'),
    ('lockstep_delay: 0\n', 'lockstep_delay'),
    ('duration: 1.0\nhand_sim_nod:\n  mode: lockstep\n', 'hand_sim_nod'),
    ('duration: [1.0\n', '<file>: malformed YAML'),
    ('duration: 1.0\nhand_sim_node:\n  model_file: 3\n', 'hand_sim_node.model_file'),
]

MODEL_CASES = [
    # (model file name, its text (None: no such file), what the message says about it)
    ('nope.xml', None, 'MJCF file not found'),
    ('broken.xml', '<mujoco><worldbody><body></mujoco>\n', 'XML parse error'),
    ('empty.xml', '<mujoco/>\n', 'model.j1_abduction: no joint of that name'),
]


def _run(module, path, extra=()):
    return subprocess.run([sys.executable, '-m', module, str(path), *extra], capture_output=True,
                          text=True, timeout=120, env=ros_env(unique_domain_id()))


@pytest.mark.parametrize('text, key', CASES)
def test_graph_runner_refuses_bad_scenario_before_starting(text, key, tmp_path):
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    out = _run('finger_bringup.graph', path, ['--run-dir', str(tmp_path / 'run')])
    msg = out.stdout + out.stderr
    assert out.returncode == 2, msg
    assert str(path) in msg and key in msg, msg
    assert 'all nodes up' not in msg and not (tmp_path / 'run').exists()


@pytest.mark.parametrize('text, key', CASES[:3])
def test_embedded_runner_refuses_bad_scenario(text, key, tmp_path):
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    out = _run('finger_bringup.embedded', path, ['--out', str(tmp_path / 'out')])
    assert out.returncode == 2 and str(path) in out.stderr and key in out.stderr, out.stderr


def test_missing_scenario_file(tmp_path):
    out = _run('finger_bringup.graph', tmp_path / 'nope.yaml')
    assert out.returncode == 2 and 'nope.yaml' in out.stderr and 'not found' in out.stderr, out.stderr


def _bad_model_scenario(tmp_path, name, text):
    model = tmp_path / name
    if text is not None:
        model.write_text(text)
    path = tmp_path / 'bad.yaml'
    path.write_text(f'duration: 1.0\nhand_sim_node:\n  model_file: {model}\n')
    return path, model


@pytest.mark.parametrize('name, text, reason', MODEL_CASES)
def test_graph_runner_refuses_a_bad_model_file_before_starting(name, text, reason, tmp_path):
    path, model = _bad_model_scenario(tmp_path, name, text)
    out = _run('finger_bringup.graph', path, ['--run-dir', str(tmp_path / 'run')])
    msg = out.stdout + out.stderr
    assert out.returncode == 2, msg
    assert str(path) in msg and 'hand_sim_node.model_file' in msg and str(model) in msg, msg
    assert reason in msg, msg
    assert 'all nodes up' not in msg and not (tmp_path / 'run').exists()


@pytest.mark.parametrize('name, text, reason', MODEL_CASES[:2])
def test_embedded_runner_refuses_a_bad_model_file(name, text, reason, tmp_path):
    path, model = _bad_model_scenario(tmp_path, name, text)
    out = _run('finger_bringup.embedded', path, ['--out', str(tmp_path / 'out')])
    assert out.returncode == 2, out.stderr
    assert str(path) in out.stderr and 'hand_sim_node.model_file' in out.stderr, out.stderr
    assert str(model) in out.stderr and reason in out.stderr, out.stderr


def test_a_good_model_file_passes_the_same_validation(tmp_path):
    """The cases above fail for their reason, not because any model_file is refused: a user
    scene (the packaged one, including the packaged finger by absolute path) is accepted and
    reaches the simulator's parameters as an absolute path."""
    from finger_bringup.scenario import load_scenario
    from hand_sim_node.simulator import FINGER_XML, SCENE_XML
    model = tmp_path / 'my_scene.xml'
    model.write_text(open(SCENE_XML, encoding='utf-8').read()
                     .replace('<include file="finger.xml"/>', f'<include file="{FINGER_XML}"/>'))
    path = tmp_path / 'good.yaml'
    path.write_text(f'duration: 1.0\nhand_sim_node:\n  model_file: {model}\n')
    scenario = load_scenario(str(path))
    assert scenario.sim_config.model_file == str(model)
    assert scenario.params['hand_sim_node']['model_file'] == str(model)
    assert load_scenario('contact_10k').params['hand_sim_node']['model_file'] == ''
