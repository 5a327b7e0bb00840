"""Faults in the real processes (issue 8): a diverging simulation is reported on
/diagnostics, the run ends with a clear error, and the bag is finalized and readable."""
import subprocess
import sys

import pytest

from rosgraph import ros_env, unique_domain_id

pytestmark = pytest.mark.integration

DIVERGING = '''name: diverging
duration: 0.5
hand_sim_node:
  tendons: {stiffness: 1.0e10, max_tension: 1.0e7}
'''


def test_divergence_reported_run_ends_bag_finalized(tmp_path):
    from finger_bringup.bag import read_bag_info
    from finger_bringup.bag_series import read_topics
    scenario = tmp_path / 'diverging.yaml'
    scenario.write_text(DIVERGING)
    bag = tmp_path / 'bag'
    out = subprocess.run([sys.executable, '-m', 'finger_bringup.graph', str(scenario), '--record', str(bag),
                          '--run-dir', str(tmp_path / 'run')], env=ros_env(unique_domain_id()),
                         capture_output=True, text=True, timeout=300)
    text = out.stdout + out.stderr
    assert out.returncode == 1, text
    assert 'node hand_sim_node exited with status 3' in text and 'diverged' in text, text
    # the bag was finalized (summary + metadata.yaml) and holds the error diagnostic
    info = read_bag_info(str(bag))
    assert info is not None
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(str(bag)) as reader:
        diags = [store.deserialize_cdr(raw, c.msgtype) for c, _, raw in
                 reader.messages(connections=[c for c in reader.connections if c.topic == '/diagnostics'])]
        states = sum(1 for _ in reader.messages(connections=[c for c in reader.connections
                                                             if c.topic == '/joint_states']))
    errors = [s for d in diags for s in d.status if s.level == 2]
    assert errors and 'diverged' in errors[0].message
    assert states >= 1
    assert read_topics(str(bag), ['/joint_states'])['/joint_states']
