"""Run inside a network namespace by test_netns.py: watch /joint_states for a while, try to
publish a tendon command, print what was seen as JSON."""
import json
import sys
import time

import rclpy
from sensor_msgs.msg import JointState

seconds = float(sys.argv[1])
rclpy.init()
node = rclpy.create_node('netns_probe')
got = []
node.create_subscription(JointState, '/joint_states', got.append, 10)
pub = node.create_publisher(JointState, '/tendon_commands', 10)
deadline = time.monotonic() + seconds
# until a state arrived and discovery lists the simulator and a command subscriber (the
# graph's own namespace), or the time is up (the other namespace)
while time.monotonic() < deadline and not (got and 'hand_sim_node' in node.get_node_names()
                                           and pub.get_subscription_count() >= 1):
    rclpy.spin_once(node, timeout_sec=0.1)
cmd = JointState(name=['t1', 't2', 't3', 't4'], position=[0.0] * 4)
pub.publish(cmd)
print(json.dumps({'joint_states': len(got), 'nodes': sorted(set(node.get_node_names()) - {'netns_probe'}),
                  'command_subscribers': pub.get_subscription_count()}))
node.destroy_node()
rclpy.try_shutdown()
