"""Live view of the fingertip force in the terminal.

    python -m finger_bringup.monitor [--rate 4] [--count N] [--plain]

Subscribes ``/fingertip_wrench`` (Fe) and ``/desired_wrench`` (Fd while running), reads the
impedance controller's ``desired_force`` parameter at start, and redraws a few times per
second: Fe, Fd, the error Fd - Fe and its norm, the message rate and the latest stamp. On a
full ROS 2 install the same topic can be watched with ``ros2 topic echo /fingertip_wrench``
or ``ros2 topic hz /fingertip_wrench``.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from collections import deque

import rclpy
from geometry_msgs.msg import WrenchStamped
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import QoSProfile, ReliabilityPolicy

from finger_ros.qos import LATCHED_QOS


class ForceMonitor(Node):
    def __init__(self, window: float = 1.0):
        super().__init__('force_monitor')
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.create_subscription(WrenchStamped, '/fingertip_wrench', self._on_wrench, qos)
        self.create_subscription(WrenchStamped, '/desired_wrench', self._on_desired, LATCHED_QOS)
        self.fe = None
        self.fd = None
        self.stamp = None
        self.count = 0
        self._times: deque = deque()
        self._window = window
        self._params = AsyncParameterClient(self, 'impedance_controller')
        self._fd_future = None

    def _on_wrench(self, msg: WrenchStamped):
        f = msg.wrench.force
        self.fe = (f.x, f.y, f.z)
        self.stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        self.count += 1
        now = time.monotonic()
        self._times.append(now)
        while self._times and now - self._times[0] > self._window:
            self._times.popleft()

    def _on_desired(self, msg: WrenchStamped):
        f = msg.wrench.force
        self.fd = (f.x, f.y, f.z)

    def poll_desired_parameter(self):
        if self.fd is not None:
            return
        if self._fd_future is None:
            if self._params.services_are_ready():
                self._fd_future = self._params.get_parameters(['desired_force'])
        elif self._fd_future.done():
            try:
                vals = self._fd_future.result().values
                if vals and len(vals[0].double_array_value) == 3:
                    self.fd = tuple(vals[0].double_array_value)
            except Exception:  # noqa: BLE001 - the controller may not be running
                pass
            self._fd_future = None

    @property
    def rate(self) -> float:
        if len(self._times) < 2:
            return 0.0
        span = self._times[-1] - self._times[0]
        return (len(self._times) - 1) / span if span > 0 else 0.0

    def render(self) -> str:
        def vec(v):
            return '   n/a' if v is None else '[' + ', '.join(f'{x:+7.3f}' for x in v) + ']'
        err = None if self.fe is None or self.fd is None else tuple(d - e for d, e in zip(self.fd, self.fe))
        norm = '  n/a' if err is None else f'{math.sqrt(sum(e * e for e in err)):6.3f}'
        stamp = '  n/a' if self.stamp is None else f'{self.stamp:9.3f} s'
        return (f'/fingertip_wrench  rate {self.rate:7.1f} Hz   messages {self.count:8d}   sim time {stamp}\n'
                f'  Fe (N)      {vec(self.fe)}\n'
                f'  Fd (N)      {vec(self.fd)}\n'
                f'  Fd - Fe (N) {vec(err)}   |Fd - Fe| {norm} N')


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='monitor', description=__doc__.split('\n\n')[0])
    ap.add_argument('--rate', type=float, default=4.0, help='redraws per second')
    ap.add_argument('--count', type=int, default=0, help='stop after this many redraws (0 = never)')
    ap.add_argument('--plain', action='store_true', help='append instead of redrawing in place')
    ns, ros_args = ap.parse_known_args(argv)
    rclpy.init(args=ros_args)
    node = ForceMonitor()
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    plain = ns.plain or not sys.stdout.isatty()
    period = 1.0 / max(0.1, ns.rate)
    shown = 0
    try:
        next_t = time.monotonic() + period
        while rclpy.ok():
            executor.spin_once(timeout_sec=max(0.0, min(0.05, next_t - time.monotonic())))
            if time.monotonic() < next_t:
                continue
            next_t += period
            node.poll_desired_parameter()
            text = node.render()
            if plain:
                print(text + '\n', flush=True)
            else:
                print('\x1b[H\x1b[2J' + text, flush=True)
            shown += 1
            if ns.count and shown >= ns.count:
                break
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
