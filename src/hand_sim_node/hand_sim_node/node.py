"""rclpy node ``hand_sim_node``: the MuJoCo finger as a ROS 2 simulator.

Publishes (every message stamped with the sim time of its step, ``k * control_dt``):
``/clock``, ``/joint_states``, ``/fingertip_wrench`` (environment on fingertip, frame
``finger_base``), ``/tendon_states`` (spool position, tension), ``/environment_pose``,
``/diagnostics`` (tendon slack/over-tension, run status) and, in realtime mode,
``~/missed_periods``. Subscribes ``/tendon_commands``.

Modes (parameter ``mode``):

* ``lockstep``: before step k -> k+1 the node waits for the command computed from the state
  of step ``k - lockstep_delay + 1`` (the initial hold command before that exists), so a run
  is deterministic and equals the embedded runner with the same delay.
* ``realtime``: a thread paced by absolute wall-clock deadlines at 1/control_dt applies the
  newest command, steps, publishes, and counts missed periods.
"""
from __future__ import annotations

import threading
import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String, UInt64

from finger_core.errors import FingerError, InputError
from finger_core.geometry import BASE_FRAME, JOINT_NAMES, TENDON_NAMES
from finger_ros.conversions import fill_wrench, named_arrays
from finger_ros.node_main import run_node
from finger_ros.params import DataclassParameters
from finger_ros.qos import CLOCK_QOS, COMMAND_QOS, DIAGNOSTICS_QOS, LATCHED_QOS, STATE_QOS
from finger_ros.stage_node import READY_TOPIC
from finger_ros.stamps import stamp_to_ns

from .node_params import SimNodeParams
from .watchdog import CommandWatchdog
from .sim_config import SimConfig
from .simulator import FingerSimulator


