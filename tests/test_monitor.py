"""The force monitor shows the live force, the error against the desired force and the
message rate of /fingertip_wrench."""
import subprocess
import sys
import time

import pytest
from geometry_msgs.msg import WrenchStamped

from finger_bringup.testing import ros_env, unique_domain_id
from rosgraph import Probe, wait_for

pytestmark = pytest.mark.integration


def test_monitor_shows_force_error_and_rate(tmp_path):
    domain = unique_domain_id()
    log = open(tmp_path / 'monitor.log', 'w')
    proc = subprocess.Popen([sys.executable, '-m', 'finger_bringup.monitor', '--rate', '4', '--plain'],
                            env=ros_env(domain), stdout=log, stderr=subprocess.STDOUT)
    try:
        with Probe(domain, 'publisher') as probe:
            from finger_ros.qos import LATCHED_QOS
            pub = probe.publisher(WrenchStamped, '/fingertip_wrench')
            desired = probe.publisher(WrenchStamped, '/desired_wrench', LATCHED_QOS)
            wait_for(lambda: pub.get_subscription_count() >= 1 or proc.poll() is not None, 60,
                     message='monitor subscribed')
            fd = WrenchStamped()
            fd.wrench.force.x, fd.wrench.force.y = -3.0, 6.0
            desired.publish(fd)
            msg = WrenchStamped()
            msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = -2.5, 5.0, 0.0
            k = 0
            t0 = time.monotonic()

            def enough():
                nonlocal k
                # publish at ~200 Hz of wall time, stamped like sim steps
                while k < (time.monotonic() - t0) * 200:
                    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * 1_000_000, 1_000_000_000)
                    pub.publish(msg)
                    k += 1
                text = (tmp_path / 'monitor.log').read_text()
                return text.count('Fd - Fe (N) [') >= 3 and 'Hz' in text
            wait_for(enough, 60, interval=0.002, message='three redraws with an error line')
    finally:
        proc.terminate()
        proc.wait(10)
        log.close()
    text = (tmp_path / 'monitor.log').read_text()
    last = text.strip().split('\n\n')[-1]
    assert 'Fe (N)      [ -2.500,  +5.000,  +0.000]' in last
    assert 'Fd (N)      [ -3.000,  +6.000,  +0.000]' in last
    assert '|Fd - Fe|  1.118 N' in last
    rate = float(last.split('rate')[1].split('Hz')[0])
    assert rate > 0.0
