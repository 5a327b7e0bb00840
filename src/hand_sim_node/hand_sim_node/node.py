"""rclpy node `hand_sim_node` (plumbing only for now; the core is wired in by the graph issue)."""
from rclpy.node import Node

from finger_ros.node_main import run_node


class HandSimNodeNode(Node):
    def __init__(self):
        super().__init__('hand_sim_node')


def main(args=None):
    return run_node(HandSimNodeNode, args)
