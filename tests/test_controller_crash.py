"""SIGKILL of a controller node in a running realtime graph (issue 8): the simulator's
command watchdog reaches the safe hold within its timeout and says so on /diagnostics, the
graph runner restarts the node, the loop closes again and the force returns to within 0.5 N
of the desired force; the bag of the run is readable and complete up to the fault.

The graph runs in realtime mode at a real-time factor of 0.2 (``--real-time-factor``: one
1 ms step every 5 ms of wall time; sim time, stamps and the watchdog's 20 ms of sim time are
unchanged). On this 2-core machine the four Python node processes and the recorder at 1 kHz
wall-clock use ~1.5 cores and miss ~1.3 % of the periods when quiet (BENCHMARKS.md), far more
while other tests or CI jobs load the machine, and a burst of misses longer than 20 ms trips
the watchdog on load alone; at 0.2 the graph missed no period in 10 s of sim time on a quiet
machine, and ~0.03 % with another process spinning a core. What is tested here is the
behaviour (hold within the timeout, diagnostic, restart, tracking again), not the speed: the
1 kHz wall-clock figures are measured by ``python -m finger_bringup.bench`` (BENCHMARKS.md).

What makes the recovery work (docs/deviations.md, "Faults"): the hold keeps the pose of the
moment the watchdog tripped (tendons at pretension in that pose, so the finger does not drift
while a node restarts), and the impedance controller freezes its law while the simulator
reports the hold on the latched ``/hand_sim_node/command_hold`` (no wind-up on a force error it
cannot act on); a restarted impedance controller knows from the trajectory's end time that
the approach is over."""
import math
import os
import re
import signal
import subprocess
import sys
import threading

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped

from hand_sim_node.watchdog import WatchdogParams
from finger_bringup.testing import ros_env, unique_domain_id
from rosgraph import Probe, bag_messages

pytestmark = pytest.mark.integration

FD = (-3.0, 6.0, 0.0)
#: sim seconds per wall second of the realtime graph (see the module docstring)
REAL_TIME_FACTOR = 0.2
#: hand_sim_node's default watchdog.timeout (s of sim time)
WATCHDOG_TIMEOUT = WatchdogParams().timeout


def err(msg):
    f = msg.wrench.force
    return math.sqrt((f.x - FD[0]) ** 2 + (f.y - FD[1]) ** 2 + (f.z - FD[2]) ** 2)


