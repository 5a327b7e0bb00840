"""``python -m finger_bringup.bench relay ROLE``: one transport-only stand-in process."""
from __future__ import annotations

import argparse

import rclpy
from rclpy.executors import ExternalShutdownException

from .relays import IkRelay, ImpedanceRelay, TendonRelay
from .sim_relay import SimRelay


def relay_main(argv) -> int:
    ap = argparse.ArgumentParser(prog='bench relay', description='transport-only stand-in of one node')
    ap.add_argument('role', choices=('sim', 'impedance', 'ik', 'tendon'))
    ap.add_argument('--mode', choices=('lockstep', 'realtime'), default='lockstep')
    ap.add_argument('--delay', type=int, default=2)
    ap.add_argument('--duration', type=float, default=5.0, help='sim seconds (steps of 1 ms)')
    ap.add_argument('--subscribers', type=int, default=3, help='/joint_states subscribers to wait for')
    ns, ros_args = ap.parse_known_args(argv)
    rclpy.init(args=ros_args)
    node = None
    try:
        classes = {'sim': SimRelay, 'impedance': ImpedanceRelay, 'ik': IkRelay, 'tendon': TendonRelay}
        if ns.role == 'sim':
            node = classes['sim'](ns.mode, ns.delay, int(round(ns.duration * 1000)),
                                  ['impedance_controller', 'ik_solver', 'tendon_controller'],
                                  ns.subscribers)
        else:
            node = classes[ns.role]()
        node.spin()
        return 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


