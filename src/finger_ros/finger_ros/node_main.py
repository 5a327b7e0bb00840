"""The ``main()`` shared by every node executable (ros2/demos style)."""
from __future__ import annotations

import sys

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from finger_core.errors import ConfigError


def run_node(factory, args=None) -> int:
    """Create the node with ``factory()`` and spin it; exit code 0 on a clean stop.

    A ConfigError at construction (bad parameter file or value) is printed with the
    parameter's name and the process exits with status 2, before anything runs.
    """
    rclpy.init(args=args)
    node = None
    try:
        node = factory()
        spin = getattr(node, 'spin', None)
        if spin is not None:
            spin()
        else:
            executor = SingleThreadedExecutor()
            executor.add_node(node)
            executor.spin()
        return 0
    except ConfigError as exc:
        print(f'[ERROR] invalid parameter: {exc}', file=sys.stderr, flush=True)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        if node is not None:
            close = getattr(node, 'close', None)
            if close is not None:
                close()
            node.destroy_node()
        rclpy.try_shutdown()
