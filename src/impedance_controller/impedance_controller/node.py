"""rclpy node `impedance_controller` (plumbing only for now; the core is wired in by the graph issue)."""
from rclpy.node import Node

from finger_ros.node_main import run_node


class ImpedanceControllerNode(Node):
    def __init__(self):
        super().__init__('impedance_controller')


def main(args=None):
    return run_node(ImpedanceControllerNode, args)
