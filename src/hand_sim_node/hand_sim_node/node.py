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
* ``realtime``: a loop paced by absolute wall-clock deadlines applies the newest command,
  steps, publishes, and counts missed periods. The wall-clock period is
  ``control_dt / real_time_factor`` (default factor 1.0: 1 kHz; 0.25: one step every 4 ms of
  wall time, for a machine that cannot sustain 1 kHz); sim time (stamps, ``/clock``, the
  command watchdog's timeout) advances by ``control_dt`` per step whatever the factor.

Both modes run in one thread without an executor on the hot path: commands are taken from
``/tendon_commands`` by a ``finger_ros.stage_node.TakeLoop`` (one reused wait set,
``take_message`` until the queue is empty after every wake-up); the executor serves the
node's parameter services and ``/loop_ready`` a few times a second.

Instrumentation (cheap: a clock read and a histogram increment per step; fixed memory):
``loop_latency`` is, per command, the wall time from publishing the state of its stamp to
the command's arrival (lockstep) or to the start of the period that applies it (realtime:
state stamp to the command being applied). Realtime also records each period's start
lateness against its deadline and the interval between consecutive period starts. The
summary (counts, p50/p99/max in ms) is logged as one ``loop stats: {json}`` line and
published on ``/diagnostics`` when the node finishes, and every few seconds while running.
"""
from __future__ import annotations

import json
import time

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, String, UInt64

from finger_core.errors import FingerError, InputError
from finger_core.geometry import BASE_FRAME, JOINT_NAMES, TENDON_NAMES
from finger_ros.cdr import JointStateWriter, StampedDoublesWriter, self_check
from finger_ros.conversions import joint_state_converter, raw_publish, raw_stamp_ns
from finger_ros.node_main import run_node
from finger_ros.params import DataclassParameters
from finger_ros.qos import CLOCK_QOS, COMMAND_QOS, DIAGNOSTICS_QOS, LATCHED_QOS, STATE_QOS
from finger_ros.stage_node import (HOUSEKEEPING_PERIOD, LOOP_WAIT_NS, READY_SETTLE, READY_TOPIC,
                                   READY_READER_QOS, Histogram, StopSignals, TakeLoop,
                                   TakeLoopGroup, endpoints_complete, parse_announcement, tune_gc)

from .node_params import SimNodeParams
from .watchdog import CommandWatchdog
from .sim_config import SimConfig
from .simulator import FingerSimulator


#: Seconds the start condition must hold before lockstep starts (see ``_graph_ready``).
_GRAPH_SETTLE = 0.5
#: Longest wait (s) for peers' matches the ROS graph promises (a dead process's endpoints can
#: stay in the graph until its lease expires: then start anyway, with a warning).
_PEERS_SETTLE = 10.0
#: Ring of state publication times (a power of two, >> any number of steps in flight).
_RING = 4096
#: Period of the running summary on /diagnostics (s).
_STATS_PERIOD = 5.0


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
        self._rtf = float(p.real_time_factor)   # realtime: fixed at start
        self._period_ns = max(1, int(round(self._dt_ns / self._rtf)))
        self._end_step = int(round(p.duration * 1e9 / self._dt_ns)) if p.duration > 0 else None
        self._hold = np.asarray(self.sim.initial_spool_command(), dtype=float)
        self._last_good = self._hold.copy()
        self._pending: dict[int, np.ndarray] = {}
        self._latest_cmd = self._hold.copy()
        self._fresh_cmd = None      # realtime: newest command since the last period, or None
        self._watchdog = CommandWatchdog(p.watchdog)
        self._latest_stamp = -1     # step of the newest command (realtime)
        self._applied_stamp = -1    # step of the command applied last (realtime)
        self.done = False
        self.exit_code = 0
        self.published = 0
        self.missed_periods = 0
        self.periods = 0
        self.superseded = 0         # realtime: commands replaced before any period applied them
        self.commands = 0
        self._pub_ns = [0] * _RING  # monotonic ns at which the state of step k was published
        self._latency = Histogram()
        self._lateness = Histogram()
        self._interval = Histogram()
        self._t_first = self._t_last = None
        self._loop = None
        self._stop = StopSignals()
        self._matched_since = None
        self._first_answered = self._delay <= 1

        self._pub_clock = self.create_publisher(Clock, '/clock', CLOCK_QOS)
        self._pub_joints = self.create_publisher(JointState, '/joint_states', STATE_QOS)
        self._pub_wrench = self.create_publisher(WrenchStamped, '/fingertip_wrench', STATE_QOS)
        self._pub_tendons = self.create_publisher(JointState, '/tendon_states', STATE_QOS)
        self._pub_env = self.create_publisher(PoseStamped, '/environment_pose', STATE_QOS)
        self._pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', DIAGNOSTICS_QOS)
        self._pub_missed = self.create_publisher(UInt64, '~/missed_periods', DIAGNOSTICS_QOS)
        # True while the command watchdog holds the spools (latched: a restarted controller
        # learns the state at once); the impedance controller freezes its law meanwhile
        self._pub_hold = self.create_publisher(Bool, '~/command_hold', LATCHED_QOS)
        self._pub_hold.publish(Bool(data=False))
        # served by the TakeLoop of spin(), never by the executor
        # raw: the serialized command, read by finger_ros.cdr (no Python message per step)
        self._sub_cmd = self.create_subscription(JointState, '/tendon_commands', self._on_command,
                                                 COMMAND_QOS, callback_group=TakeLoopGroup(),
                                                 raw=True)
        self._ready_nodes: set[str] = set()
        self._announced: dict[str, dict[str, int]] = {}
        self.create_subscription(String, READY_TOPIC, self._on_ready, READY_READER_QOS)
        # the state messages are packed as serialized messages (finger_ros.cdr: the bytes
        # rclpy would publish for the same fields, checked by self_check) and published raw
        self_check()
        n_j, n_t = len(JOINT_NAMES), len(TENDON_NAMES)
        self._pack_joints = JointStateWriter(BASE_FRAME, JOINT_NAMES, (n_j, n_j, n_j)).pack
        self._pack_wrench = StampedDoublesWriter(BASE_FRAME, 6).pack
        self._pack_clock = StampedDoublesWriter(None, 0).pack
        self._pack_tendons = JointStateWriter('', TENDON_NAMES, (n_t, 0, n_t)).pack
        self._pack_env = StampedDoublesWriter(BASE_FRAME, 7).pack
        self._raw_joints, self._raw_wrench, self._raw_clock, self._raw_tendons, self._raw_env = (
            raw_publish(p) for p in (self._pub_joints, self._pub_wrench, self._pub_clock,
                                     self._pub_tendons, self._pub_env))
        self._read_cmd = joint_state_converter(TENDON_NAMES, fields=('position',))
        # the stamp of the latest state (the diagnostics are stamped with it)
        self._stamp = Time()
        self._warn_t = 0.0
        self._last_progress = time.monotonic()
        self._started = False
        self.get_logger().info(
            f'mode={self._mode} lockstep_delay={self._delay} control_dt={self._dt_ns} ns '
            f'duration={p.duration} s' + (f' real_time_factor={self._rtf} (wall period '
                                          f'{self._period_ns} ns)' if self._mode == 'realtime' else ''))

    # ---------------------------------------------------------------- parameters
    def _on_node_params(self, new: SimNodeParams):
        # mode, delay and real_time_factor are fixed at start; the timeouts may change while running
        self._node_params.value = new

    def _on_sim_params(self, new: SimConfig):
        self.get_logger().warn('physics parameters take effect at the next start of the node')

    # ---------------------------------------------------------------- commands
    def _warn(self, text: str):
        now = time.monotonic()
        if now - self._warn_t > 1.0:
            self._warn_t = now
            self.get_logger().warn(text)

    def _on_command(self, data: bytes):
        ns = raw_stamp_ns(data, JointState)
        j, rem = divmod(ns, self._dt_ns)
        self.commands += 1
        try:
            if rem:
                raise InputError(f'/tendon_commands: stamp {ns} ns is not on the control grid')
            cmd = self._read_cmd(data, '/tendon_commands')[0]
            self._last_good = cmd
        except InputError as exc:
            self._warn(f'rejected: {exc}; holding the last good command')
            cmd = self._last_good
        if self._mode == 'realtime':
            if j >= self._latest_stamp:
                if self._latest_stamp > self._applied_stamp:
                    self.superseded += 1
                self._latest_cmd = self._fresh_cmd = cmd
                self._latest_stamp = j
            return
        k = self.sim.state().k
        if j < k - self._delay + 1 or j > k:
            self._warn(f'/tendon_commands: unexpected stamp for step {j} (sim at step {k}); ignored')
            return
        if j >= 0:
            self._latency.add(time.monotonic_ns() - self._pub_ns[j & (_RING - 1)])
        self._first_answered = True
        self._pending[j] = cmd
        self._advance()

    # ---------------------------------------------------------------- stepping
    def _publish_state(self):
        s = self.sim.state()
        sec, nsec = divmod(s.k * self._dt_ns, 1_000_000_000)
        self._stamp.sec, self._stamp.nanosec = sec, nsec
        # the loop's inputs first (the controllers wait for them), then the monitoring topics
        self._raw_joints(self._pack_joints(sec, nsec, s.q.tolist(), s.qd.tolist(),
                                           s.effort.tolist()))
        self._raw_wrench(self._pack_wrench(sec, nsec, *s.wrench.tolist()))
        self._pub_ns[s.k & (_RING - 1)] = time.monotonic_ns()
        self._raw_clock(self._pack_clock(sec, nsec))
        self._raw_tendons(self._pack_tendons(sec, nsec, s.spool.tolist(), (), s.tension.tolist()))
        px, py, pz, qw, qx, qy, qz = s.env_pose.tolist()
        self._raw_env(self._pack_env(sec, nsec, px, py, pz, qx, qy, qz, qw))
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
        arr.header.stamp = self._stamp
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
        arr.header.stamp = self._stamp
        arr.status = [DiagnosticStatus(level=DiagnosticStatus.ERROR, name='hand_sim_node: physics',
                                       message=text, hardware_id='tendon_finger')]
        self._pub_diag.publish(arr)

    def _advance(self):
        while not self.done:
            k = self.sim.state().k
            need = k - self._delay + 1
            if need < 0:
                if not self._first_answered:
                    # Start-up handshake through the whole loop: state 0 goes round once
                    # (re-sent on a stall like any step) before a second one is in flight,
                    # so a node whose endpoints matched late (or a stale /loop_ready from a
                    # previous run) costs one re-send, never a lost step. Only timing changes:
                    # the hold command is applied either way.
                    return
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
            self._t_last = time.monotonic()
            self.get_logger().info(f'{why}; {self.published} states published')
            self._report_stats(final=True)

    # ---------------------------------------------------------------- instrumentation
    def loop_stats(self) -> dict:
        """Counters and latency summaries of the run so far (see the module docstring)."""
        wall = ((self._t_last or time.monotonic()) - self._t_first) if self._t_first else 0.0
        steps = self.sim.state().k
        out = {'mode': self._mode, 'lockstep_delay': self._delay, 'steps': steps,
               'states_published': self.published, 'commands_received': self.commands,
               'wall_s': round(wall, 4), 'cpu_s': round(time.process_time(), 3),
               'epoch_start': round(time.time() - (time.monotonic() - self._t_first), 3)
               if self._t_first else None,
               'epoch_end': round(time.time() - (time.monotonic() - self._t_last), 3)
               if self._t_last else None,
               'steps_per_s': round(steps / wall, 1) if wall > 0 else None,
               'loop_latency': self._latency.summary()}
        if self._mode == 'realtime':
            out.update({'real_time_factor': self._rtf, 'period_ns': self._period_ns,
                        'sim_s_per_wall_s': round(steps * self._dt_ns / 1e9 / wall, 4) if wall > 0 else None,
                        'periods': self.periods, 'missed_periods': self.missed_periods,
                        'missed_fraction': (self.missed_periods / (self.periods + self.missed_periods)
                                            if self.periods else None),
                        'superseded_commands': self.superseded,
                        'start_lateness': self._lateness.summary(),
                        'period_interval': self._interval.summary()})
        if self._loop is not None:
            out.update({'wakeups': self._loop.wakeups, 'taken': self._loop.taken})
        return out

    def _report_stats(self, final: bool = False):
        stats = self.loop_stats()
        if final:
            self.get_logger().info('loop stats: ' + json.dumps(stats, sort_keys=True))
        arr = DiagnosticArray()
        arr.header.stamp = self._stamp
        values = []
        for key, v in sorted(stats.items()):
            if isinstance(v, dict):
                values += [KeyValue(key=f'{key}.{k2}', value=str(v2)) for k2, v2 in sorted(v.items())]
            else:
                values.append(KeyValue(key=key, value=str(v)))
        arr.status = [DiagnosticStatus(level=DiagnosticStatus.OK, name='hand_sim_node: loop',
                                       message='finished' if final else 'running',
                                       hardware_id='tendon_finger', values=values)]
        try:
            self._pub_diag.publish(arr)
        except Exception:  # noqa: BLE001 - context shutting down
            pass

    # ---------------------------------------------------------------- start-up
    def _on_ready(self, msg: String):
        name, counts = parse_announcement(msg.data)
        self._ready_nodes.add(name)
        self._announced[name] = counts

    def _unmatched_peers(self) -> list[str]:
        """Controller topics whose announced matched subscriptions are fewer than the
        subscriptions this node sees in the ROS graph (empty: every peer matched)."""
        out = []
        try:
            for name, counts in self._announced.items():
                for topic, n in counts.items():
                    seen = len(self.get_subscriptions_info_by_topic(topic))
                    if n < seen:
                        out.append(f'{name} {topic} {n}/{seen}')
        except Exception:  # noqa: BLE001 - a graph query failing only skips this check
            return []
        return out

    def _graph_ready(self) -> bool:
        """Own endpoints matched, and every node of ``wait_for_nodes`` announced on
        /loop_ready that all of its loop endpoints are matched; then, for at most
        ``READY_SETTLE`` s, until every state publisher has matched every subscription the
        ROS graph shows, and every controller's announced matches cover the subscribers this
        node sees on the controller's topics (a late match loses a subscriber's first steps)."""
        p = self._node_params.value
        if not (self._pub_joints.get_subscription_count() >= p.expected_state_subscribers
                and self._sub_cmd.get_publisher_count() >= 1
                and {n for n in p.wait_for_nodes if n} <= self._ready_nodes):
            return False
        now = time.monotonic()
        if self._matched_since is None:
            self._matched_since = now
        waited = now - self._matched_since
        if waited < _GRAPH_SETTLE:
            # a short settle even when complete: the other participants' own matching (e.g.
            # a late subscriber of a controller's output) finishes around the same time
            return False
        own = endpoints_complete(self, (self._pub_joints, self._pub_wrench, self._pub_clock,
                                        self._pub_tendons, self._pub_env), (self._sub_cmd,))
        peers = self._unmatched_peers()
        if own and not peers:
            return True
        if waited >= _PEERS_SETTLE:
            self.get_logger().warn(f'starting after {_PEERS_SETTLE} s although not every '
                                   f'subscriber is matched yet (own endpoints complete: {own}; '
                                   f'unmatched: {peers}): they may miss the first steps')
            return True
        return False

    def _wait_for_graph(self, executor) -> bool:
        p = self._node_params.value
        start = time.monotonic()
        deadline = start + p.start_timeout
        next_note = start + 10.0
        while rclpy.ok(context=self.context) and not self._stop.requested and not self._graph_ready():
            now = time.monotonic()
            if now > deadline or now > next_note:
                text = (f'/joint_states has {self._pub_joints.get_subscription_count()} of '
                        f'{p.expected_state_subscribers} subscribers, /tendon_commands '
                        f'{self._sub_cmd.get_publisher_count()} publishers, ready nodes '
                        f'{sorted(self._ready_nodes)} of {list(p.wait_for_nodes)}')
                if now > deadline:
                    self.get_logger().error(f'graph not up after {p.start_timeout} s: {text}')
                    return False
                self.get_logger().info(f'waiting for the graph: {text}')
                next_note = now + 10.0
            executor.spin_once(timeout_sec=0.05)
        return True

    def spin(self):
        executor = SingleThreadedExecutor(context=self.context)
        executor.add_node(self)
        p = self._node_params.value
        with StopSignals() as stop:
            self._stop = stop
            try:
                if self._mode == 'lockstep' or any(n for n in p.wait_for_nodes):
                    # realtime in a graph waits for it too, so the first states reach every node
                    if not self._wait_for_graph(executor):
                        if not stop.requested:
                            self.exit_code = 1
                        return
                self._loop = TakeLoop(self, [(self._sub_cmd, self._on_command)])
                tune_gc()
                if self._mode == 'lockstep':
                    self.get_logger().info('graph up: starting lockstep')
                    self._lockstep_loop(executor)
                else:
                    self.get_logger().info('starting realtime')
                    self._realtime_loop(executor)
            finally:
                if self._loop is not None:
                    self._loop.destroy()
                executor.remove_node(self)

    def _running(self) -> bool:
        return not self.done and not self._stop.requested and self.context.ok()

    def _lockstep_loop(self, executor):
        loop = self._loop
        self._t_first = self._last_progress = time.monotonic()
        self._publish_state()
        self._advance()
        self._last_housekeeping = self._last_stats = self._t_first
        while self._running():
            loop.wait(LOOP_WAIT_NS)
            loop.take_all()
            now = time.monotonic()
            stall = self._node_params.value.stall_timeout
            if now - self._last_progress > stall:
                self._warn(f'no command for step {max(0, self.sim.state().k - self._delay + 1)} after '
                           f'{stall} s: re-sending state')
                self._last_progress = now
                self._publish_state()
            self._housekeeping(executor, now)

    def _housekeeping(self, executor, now: float):
        """Every HOUSEKEEPING_PERIOD of wall time (``now``, s) let the executor serve the
        node's other entities (parameters, /loop_ready); every _STATS_PERIOD report the loop
        stats."""
        if now - self._last_housekeeping >= HOUSEKEEPING_PERIOD:
            self._last_housekeeping = now
            executor.spin_once(timeout_sec=0)
            if now - self._last_stats >= _STATS_PERIOD:
                self._last_stats = now
                self._report_stats()

    def _realtime_loop(self, executor):
        """Absolute deadlines t0 + k·period (period = control_dt / real_time_factor of wall
        time): wait for commands until the deadline (the wait set wakes on each), then apply
        the newest one, step (control_dt of sim time) and publish."""
        loop = self._loop
        period = self._period_ns
        mono = time.monotonic_ns
        ring = _RING - 1
        self._publish_state()
        t0 = mono()
        self._t_first = t0 / 1e9
        last_start = None
        self._last_housekeeping = self._last_stats = t0 / 1e9
        k = 0
        while self._running():
            k += 1
            deadline = t0 + k * period
            now = mono()
            while now < deadline:
                loop.wait(deadline - now)
                loop.take_all()
                now = mono()
            loop.take_all()  # a command that arrived with the deadline
            late = now - deadline
            if late > period:
                # whole periods were missed: count them, keep the absolute schedule
                missed = late // period
                self.missed_periods += missed
                k += missed
                self._pub_missed.publish(UInt64(data=self.missed_periods))
            self.periods += 1
            self._lateness.add(late)
            if last_start is not None:
                self._interval.add(now - last_start)
            last_start = now
            j = self._latest_stamp
            if j != self._applied_stamp and j >= 0:
                # state stamp -> the command derived from it is applied (now)
                self._latency.add(now - self._pub_ns[j & ring])
                self._applied_stamp = j
            fresh, self._fresh_cmd = self._fresh_cmd, None
            state = self.sim.state()
            cmd = self._watchdog.update(state.t, state.q, fresh)
            if self._watchdog.events:
                self._report_watchdog(self._watchdog.events.pop(0))
            if not self._step_with(cmd):
                return
            self._publish_state()
            self._housekeeping(executor, now / 1e9)
        self._t_last = mono() / 1e9

    def _report_watchdog(self, event):
        what, t = event
        arr = DiagnosticArray()
        arr.header.stamp = self._stamp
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
        self._pub_hold.publish(Bool(data=what == 'tripped'))
        self._pub_diag.publish(arr)

    def close(self):
        # reliable delivery of the last messages before the process goes away
        for pub in (self._pub_clock, self._pub_joints, self._pub_wrench, self._pub_tendons,
                    self._pub_env, self._pub_diag):
            if not self.context.ok():
                break
            try:
                pub.wait_for_all_acked(Duration(seconds=2.0))
            except Exception:  # context already shut down (SIGINT): nothing more to deliver
                break
        if not self.done:
            self._t_last = time.monotonic()
            self.get_logger().info('loop stats: ' + json.dumps(self.loop_stats(), sort_keys=True))
        self.get_logger().info(f'closing: {self.published} states, {self.missed_periods} missed periods')


def main(args=None):
    holder = {}

    def factory():
        holder['node'] = HandSimNode()
        return holder['node']

    code = run_node(factory, args)
    node = holder.get('node')
    return code if code else (node.exit_code if node is not None else 0)