class HandSimNode(Node):
    def __init__(self, **kwargs):
        super().__init__('hand_sim_node', **kwargs)
        self._node_params = DataclassParameters(self, SimNodeParams, on_change=self._on_node_params)
        self._sim_params = DataclassParameters(self, SimConfig, on_change=self._on_sim_params)
        p: SimNodeParams = self._node_params.value
        self._mode = p.mode
        self._delay = p.lockstep_delay
        self.sim = FingerSimulator(self._sim_params.value)
        self._dt_ns = int(round(self._sim_params.value.physics.control_dt * 1e9))
        self._end_step = int(round(p.duration * 1e9 / self._dt_ns)) if p.duration > 0 else None
        self._hold = np.asarray(self.sim.initial_spool_command(), dtype=float)
        self._last_good = self._hold.copy()
        self._pending: dict[int, np.ndarray] = {}
        self._latest_cmd = self._hold.copy()
        self._fresh_cmd = None
        self._watchdog = CommandWatchdog(p.watchdog)
        self.done = False
        self.exit_code = 0
        self.published = 0
        self.missed_periods = 0
        self._lock = threading.Lock()

        self._pub_clock = self.create_publisher(Clock, '/clock', CLOCK_QOS)
        self._pub_joints = self.create_publisher(JointState, '/joint_states', STATE_QOS)
        self._pub_wrench = self.create_publisher(WrenchStamped, '/fingertip_wrench', STATE_QOS)
        self._pub_tendons = self.create_publisher(JointState, '/tendon_states', STATE_QOS)
        self._pub_env = self.create_publisher(PoseStamped, '/environment_pose', STATE_QOS)
        self._pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', DIAGNOSTICS_QOS)
        self._pub_missed = self.create_publisher(UInt64, '~/missed_periods', DIAGNOSTICS_QOS)
        self._sub_cmd = self.create_subscription(JointState, '/tendon_commands', self._on_command,
                                                 COMMAND_QOS)
        self._ready_nodes: set[str] = set()
        # depth > 1: the latched announcements of several nodes can arrive at once, and a
        # depth-1 history would keep only the last of them
        ready_qos = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE,
                               durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.create_subscription(String, READY_TOPIC, lambda m: self._ready_nodes.add(m.data),
                                 ready_qos)
        # preallocated messages (filled in place each step)
        self._m_clock, self._m_joints, self._m_wrench = Clock(), JointState(), WrenchStamped()
        self._m_tendons, self._m_env = JointState(), PoseStamped()
        self._m_joints.name = list(JOINT_NAMES)
        self._m_tendons.name = list(TENDON_NAMES)
        self._m_wrench.header.frame_id = BASE_FRAME
        self._m_env.header.frame_id = BASE_FRAME
        self._m_joints.header.frame_id = BASE_FRAME
        self._warn_t = 0.0
        self._last_progress = time.monotonic()
        self._started = False
        self.get_logger().info(
            f'mode={self._mode} lockstep_delay={self._delay} control_dt={self._dt_ns} ns '
            f'duration={p.duration} s')

    # ---------------------------------------------------------------- parameters
    def _on_node_params(self, new: SimNodeParams):
        # mode and delay are fixed at start; the timeouts may change while running
        self._node_params.value = new

    def _on_sim_params(self, new: SimConfig):
        self.get_logger().warn('physics parameters take effect at the next start of the node')

    # ---------------------------------------------------------------- commands
    def _warn(self, text: str):
        now = time.monotonic()
        if now - self._warn_t > 1.0:
            self._warn_t = now
            self.get_logger().warn(text)

    def _on_command(self, msg: JointState):
        ns = stamp_to_ns(msg.header.stamp)
        j, rem = divmod(ns, self._dt_ns)
        try:
            if rem:
                raise InputError(f'/tendon_commands: stamp {ns} ns is not on the control grid')
            cmd = named_arrays(msg, TENDON_NAMES, '/tendon_commands', fields=('position',))['position']
            self._last_good = cmd
        except InputError as exc:
            self._warn(f'rejected: {exc}; holding the last good command')
            cmd = self._last_good
        if self._mode == 'realtime':
            with self._lock:
                self._latest_cmd = cmd
                self._fresh_cmd = cmd
            return
        k = self.sim.state().k
        if j < k - self._delay + 1 or j > k:
            self._warn(f'/tendon_commands: unexpected stamp for step {j} (sim at step {k}); ignored')
            return
        self._pending[j] = cmd
        self._advance()

    # ---------------------------------------------------------------- stepping
    def _publish_state(self):
        s = self.sim.state()
        stamp = self._m_joints.header.stamp
        stamp.sec, stamp.nanosec = divmod(s.k * self._dt_ns, 1_000_000_000)
        self._m_clock.clock = stamp
        self._pub_clock.publish(self._m_clock)
        m = self._m_joints
        m.position, m.velocity, m.effort = s.q.tolist(), s.qd.tolist(), s.effort.tolist()
        self._pub_joints.publish(m)
        w = self._m_wrench
        w.header.stamp = stamp
        fill_wrench(w, s.wrench)
        self._pub_wrench.publish(w)
        t = self._m_tendons
        t.header.stamp = stamp
        t.position, t.effort = s.spool.tolist(), s.tension.tolist()
        self._pub_tendons.publish(t)
        e = self._m_env
        e.header.stamp = stamp
        pos, quat = e.pose.position, e.pose.orientation
        pos.x, pos.y, pos.z, quat.w, quat.x, quat.y, quat.z = (float(v) for v in s.env_pose)
        self._pub_env.publish(e)
        self.published += 1
        if s.slack.any() or s.overtension.any():
            self._diagnose(s)
        if self._end_step is not None and s.k >= self._end_step and self._mode == 'realtime':
            self._finish(0, f'scenario finished at t = {s.t:.3f} s')

    def _diagnose(self, s):
        now = time.monotonic()
        if now - getattr(self, '_diag_t', 0.0) < 0.5:
            return
        self._diag_t = now
        arr = DiagnosticArray()
        arr.header.stamp = self._m_joints.header.stamp
        st = DiagnosticStatus(level=DiagnosticStatus.WARN, name='hand_sim_node: tendons',
                              hardware_id='tendon_finger')
        st.message = 'tendon slack or over-tension'
        st.values = [KeyValue(key=f'{n}.{what}', value=str(bool(flag)))
                     for n, sl, ov in zip(TENDON_NAMES, s.slack, s.overtension)
                     for what, flag in (('slack', sl), ('overtension', ov))]
        arr.status = [st]
        self._pub_diag.publish(arr)

    def _step_with(self, cmd):
        try:
            self.sim.set_spool_command(cmd)
            self.sim.step()
        except FingerError as exc:
            self.get_logger().error(f'simulation stopped: {exc}')
            self._report_error(str(exc))
            self._finish(3, str(exc))
            return False
        return True

    def _report_error(self, text: str):
        arr = DiagnosticArray()
        arr.header.stamp = self._m_joints.header.stamp
        arr.status = [DiagnosticStatus(level=DiagnosticStatus.ERROR, name='hand_sim_node: physics',
                                       message=text, hardware_id='tendon_finger')]
        self._pub_diag.publish(arr)

    def _advance(self):
        while not self.done:
            k = self.sim.state().k
            need = k - self._delay + 1
            if need < 0:
                cmd = self._hold
            elif need in self._pending:
                cmd = self._pending.pop(need)
            else:
                return
            if self._end_step is not None and k >= self._end_step:
                # the loop has answered the last state: every topic has its last message
                self._finish(0, f'scenario finished at t = {self.sim.state().t:.3f} s')
                return
            if not self._step_with(cmd):
                return
            self._last_progress = time.monotonic()
            self._publish_state()

    def _finish(self, code: int, why: str):
        if not self.done:
            self.done = True
            self.exit_code = code
            self.get_logger().info(f'{why}; {self.published} states published')

    # ---------------------------------------------------------------- start-up
    def _graph_ready(self) -> bool:
        """Own endpoints matched, and every node of ``wait_for_nodes`` announced on
        /loop_ready that all of its loop endpoints are matched."""
        p = self._node_params.value
        return (self._pub_joints.get_subscription_count() >= p.expected_state_subscribers
                and self._sub_cmd.get_publisher_count() >= 1
                and {n for n in p.wait_for_nodes if n} <= self._ready_nodes)

    def _wait_for_graph(self, executor) -> bool:
        p = self._node_params.value
        deadline = time.monotonic() + p.start_timeout
        while rclpy.ok(context=self.context) and not self._graph_ready():
            if time.monotonic() > deadline:
                self.get_logger().error(
                    f'graph not up after {p.start_timeout} s: /joint_states has '
                    f'{self._pub_joints.get_subscription_count()} subscribers, /tendon_commands '
                    f'{self._sub_cmd.get_publisher_count()} publishers, ready nodes '
                    f'{sorted(self._ready_nodes)} of {list(p.wait_for_nodes)}')
                return False
            executor.spin_once(timeout_sec=0.05)
        return True

    def spin(self):
        executor = SingleThreadedExecutor(context=self.context)
        executor.add_node(self)
        if self._mode == 'lockstep':
            if not self._wait_for_graph(executor):
                self.exit_code = 1
                return
            self.get_logger().info('graph up: starting lockstep')
            self._last_progress = time.monotonic()
            self._publish_state()
            self._advance()
            while rclpy.ok(context=self.context) and not self.done:
                executor.spin_once(timeout_sec=0.1)
                if time.monotonic() - self._last_progress > self._node_params.value.stall_timeout:
                    self._warn(f'no command for step {self.sim.state().k - self._delay + 1} after '
                               f'{self._node_params.value.stall_timeout} s: re-sending state')
                    self._last_progress = time.monotonic()
                    self._publish_state()
        else:
            # started by the graph runner (wait_for_nodes set): start the clock once the
            # controllers are up; started alone: run at once
            if any(self._node_params.value.wait_for_nodes) and not self._wait_for_graph(executor):
                self.exit_code = 1
                return
            thread = threading.Thread(target=self._realtime_loop, daemon=True)
            thread.start()
            while rclpy.ok(context=self.context) and not self.done:
                executor.spin_once(timeout_sec=0.1)
            self.done = True
            thread.join(timeout=2.0)
        executor.remove_node(self)

    def _realtime_loop(self):
        try:
            self._realtime_steps()
        except Exception:  # noqa: BLE001
            if rclpy.ok(context=self.context) and not self.done:
                raise
            # shutting down (SIGINT): the context went away under the loop

    def _realtime_steps(self):
        period = self._dt_ns * 1e-9
        self._publish_state()
        t0 = time.monotonic()
        k = 0
        while not self.done and rclpy.ok(context=self.context):
            k += 1
            deadline = t0 + k * period
            now = time.monotonic()
            if now < deadline:
                time.sleep(deadline - now)
            elif now - deadline > period:
                # a whole period was missed: count it, keep the absolute schedule
                missed = int((now - deadline) / period)
                self.missed_periods += missed
                k += missed
                self._pub_missed.publish(UInt64(data=self.missed_periods))
            with self._lock:
                fresh, self._fresh_cmd = self._fresh_cmd, None
            state = self.sim.state()
            cmd = self._watchdog.update(state.t, state.q, fresh)
            if self._watchdog.events:
                self._report_watchdog(self._watchdog.events.pop(0))
            if not self._step_with(cmd):
                return
            self._publish_state()

    def _report_watchdog(self, event):
        what, t = event
        arr = DiagnosticArray()
        arr.header.stamp = self._m_joints.header.stamp
        timeout = self._node_params.value.watchdog.timeout
        if what == 'tripped':
            st = DiagnosticStatus(level=DiagnosticStatus.WARN, name='hand_sim_node: command watchdog',
                                  message=f'no tendon command for {timeout * 1e3:.0f} ms of sim time: '
                                          'ramping the spools to the pretension hold',
                                  hardware_id='tendon_finger')
            self.get_logger().warn(f'{st.message} (t = {t:.3f} s)')
        else:
            st = DiagnosticStatus(level=DiagnosticStatus.OK, name='hand_sim_node: command watchdog',
                                  message='tendon commands resumed', hardware_id='tendon_finger')
            self.get_logger().info(f'{st.message} (t = {t:.3f} s)')
        st.values = [KeyValue(key='sim_time', value=f'{t:.3f}')]
        arr.status = [st]
        self._pub_diag.publish(arr)

    def close(self):
        # reliable delivery of the last messages before the process goes away
        for pub in (self._pub_clock, self._pub_joints, self._pub_wrench, self._pub_tendons,
                    self._pub_env, self._pub_diag):
            try:
                pub.wait_for_all_acked(Duration(seconds=2.0))
            except Exception:  # context already shut down (SIGINT): nothing more to deliver
                break
        self.get_logger().info(f'closing: {self.published} states, {self.missed_periods} missed periods')


def main(args=None):
    holder = {}

    def factory():
        holder['node'] = HandSimNode()
        return holder['node']

    code = run_node(factory, args)
    node = holder.get('node')
    return code if code else (node.exit_code if node is not None else 0)
