"""The node's boundary, in process: /desired_wrench is refused beyond ``max_desired_force``
(and when malformed), counted, and the last good Fd kept; ``control_dt`` is read-only."""
import math

import pytest
import rclpy
from geometry_msgs.msg import WrenchStamped
from rclpy.context import Context
from rclpy.parameter import Parameter

from impedance_controller.node import ImpedanceControllerNode

#: a domain no test graph uses (tests/rosgraph.py draws from 1..100); nothing is published here
DOMAIN = 101


@pytest.fixture
def node():
    ctx = Context()
    rclpy.init(context=ctx, domain_id=DOMAIN)
    n = ImpedanceControllerNode(context=ctx, parameter_overrides=[
        Parameter('max_desired_force', value=10.0)])
    yield n
    n.destroy_node()
    rclpy.try_shutdown(context=ctx)


def wrench(fx, fy, fz, frame='finger_base'):
    m = WrenchStamped()
    m.header.frame_id = frame
    m.wrench.force.x, m.wrench.force.y, m.wrench.force.z = fx, fy, fz
    return m


def test_desired_wrench_beyond_the_bound_is_refused_counted_and_the_last_good_kept(node):
    assert node.stage.params.max_desired_force == 10.0
    node._on_desired(wrench(-3.0, 9.0, 0.0))                 # |Fd| = 9.49 N: accepted
    assert node.stage.fd.tolist() == [-3.0, 9.0, 0.0] and node.desired_refused == 0
    for bad in (wrench(1e6, 0.0, 0.0), wrench(0.0, 0.0, 10.01), wrench(math.nan, 0.0, 0.0),
                wrench(0.0, 1.0, 0.0, frame='world')):
        node._on_desired(bad)
        assert node.stage.fd.tolist() == [-3.0, 9.0, 0.0]
    assert node.desired_refused == 4


def test_the_bound_is_a_run_time_parameter(node):
    node._on_desired(wrench(0.0, 15.0, 0.0))
    assert node.desired_refused == 1
    assert node.set_parameters([Parameter('max_desired_force', value=20.0)])[0].successful
    node._on_desired(wrench(0.0, 15.0, 0.0))
    assert node.stage.fd.tolist() == [0.0, 15.0, 0.0] and node.desired_refused == 1
    # a desired_force parameter beyond the bound is refused with the reason, nothing changes
    res = node.set_parameters([Parameter('desired_force', value=[0.0, 25.0, 0.0])])[0]
    assert not res.successful and 'max_desired_force' in res.reason
    assert node.stage.fd.tolist() == [0.0, 15.0, 0.0]


def test_control_dt_is_read_only(node):
    assert node.stage.control_dt == 0.001
    assert not node.set_parameters([Parameter('control_dt', value=0.002)])[0].successful
    assert node.stage.control_dt == 0.001
