"""Faults in the real processes (issue 8): a diverging simulation is reported on
/diagnostics, the run ends with a clear error, and the bag is finalized and readable."""
import subprocess
import sys

import pytest

from finger_bringup.testing import ros_env, unique_domain_id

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


@pytest.mark.integration
def test_killed_recorder_is_restarted_and_the_run_goes_on(tmp_path):
    """issue 14, item 3: the recorder is an observer. SIGKILL of it mid-run costs no
    experiment: the runner restarts it into the same bag (``resume:=true``), keeps the log of
    every start (recorder.log, recorder.1.log, ...), and the run ends normally."""
    import os
    import re
    import signal
    import threading
    from rosgraph import wait_for
    run, bag = tmp_path / 'run', tmp_path / 'bag'
    proc = subprocess.Popen([sys.executable, '-m', 'finger_bringup.graph', 'contact_10k', '--duration', '5.0',
                             '--record', str(bag), '--run-dir', str(run)], env=ros_env(unique_domain_id()),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(iter(proc.stdout.readline, '')), daemon=True)
    reader.start()
    try:
        wait_for(lambda: any('all nodes up' in line for line in lines) or proc.poll() is not None, 180,
                 message='all nodes up')
        up = next(line for line in lines if 'all nodes up' in line)
        # the simulator is stepping (the recorder has messages to lose) before the kill
        wait_for(lambda: 'starting lockstep' in (run / 'hand_sim_node.log').read_text() or proc.poll() is not None,
                 60, message='the loop to start')
        os.kill(int(re.search(r'recorder \(pid (\d+)\)', up).group(1)), signal.SIGKILL)
        proc.wait(600)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    reader.join(10)
    text = ''.join(lines)
    assert proc.returncode == 0, text
    assert 'node recorder killed by signal 9' in text and 'restarting the recorder' in text, text
    assert 'scenario finished' in text, text
    # one log per start, the first one kept
    assert (run / 'recorder.log').exists() and (run / 'recorder.1.log').exists(), sorted(os.listdir(run))
    assert (run / 'recorder.log').read_text() != ''
    assert '[graph] note: recorder restarted' in text, text


def test_recorder_on_a_full_disk_is_not_restarted_and_the_run_goes_on(tmp_path):
    """The recorder's documented disk-full status (RECORDER_DISK_FULL_STATUS): no restart
    (it would fill the same disk), the run goes on, and the runner says so at the end."""
    from finger_bringup.graph import GraphRunner, Proc
    from finger_bringup.graph_spec import RECORDER, RECORDER_DISK_FULL_STATUS
    from finger_bringup.scenario import load_scenario

    class Runner(GraphRunner):
        spawned: list = []

        def _spawn(self, spec, argv):
            self.spawned.append(argv)
            return super()._spawn(spec, ['sh', '-c', 'exit 0'])

    logs: list[str] = []
    runner = Runner(load_scenario('contact_10k'), str(tmp_path), record=str(tmp_path / 'bag'), log=logs.append)
    for status, restarted in ((1, True), (RECORDER_DISK_FULL_STATUS, False)):
        dead = subprocess.Popen(['sh', '-c', f'echo "[ERROR] [recorder]: status {status}"; exit {status}'],
                                stdout=open(tmp_path / f'r{status}.log', 'w'))
        dead.wait()
        proc = Proc(RECORDER, dead, str(tmp_path / f'r{status}.log'), ['recorder'])
        runner.procs = [proc]
        runner.spawned.clear()
        runner._recorder_died(proc)
        assert bool(runner.spawned) == restarted, status
        if restarted:
            assert runner.spawned[0][-2:] == ['-p', 'resume:=true']
            assert runner.procs[0].log_path.endswith('recorder.log')
        else:
            assert runner.procs == []
    assert 'disk full' in runner.recorder_notes[-1] and str(tmp_path / 'bag') in runner.recorder_notes[-1]
    assert f'status {RECORDER_DISK_FULL_STATUS}' in runner.recorder_notes[-1]
    # the runner's constant is the recorder's own (where the recorder defines one)
    from finger_bringup import recorder
    assert getattr(recorder, 'EXIT_DISK_FULL', RECORDER_DISK_FULL_STATUS) == RECORDER_DISK_FULL_STATUS
