"""Workspace acceptance (issue 2): packages are ament_python, executables sit where
`ros2 run` looks and bring up a node on the graph, the core imports without rclpy."""
import os
import subprocess
import sys
import textwrap

import pytest

from finger_bringup.testing import ros_env, unique_domain_id
from rosgraph import executable, ros_context, start_process, stop_process, wait_for

TOP = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PACKAGES = ['finger_bringup', 'finger_core', 'finger_ros', 'hand_sim_node', 'ik_solver',
            'impedance_controller', 'tendon_controller']
NODES = [('hand_sim_node', 'hand_sim_node', 'hand_sim_node'),
         ('impedance_controller', 'impedance_controller', 'impedance_controller'),
         ('ik_solver', 'ik_solver', 'ik_solver'),
         ('tendon_controller', 'tendon_controller', 'tendon_controller')]


def test_colcon_list_shows_every_package_as_ament_python():
    ws = os.path.join(TOP, 'ros_ws')
    env = dict(os.environ, AMENT_PREFIX_PATH=os.path.join(ws, 'venv'))
    out = subprocess.run([os.path.join(ws, 'venv', 'bin', 'colcon'), 'list'], cwd=ws, env=env,
                         capture_output=True, text=True, check=True).stdout
    rows = dict((line.split('\t')[0], line.split('\t')[2]) for line in out.strip().splitlines())
    assert sorted(rows) == PACKAGES
    assert set(rows.values()) == {'(ros.ament_python)'}


@pytest.mark.parametrize('package', PACKAGES)
def test_package_is_in_the_ament_index(package):
    from ament_index_python.packages import get_package_share_directory, get_resource
    get_resource('packages', package)
    assert os.path.isfile(os.path.join(get_package_share_directory(package), 'package.xml'))


@pytest.mark.parametrize('package, exe, node_name', NODES)
def test_executable_where_ros2_run_looks_brings_up_a_node(package, exe, node_name, tmp_path):
    path = executable(package, exe)
    assert os.access(path, os.X_OK), path
    domain = unique_domain_id()
    proc = start_process([path], ros_env(domain), log_path=tmp_path / 'node.log')
    try:
        import rclpy
        with ros_context(domain) as ctx:
            probe = rclpy.create_node('probe', context=ctx)
            try:
                wait_for(lambda: node_name in probe.get_node_names() or proc.poll() is not None,
                         timeout=30, message=f'{node_name} on the graph')
                assert proc.poll() is None, (tmp_path / 'node.log').read_text()
            finally:
                probe.destroy_node()
    finally:
        assert stop_process(proc) == 0, (tmp_path / 'node.log').read_text()


def test_core_imports_without_rclpy():
    code = textwrap.dedent('''
        import importlib, pkgutil, sys
        class Block:
            def find_spec(self, name, path=None, target=None):
                if name == 'rclpy' or name.startswith('rclpy.') or name.endswith('_msgs') or '_msgs.' in name:
                    raise ImportError('blocked for this test: ' + name)
        sys.meta_path.insert(0, Block())
        import finger_core
        mods = [m.name for m in pkgutil.walk_packages(finger_core.__path__, 'finger_core.')]
        for m in mods:
            importlib.import_module(m)
        assert 'rclpy' not in sys.modules
        print(len(mods))
    ''')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert int(out.stdout) >= 5


def test_make_test_collects_every_package_test_directory():
    """pytest.ini's testpaths lists every src/<pkg>/test (a package's tests that are not
    listed would never run in `make test` or CI)."""
    import configparser
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    ini = configparser.ConfigParser()
    ini.read(os.path.join(root, 'pytest.ini'))
    listed = set(ini['pytest']['testpaths'].split())
    dirs = {f'src/{p}/test' for p in os.listdir(os.path.join(root, 'src'))
            if os.path.isdir(os.path.join(root, 'src', p, 'test'))}
    assert dirs and dirs <= listed, f'not in pytest.ini testpaths: {sorted(dirs - listed)}'
    assert 'tests' in listed