def sim_time(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


@pytest.mark.parametrize('victim', ['impedance_controller', 'ik_solver', 'tendon_controller'])
def test_killed_controller_is_held_safe_restarted_and_tracks_again(victim, tmp_path):
    domain = unique_domain_id()
    bag = tmp_path / 'bag'
    with Probe(domain, 'crash_probe') as probe:
        track = {'since': None, 'last': None}

        def on_wrench(msg):
            # incremental: sim time since which every message was within 0.5 N of Fd with
            # no gap (a dropped message or a bad one restarts the window); O(1) per message,
            # so the probe keeps up with the topic however long the run
            t = sim_time(msg)
            gap = track['last'] is not None and t - track['last'] > 0.0025
            if err(msg) >= 0.5:
                track['since'] = None
            elif track['since'] is None or gap:
                track['since'] = t
            track['last'] = t

        probe.subscribe(WrenchStamped, '/fingertip_wrench', callback=on_wrench)
        probe.subscribe(DiagnosticArray, '/diagnostics')
        proc = subprocess.Popen([sys.executable, '-m', 'finger_bringup.graph', 'contact_10k', '--mode', 'realtime',
                                 '--real-time-factor', str(REAL_TIME_FACTOR), '--duration', '3600',
                                 '--max-restarts', '2', '--record', str(bag),
                                 '--run-dir', str(tmp_path / 'run')],
                                env=ros_env(domain), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        lines: list[str] = []
        reader = threading.Thread(target=lambda: lines.extend(iter(proc.stdout.readline, '')), daemon=True)
        reader.start()
        wrench = probe.messages['/fingertip_wrench']

        def tracking_for(seconds, after=-1.0):
            """The newest `seconds` of sim time, all later than `after`, within 0.5 N of Fd."""
            since, last = track['since'], track['last']
            return since is not None and since > after and last - since >= seconds

        def watchdog(level, after=-1.0):
            """Sim times of the watchdog diagnostics of `level` later than `after`."""
            return [float(dict((v.key, v.value) for v in s.values)['sim_time'])
                    for d in probe.messages['/diagnostics'] for s in d.status
                    if 'watchdog' in s.name and s.level == level
                    and float(dict((v.key, v.value) for v in s.values)['sim_time']) > after]

        try:
            probe.wait_for(lambda: tracking_for(0.2) or proc.poll() is not None, 240, 'force tracking before the kill')
            assert proc.poll() is None, ''.join(lines)
            up = next(line for line in lines if 'all nodes up' in line)
            pid = int(re.search(rf'{victim} \(pid (\d+)\)', up).group(1))
            t_kill = sim_time(wrench[-1])
            os.kill(pid, signal.SIGKILL)
            # the kill's trip: the first after the kill (the probe's newest message may lag the
            # simulator, never lead it; under load the watchdog may also have tripped earlier)
            probe.wait_for(lambda: watchdog(DiagnosticStatus.WARN, t_kill - 0.05), 60, 'the watchdog diagnostic')
            t_trip = watchdog(DiagnosticStatus.WARN, t_kill - 0.05)[0]
            probe.wait_for(lambda: any(f'{victim} restarted' in line for line in lines), 60, 'the restart')
            # the restarted node closed the loop: the simulator applies commands again
            probe.wait_for(lambda: watchdog(DiagnosticStatus.OK, t_trip), 120, 'the watchdog to resume')
            t_resume = watchdog(DiagnosticStatus.OK, t_trip)[0]
            # tracking again: 0.5 s of sim time, all after the loop closed again, within 0.5 N;
            # given up 5 s of sim time after the resume (25 s of wall time at factor 0.2). The
            # probe only says when to stop; the verdict is read from the run's own bag below
            probe.wait_for(lambda: tracking_for(0.5, t_resume) or sim_time(wrench[-1]) > t_resume + 5.0,
                           120, 'tracking again')
        finally:
            proc.send_signal(signal.SIGINT)
            proc.wait(60)
    # the bag keeps every message (a probe beside the graph may lose some under load)
    got = bag_messages(bag, ['/fingertip_wrench', '/tendon_commands', '/diagnostics'])
    trips = [float(dict((v.key, v.value) for v in s.values)['sim_time'])
             for d in got['/diagnostics'] for s in d.status
             if 'watchdog' in s.name and s.level == DiagnosticStatus.WARN[0]]   # rosbags: an int
    t_trip = min(t for t in trips if t > t_kill - 0.05)
    since = last = None
    tracked = False
    for m in got['/fingertip_wrench']:
        t = sim_time(m)
        if t <= t_resume:
            continue
        if err(m) >= 0.5 or (last is not None and t - last > 0.0015):
            since = None if err(m) >= 0.5 else t
        elif since is None:
            since = t
        last = t
        tracked = tracked or (since is not None and t - since >= 0.5)
    assert tracked, (f'no 0.5 s of tracking within 0.5 N after the loop closed again at t = {t_resume:.3f} s; '
                     f'force error at the end {err(got["/fingertip_wrench"][-1]):.2f} N')
    # the hold began when the timeout (20 ms of sim time) had passed since the last command
    # (its stamp is the state it was computed from; the watchdog counts from the period that
    # received it: ± a step, plus the loop's latency of a few steps)
    last_cmd = max(sim_time(m) for m in got['/tendon_commands'] if sim_time(m) < t_trip)
    assert WATCHDOG_TIMEOUT - 0.0015 < t_trip - last_cmd < WATCHDOG_TIMEOUT + 0.02, (t_trip, last_cmd)
    kill_ns = int(t_kill * 1e9)
    # complete up to the fault: every step before the kill is in the bag
    steps_before = sorted(ns for ns in (int(m.header.stamp.sec) * 1_000_000_000 + m.header.stamp.nanosec
                                        for m in got['/fingertip_wrench']) if ns <= kill_ns)
    assert steps_before == list(range(0, steps_before[-1] + 1, 1_000_000))
