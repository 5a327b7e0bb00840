"""rclpy node `ik_solver` (plumbing only for now; the core is wired in by the graph issue)."""
from rclpy.node import Node

from finger_ros.node_main import run_node


class IkSolverNode(Node):
    def __init__(self):
        super().__init__('ik_solver')


def main(args=None):
    return run_node(IkSolverNode, args)
