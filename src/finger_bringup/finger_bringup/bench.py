"""Benchmarks of issue 7: every figure printed next to a baseline measured in the same run.

    python -m finger_bringup.bench                 # everything (~6-8 min), rewrites BENCHMARKS.md
    python -m finger_bringup.bench --quick         # short runs, for a first look (~2 min)
    python -m finger_bringup.bench --sections embedded,ik --no-write

Sections (``--sections``):

* ``embedded``: real-time factor of the full stack (physics, adaptive impedance, IK, tendon
  controller, time series) on ``contact_10k``, cost per control step next to bare MuJoCo
  stepping of the same model replaying the same spool commands, the per-component split and
  the cProfile top list.
* ``ik``: time per solve of the fast (Newton) path and of the scipy path on the same
  targets (the run's Xr sequence and random reachable points), with the residuals.
* ``lockstep``: simulated steps per second of the four node processes with the recorder, at
  lockstep delay D = 2 (the fast path) and D = 1, next to a transport-only graph of the same
  topology, message types, QoS and receive loop (``bench relay ...`` processes that forward
  messages and compute nothing), plus the CPU each process used during the loop.
* ``realtime``: the graph in realtime mode (60 s at 1 kHz) with the recorder: missed
  periods, period jitter, loop latency (state stamp -> command applied), messages lost per
  topic, peak RSS and second-half growth of every process; the transport-only graph in
  realtime mode as baseline.

* ``soak`` (issue 8; not in the default sections: ~11 min): one long realtime run of the
  graph with the recorder (``--soak-duration``, default 600 s of wall time, at
  ``--soak-real-time-factor``, default 1.0) while ``--hog`` other processes (default 1) spin
  a core each: RSS of every process at the start, middle and end and its growth (target: no
  node grows > 10 %), missed periods, watchdog trips, and the bag's completeness (messages
  each node published against those the recorder wrote, per topic). It rewrites its own
  block between the ``soak:`` markers of BENCHMARKS.md and leaves the ``bench:`` block alone
  (and a run of the other sections leaves the soak block alone).

    python -m finger_bringup.bench --sections soak                 # 10 min + start-up
    python -m finger_bringup.bench --sections soak --soak-duration 60 --no-write

The machine (cores, load) is sampled during every graph run, because on a shared 2-core
machine the other processes' load moves every figure: read a figure against its baseline.
``python -m finger_bringup.bench relay sim|impedance|ik|tendon`` runs one transport-only
stand-in (used by the bench itself).
"""
from __future__ import annotations

import argparse
import cProfile
import io
import json
import math
import os
import platform
import pstats
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time

# -------------------------------------------------------------------------------- relays
# Transport-only stand-ins of the graph's nodes (the baseline): each subscribes and
# publishes exactly the topics, message types and QoS of the node it stands for, with the
# same start-up handshake (/loop_ready) and the same executor-free receive loop
# (finger_ros.stage_node.TakeLoop), and computes nothing. The impedance stand-in answers each
# (/joint_states, /fingertip_wrench) pair with the four messages the impedance controller
# publishes (29 entries on ~/adaptive_state, as with the adaptive law), the IK stand-in each
# /fingertip_reference with a /joint_reference, the tendon stand-in each (/joint_reference,
# /joint_states) pair with a /tendon_commands; the simulator stand-in publishes the five
# state topics per step, paced like hand_sim_node (lockstep with delay D, or realtime on
# absolute 1 ms deadlines) and logs the same ``loop stats`` JSON line.
import rclpy  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import PointStamped, PoseStamped, WrenchStamped  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from finger_core.geometry import BASE_FRAME, JOINT_NAMES, TENDON_NAMES  # noqa: E402
from finger_ros.qos import CLOCK_QOS, COMMAND_QOS, DIAGNOSTICS_QOS, LATCHED_QOS, STATE_QOS  # noqa: E402
from finger_ros.stamps import stamp_to_ns  # noqa: E402
from finger_ros.stage_node import (HOUSEKEEPING_PERIOD, LOOP_WAIT_NS, READY_READER_QOS,  # noqa: E402
                                   READY_TOPIC, Histogram, StopSignals, TakeLoop, TakeLoopGroup,
                                   tune_gc)

#: Names of the adaptive law's monitoring entries (the size of the real ~/adaptive_state).
ADAPTIVE_ENTRIES = tuple(f'{k}_{a}' for k in ('fd', 'e', 'offset') for a in 'xyz') + ('contact', 'active') + \
    tuple(f'{k}_{a}' for k in ('xf', 'dx', 'g', 'kp', 'kv', 'q') for a in 'xyz')
_RING = 4096


def _set_stamp(msg, ns: int) -> None:
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)


class _Relay(Node):
    """Pairs inputs by stamp (like ``StageNode``) and answers each complete stamp."""

    def __init__(self, name: str):
        super().__init__(name)
        self._inputs: list = []
        self._pubs: list = []
        self._pending: dict[int, set] = {}
        self._complete: list[int] = []
        self._last = -1
        self.processed = 0
        self.skipped = 0
        self._ready_pub = self.create_publisher(String, READY_TOPIC, LATCHED_QOS)
        self._ready_timer = self.create_timer(0.02, self._check_ready)

    def loop_pub(self, msg_type, topic, qos=STATE_QOS):
        pub = self.create_publisher(msg_type, topic, qos)
        self._pubs.append(pub)
        return pub

    def loop_input(self, msg_type, topic, qos=STATE_QOS, wake=True):
        slot = len(self._inputs)

        def on_msg(msg):
            ns = stamp_to_ns(msg.header.stamp)
            if ns <= self._last:
                return
            got = self._pending.setdefault(ns, set())
            got.add(slot)
            self.on_input(slot, msg)
            if len(got) == len(self._inputs):
                del self._pending[ns]
                for old in [k for k in self._pending if k < ns]:
                    del self._pending[old]
                self._last = ns
                self._complete.append(ns)

        self._inputs.append(self.create_subscription(msg_type, topic, on_msg, qos,
                                                     callback_group=TakeLoopGroup()))
        self._inputs[-1]._relay_handler = on_msg
        self._inputs[-1]._relay_wake = wake

    def on_input(self, slot, msg):
        pass

    def _check_ready(self):
        if all(s.get_publisher_count() >= 1 for s in self._inputs) and \
                all(p.get_subscription_count() >= 1 for p in self._pubs):
            self._ready_pub.publish(String(data=self.get_name()))
            self._ready_timer.cancel()

    def spin(self):
        executor = SingleThreadedExecutor(context=self.context)
        executor.add_node(self)
        loop = TakeLoop(self, [(s, s._relay_handler) for s in self._inputs],
                        wake=[s for s in self._inputs if s._relay_wake])
        tune_gc()
        last = 0.0
        with StopSignals() as stop:
            try:
                while not stop.requested and self.context.ok():
                    loop.wait(LOOP_WAIT_NS)
                    got = loop.take_all()
                    done, self._complete = self._complete, []
                    if len(done) > 10:  # StageNode.BACKLOG_SKIP: a realtime node behind
                        self.skipped += len(done) - 1
                        done = done[-1:]
                    for ns in done:
                        self.answer(ns)
                        self.processed += 1
                    now = time.monotonic()
                    if now - last >= (HOUSEKEEPING_PERIOD if got else 0.05):
                        last = now
                        executor.spin_once(timeout_sec=0)
            finally:
                loop.destroy()
            print(json.dumps({'relay': self.get_name(), 'processed': self.processed,
                              'skipped': self.skipped,
                              'cpu_s': round(time.process_time(), 3)}), flush=True)


class ImpedanceRelay(_Relay):
    def __init__(self):
        super().__init__('impedance_controller')
        self._xr = self.loop_pub(PointStamped, '/fingertip_reference')
        self._xd = self.create_publisher(PointStamped, '/fingertip_desired', STATE_QOS)
        self._thd = self.create_publisher(JointState, '/joint_desired', STATE_QOS)
        self._st = self.create_publisher(JointState, '~/adaptive_state', STATE_QOS)
        self.loop_input(JointState, '/joint_states', wake=False)
        self.loop_input(WrenchStamped, '/fingertip_wrench')
        self._m = [PointStamped(), PointStamped(), JointState(), JointState()]
        for m in self._m:
            m.header.frame_id = BASE_FRAME
        self._m[2].name = list(JOINT_NAMES)
        self._m[3].name = list(ADAPTIVE_ENTRIES)
        self._q = [0.0] * 4
        self._f = (0.0, 0.0, 0.0)

    def on_input(self, slot, msg):
        if slot == 0:
            self._q = msg.position.tolist()
        else:
            f = msg.wrench.force
            self._f = (f.x, f.y, f.z)

    def answer(self, ns):
        xr, xd, thd, st = self._m
        for m in self._m:
            _set_stamp(m, ns)
        xr.point.x, xr.point.y, xr.point.z = self._f
        self._xr.publish(xr)
        xd.point.x, xd.point.y, xd.point.z = self._f
        self._xd.publish(xd)
        thd.position = self._q
        self._thd.publish(thd)
        st.position = (self._q * 7)[:len(ADAPTIVE_ENTRIES)]
        self._st.publish(st)


class IkRelay(_Relay):
    def __init__(self):
        super().__init__('ik_solver')
        self._pub = self.loop_pub(JointState, '/joint_reference')
        self.loop_input(PointStamped, '/fingertip_reference')
        self._m = JointState()
        self._m.header.frame_id = BASE_FRAME
        self._m.name = list(JOINT_NAMES)
        self._p = [0.0] * 4

    def on_input(self, slot, msg):
        p = msg.point
        self._p = [p.x, p.y, p.z, 0.0]

    def answer(self, ns):
        _set_stamp(self._m, ns)
        self._m.position = self._p
        self._pub.publish(self._m)


class TendonRelay(_Relay):
    def __init__(self):
        super().__init__('tendon_controller')
        self._pub = self.loop_pub(JointState, '/tendon_commands', COMMAND_QOS)
        self.loop_input(JointState, '/joint_reference')
        self.loop_input(JointState, '/joint_states', wake=False)
        self._m = JointState()
        self._m.name = list(TENDON_NAMES)
        self._p = [0.0] * 4

    def on_input(self, slot, msg):
        if slot == 0:
            self._p = msg.position.tolist()

    def answer(self, ns):
        _set_stamp(self._m, ns)
        self._m.position = self._p
        self._pub.publish(self._m)


class SimRelay(Node):
    """Publishes the five state topics per step, paced like hand_sim_node; no physics."""

    def __init__(self, mode: str, delay: int, steps: int, wait_for: list[str], subscribers: int):
        super().__init__('hand_sim_node')
        self.mode, self.delay, self.steps = mode, delay, steps
        self.wait_for, self.subscribers = set(wait_for), subscribers
        self._clock = self.create_publisher(Clock, '/clock', CLOCK_QOS)
        self._js = self.create_publisher(JointState, '/joint_states', STATE_QOS)
        self._w = self.create_publisher(WrenchStamped, '/fingertip_wrench', STATE_QOS)
        self._ts = self.create_publisher(JointState, '/tendon_states', STATE_QOS)
        self._env = self.create_publisher(PoseStamped, '/environment_pose', STATE_QOS)
        self._diag = self.create_publisher(DiagnosticArray, '/diagnostics', DIAGNOSTICS_QOS)
        self._cmd = self.create_subscription(JointState, '/tendon_commands', self._on_cmd, COMMAND_QOS,
                                             callback_group=TakeLoopGroup())
        self._ready: set[str] = set()
        self.create_subscription(String, READY_TOPIC, lambda m: self._ready.add(m.data.split()[0]),
                                 READY_READER_QOS)
        self._m_js, self._m_w, self._m_ts, self._m_env, self._m_clock = (
            JointState(), WrenchStamped(), JointState(), PoseStamped(), Clock())
        self._m_js.name = list(JOINT_NAMES)
        self._m_ts.name = list(TENDON_NAMES)
        for m in (self._m_js, self._m_w, self._m_env):
            m.header.frame_id = BASE_FRAME
        self.k = 0
        self.done = False
        self._pending: set[int] = set()
        self._pub_ns = [0] * _RING
        self._latest, self._applied = -1, -1
        self.latency, self.lateness, self.interval = Histogram(), Histogram(), Histogram()
        self.missed = self.periods = self.commands = self.published = 0
        self._cmd_pos = [0.0] * 4
        self._answered = delay <= 1
        self._progress = time.monotonic()

    def _on_cmd(self, msg):
        j = stamp_to_ns(msg.header.stamp) // 1_000_000
        self.commands += 1
        self._cmd_pos = msg.position.tolist()
        if self.mode == 'realtime':
            self._latest = max(self._latest, j)
            return
        self.latency.add(time.monotonic_ns() - self._pub_ns[j & (_RING - 1)])
        self._answered = True
        self._pending.add(j)
        self._advance()

    def _publish(self):
        ns = self.k * 1_000_000
        stamp = self._m_js.header.stamp
        stamp.sec, stamp.nanosec = divmod(ns, 1_000_000_000)
        q = self._cmd_pos
        m = self._m_js
        m.position, m.velocity, m.effort = q, q, q
        self._js.publish(m)
        w = self._m_w
        w.header.stamp = stamp
        f, t = w.wrench.force, w.wrench.torque
        f.x, f.y, f.z, t.x, t.y, t.z = q[0], q[1], q[2], q[3], q[0], q[1]
        self._w.publish(w)
        self._pub_ns[self.k & (_RING - 1)] = time.monotonic_ns()
        self._m_clock.clock = stamp
        self._clock.publish(self._m_clock)
        t = self._m_ts
        t.header.stamp = stamp
        t.position, t.effort = q, q
        self._ts.publish(t)
        e = self._m_env
        e.header.stamp = stamp
        p, o = e.pose.position, e.pose.orientation
        p.x, p.y, p.z, o.w, o.x, o.y, o.z = q[0], q[1], q[2], 1.0, 0.0, 0.0, 0.0
        self._env.publish(e)
        self.published += 1
        if self.k >= self.steps:
            self.done = True
            self.t_last = time.monotonic()

    def _advance(self):
        while not self.done:
            need = self.k - self.delay + 1
            if need >= 0:
                if need not in self._pending:
                    return
                self._pending.discard(need)
            elif not self._answered:
                return  # hand_sim_node's start-up handshake: state 0 goes round first
            self.k += 1
            self._progress = time.monotonic()
            self._publish()

    def _graph_ready(self):
        return (self._js.get_subscription_count() >= self.subscribers
                and self._cmd.get_publisher_count() >= 1 and self.wait_for <= self._ready)

    def spin(self):
        executor = SingleThreadedExecutor(context=self.context)
        executor.add_node(self)
        deadline = time.monotonic() + 60.0
        while not self._graph_ready():
            if time.monotonic() > deadline:
                raise RuntimeError('relay graph not up after 60 s')
            executor.spin_once(timeout_sec=0.05)
        loop = TakeLoop(self, [(self._cmd, self._on_cmd)])
        tune_gc()
        self.t_first = time.monotonic()
        self._pub_ns[0] = time.monotonic_ns()
        self._publish()
        last = self.t_first
        if self.mode == 'lockstep':
            self._advance()
            while not self.done and self.context.ok():
                loop.wait(LOOP_WAIT_NS)
                loop.take_all()
                now = time.monotonic()
                if now - self._progress > 2.0:  # like hand_sim_node's stall_timeout
                    self._progress = now
                    self._publish()
                if now - last >= HOUSEKEEPING_PERIOD:
                    last = now
                    executor.spin_once(timeout_sec=0)
        else:
            mono = time.monotonic_ns
            t0 = mono()
            period = 1_000_000
            i = 0
            last_start = None
            while not self.done and self.context.ok():
                i += 1
                dl = t0 + i * period
                now = mono()
                while now < dl:
                    loop.wait(dl - now)
                    loop.take_all()
                    now = mono()
                loop.take_all()
                late = now - dl
                if late > period:
                    self.missed += late // period
                    i += late // period
                self.periods += 1
                self.lateness.add(late)
                if last_start is not None:
                    self.interval.add(now - last_start)
                last_start = now
                if self._latest != self._applied and self._latest >= 0:
                    self.latency.add(now - self._pub_ns[self._latest & (_RING - 1)])
                    self._applied = self._latest
                self.k += 1
                self._publish()
                if now / 1e9 - last >= HOUSEKEEPING_PERIOD:
                    last = now / 1e9
                    executor.spin_once(timeout_sec=0)
        loop.destroy()
        wall = self.t_last - self.t_first
        now_e, now_m = time.time(), time.monotonic()
        stats = {'mode': self.mode, 'lockstep_delay': self.delay, 'steps': self.k,
                 'epoch_end': now_e - (now_m - self.t_last), 'epoch_start': now_e - (now_m - self.t_first),
                 'states_published': self.published, 'commands_received': self.commands,
                 'wall_s': round(wall, 4), 'steps_per_s': round(self.k / wall, 1),
                 'loop_latency': self.latency.summary(), 'cpu_s': round(time.process_time(), 3)}
        if self.mode == 'realtime':
            stats.update({'periods': self.periods, 'missed_periods': self.missed,
                          'missed_fraction': self.missed / (self.periods + self.missed),
                          'start_lateness': self.lateness.summary(),
                          'period_interval': self.interval.summary()})
        print('loop stats: ' + json.dumps(stats, sort_keys=True), flush=True)
        # let the last messages reach the recorder
        from rclpy.duration import Duration
        for pub in (self._js, self._w, self._clock, self._ts, self._env):
            pub.wait_for_all_acked(Duration(seconds=2.0))




def _relay_classes():
    return {'sim': SimRelay, 'impedance': ImpedanceRelay, 'ik': IkRelay, 'tendon': TendonRelay}


def relay_main(argv) -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException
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
        classes = _relay_classes()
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


# ------------------------------------------------------------------------ machine sampling
_TICK = os.sysconf('SC_CLK_TCK')


def machine_info() -> dict:
    model = ''
    try:
        with open('/proc/cpuinfo', encoding='utf-8') as fh:
            for line in fh:
                if line.startswith('model name'):
                    model = line.split(':', 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover
        usable = os.cpu_count()
    import mujoco
    import numpy
    return {'cores': os.cpu_count(), 'usable_cores': usable, 'cpu': model,
            'python': platform.python_version(), 'mujoco': mujoco.__version__,
            'numpy': numpy.__version__, 'load_average': os.getloadavg(),
            'date': time.strftime('%Y-%m-%d %H:%M:%S')}


def _machine_busy():
    with open('/proc/stat', encoding='utf-8') as fh:
        v = [int(x) for x in fh.readline().split()[1:]]
    idle = v[3] + v[4]
    return sum(v) - idle, sum(v)


def _proc_sample(pid: int):
    """(cpu seconds, rss MB, hwm MB) of a process, None once it is gone."""
    try:
        with open(f'/proc/{pid}/stat', encoding='utf-8') as fh:
            s = fh.read()
        f = s[s.rindex(')') + 2:].split()
        cpu = (int(f[11]) + int(f[12])) / _TICK
        rss = hwm = 0.0
        with open(f'/proc/{pid}/status', encoding='utf-8') as fh:
            for line in fh:
                if line.startswith('VmRSS:'):
                    rss = int(line.split()[1]) / 1024.0
                elif line.startswith('VmHWM:'):
                    hwm = int(line.split()[1]) / 1024.0
        return cpu, rss, hwm
    except (OSError, ValueError, IndexError):
        return None


class Sampler(threading.Thread):
    """Samples CPU time and RSS of named processes and the machine's load every ``period`` s."""

    def __init__(self, pids: dict[str, int], period: float = 0.25):
        super().__init__(daemon=True)
        self.pids, self.period = dict(pids), period
        self.samples: list[tuple[float, tuple, dict]] = []
        self._halt = threading.Event()

    def run(self):
        while not self._halt.is_set():
            t = time.time()
            pids = dict(self.pids)
            self.samples.append((t, _machine_busy(), {n: _proc_sample(p) for n, p in pids.items()}))
            self._halt.wait(self.period)

    def stop(self):
        self._halt.set()
        self.join(2.0)

    def _at(self, t):
        return min(self.samples, key=lambda s: abs(s[0] - t))

    def window(self, t0: float, t1: float) -> dict:
        """CPU share (% of one core) per process and of the whole machine over [t0, t1]."""
        a, b = self._at(t0), self._at(t1)
        wall = max(b[0] - a[0], 1e-9)
        cores = os.cpu_count() or 1
        out = {'wall_s': round(wall, 2),
               'machine_busy_pct': round(100.0 * cores * (b[1][0] - a[1][0]) / max(b[1][1] - a[1][1], 1), 1)}
        procs = {}
        for name in self.pids:
            pa, pb = a[2].get(name), b[2].get(name)
            if pa and pb:
                procs[name] = round(100.0 * (pb[0] - pa[0]) / wall, 1)
        out['process_cpu_pct'] = procs
        out['ours_pct'] = round(sum(procs.values()), 1)
        out['others_pct'] = round(max(0.0, out['machine_busy_pct'] - out['ours_pct']), 1)
        return out

    def memory(self, t0: float, t1: float) -> dict:
        """Peak RSS (MB, VmHWM) over the run and RSS growth over the second half of [t0, t1]."""
        mid = 0.5 * (t0 + t1)
        out = {}
        for name in self.pids:
            series = [(t, v[name]) for t, _, v in self.samples if v.get(name)]
            if not series:
                continue
            peak = max(s[2] for _, s in series)
            inside = [(t, s[1]) for t, s in series if t0 <= t <= t1]
            if len(inside) >= 4:
                at_mid = min(inside, key=lambda x: abs(x[0] - mid))[1]
                at_end = inside[-1][1]
                second = [r for t, r in inside if t >= mid]
                out[name] = {'peak_rss_mb': round(peak, 1), 'rss_mid_mb': round(at_mid, 1),
                             'rss_end_mb': round(at_end, 1),
                             'growth_second_half_mb': round(at_end - at_mid, 2),
                             'max_second_half_mb': round(max(second), 1)}
            else:
                out[name] = {'peak_rss_mb': round(peak, 1)}
        return out


    def rss_points(self, t0: float, t1: float) -> dict:
        """RSS (MB) of each process at the start, middle and end of [t0, t1], its maximum
        inside, and the growth start -> end in MB and in % of the start."""
        out = {}
        for name in self.pids:
            inside = [(t, v[name][1]) for t, _, v in self.samples if v.get(name) and t0 <= t <= t1]
            if len(inside) < 3:
                continue
            mid = 0.5 * (t0 + t1)
            start, end = inside[0][1], inside[-1][1]
            at_mid = min(inside, key=lambda x: abs(x[0] - mid))[1]
            out[name] = {'rss_start_mb': round(start, 1), 'rss_mid_mb': round(at_mid, 1),
                         'rss_end_mb': round(end, 1), 'rss_max_mb': round(max(r for _, r in inside), 1),
                         'growth_mb': round(end - start, 2),
                         'growth_pct': round(100.0 * (end - start) / start, 2) if start else None,
                         'samples': len(inside)}
        return out


def _loop_stats(text: str) -> dict | None:
    for line in text.splitlines()[::-1]:
        if 'loop stats: ' in line:
            return json.loads(line.split('loop stats: ', 1)[1])
    return None


def _read(path: str) -> str:
    try:
        with open(path, encoding='utf-8', errors='replace') as fh:
            return fh.read()
    except OSError:
        return ''


def _bag_counts(bag: str) -> dict[str, int]:
    import yaml
    try:
        with open(os.path.join(bag, 'metadata.yaml'), encoding='utf-8') as fh:
            meta = yaml.safe_load(fh)['rosbag2_bagfile_information']
        return {t['topic_metadata']['name']: int(t['message_count'])
                for t in meta['topics_with_message_count']}
    except (OSError, KeyError, TypeError):
        return {}


def _computed(log: str) -> int | None:
    m = re.findall(r'closing: (\d+) steps computed', log)
    return int(m[-1]) if m else None


# --------------------------------------------------------------------------- 1. embedded
def bench_embedded(scenario_name: str, duration: float, repeats: int, log=print) -> dict:
    import mujoco
    import numpy as np

    from .embedded import run_embedded
    from .loop import ControlStack, make_simulator
    from .scenario import load_scenario
    sc = load_scenario(scenario_name, {'duration': duration})
    run_embedded(load_scenario(scenario_name, {'duration': 0.02}))  # imports, caches
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        ts = run_embedded(sc)
        times.append(time.perf_counter() - t)
    best = min(times)
    n = sc.steps
    # the whole stack, component by component (same calls as run_embedded)
    sim, stack = make_simulator(sc), ControlStack(sc)
    pc = time.perf_counter
    parts = dict(physics=0.0, state=0.0, impedance=0.0, ik=0.0, tendon=0.0)
    for k in range(n):
        a = pc()
        st = sim.state()
        b = pc()
        imp = stack.impedance.step(k, st.q, st.qd, st.wrench[:3])
        c = pc()
        res = stack.ik.solve(imp.xr)
        d = pc()
        cmd = stack.tendon.step(res.theta, st.q, stack.control_dt)
        e = pc()
        sim.set_spool_command(cmd)
        sim.step()
        f = pc()
        parts['state'] += b - a
        parts['impedance'] += c - b
        parts['ik'] += d - c
        parts['tendon'] += e - d
        parts['physics'] += f - e
    split = {k: round(v / n * 1e6, 1) for k, v in parts.items()}
    loop_us = sum(parts.values()) / n * 1e6
    # bare MuJoCo: the same model, the same spool commands, mj_step(nstep=substeps) only
    from hand_sim_node.simulator import ACTUATOR_NAMES, HOME_KEY
    spool = np.asarray(ts['spool'])
    m, dd = sim.model, sim.data
    act = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in ACTUATOR_NAMES]
    key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, HOME_KEY)
    substeps = sc.sim_config.physics.substeps
    bare = []
    for _ in range(repeats):
        mujoco.mj_resetDataKeyframe(m, dd, key)
        mujoco.mj_forward(m, dd)
        ctrl = dd.ctrl
        t = pc()
        for k in range(n):
            ctrl[act] = spool[k + 1]
            mujoco.mj_step(m, dd, nstep=substeps)
        bare.append(pc() - t)
    bare_us = min(bare) / n * 1e6
    # cProfile of one run: where the time goes
    prof = cProfile.Profile()
    prof.enable()
    run_embedded(sc)
    prof.disable()
    buf = io.StringIO()
    stats = pstats.Stats(prof, stream=buf)
    top = []
    for (fn, line, name), (cc, nc, tt, ct, _) in sorted(stats.stats.items(), key=lambda x: -x[1][2])[:14]:
        top.append({'function': f'{os.path.basename(fn)}:{line}({name})' if line else name,
                    'calls_per_step': round(nc / (n + 1), 2), 'self_us_per_step': round(tt / (n + 1) * 1e6, 2),
                    'cum_us_per_step': round(ct / (n + 1) * 1e6, 2)})
    us = best / (n + 1) * 1e6
    out = {'scenario': scenario_name, 'sim_seconds': duration, 'steps': n, 'substeps': substeps,
           'wall_s_best': round(best, 4), 'wall_s_all': [round(t, 4) for t in times],
           'real_time_factor': round(duration / best, 2), 'us_per_step': round(us, 1),
           'bare_mujoco_us_per_step': round(bare_us, 1),
           'cost_relative_to_bare': round(us / bare_us, 2), 'split_us_per_step': split,
           'loop_without_time_series_us': round(loop_us, 1),
           'loop_without_time_series_rtf': round(1e3 / loop_us, 2), 'profile_top': top}
    out['bare_mujoco_real_time_factor'] = round(1e3 / bare_us, 1)
    return out


# --------------------------------------------------------------------------------- 2. IK
def bench_ik(repeats: int, log=print) -> dict:
    import numpy as np

    from finger_core.kinematics import coupled_forward_kinematics

    from ik_solver.solver import IKParams, IKSolver

    from .embedded import run_embedded
    from .scenario import load_scenario
    ts = run_embedded(load_scenario('contact_10k', {}))
    traj = [np.array(x) for x in np.asarray(ts['xr'])]
    rng = np.random.default_rng(7)
    p = IKParams()
    rand = []
    while len(rand) < 300:
        th = rng.uniform(p.lower, p.upper)
        rand.append(coupled_forward_kinematics(th))

    def run(method, targets):
        best, res = math.inf, None
        for _ in range(repeats):
            s = IKSolver(IKParams(method=method))
            t = time.perf_counter()
            res = [s.solve(x) for x in targets]
            best = min(best, time.perf_counter() - t)
        return best / len(targets) * 1e6, res

    out = {}
    for name, targets in (('trajectory', traj), ('random', rand)):
        row = {'targets': len(targets)}
        sols = {}
        for method in ('newton', 'scipy'):
            us, res = run(method, targets)
            resid = np.array([r.residual for r in res])
            sols[method] = np.array([r.theta for r in res])
            row[method] = {'us_per_solve': round(us, 1), 'residual_max_m': float(resid.max()),
                           'residual_median_m': float(np.median(resid)),
                           'not_ok': int(sum(r.status.value != 'ok' for r in res))}
        row['speedup'] = round(row['scipy']['us_per_solve'] / row['newton']['us_per_solve'], 1)
        row['max_theta_difference_rad'] = float(np.abs(sols['newton'] - sols['scipy']).max())
        out[name] = row
    return out


# --------------------------------------------------------------------------- graph runs
def _ros_env(domain: int) -> dict:
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['PYTHONUNBUFFERED'] = '1'
    return env


def run_graph_measured(scenario_name: str, mode: str, delay: int, duration: float, domain: int,
                       work: str, log=print, real_time_factor: float = 1.0,
                       extra_pids: dict[str, int] | None = None, sample_period: float = 0.25,
                       wall_limit: float | None = None) -> dict:
    """The real graph (GraphRunner: the four nodes + recorder), sampled while it runs
    (``extra_pids``: other processes to sample too, e.g. the soak's CPU hog). With
    ``wall_limit`` the run is stopped (SIGINT, the recorder last) after that many wall-clock
    seconds of the loop instead of at the end of ``duration`` s of sim time."""
    from .graph import GraphError, GraphRunner
    from .graph_spec import scenario_overrides
    from .scenario import load_scenario
    overrides = scenario_overrides(mode=mode, delay=delay, duration=duration,
                                   real_time_factor=real_time_factor if mode == 'realtime' else None)
    sc = load_scenario(scenario_name, overrides)
    run_dir = tempfile.mkdtemp(prefix=f'graph_{mode}_d{delay}_', dir=work)
    bag = os.path.join(run_dir, 'bag')
    sampler = Sampler(dict(extra_pids or {}), period=sample_period)

    class _Runner(GraphRunner):
        def _spawn(self, spec, argv):  # sample every process from its start on
            proc = super()._spawn(spec, argv)
            sampler.pids[spec.name] = proc.popen.pid
            return proc

    runner = _Runner(sc, run_dir, record=bag, env=_ros_env(domain), log=lambda m: None)
    code = 1
    t_stop = None
    sampler.start()
    try:
        try:
            runner.start()
        except GraphError as exc:
            # the runner's probe can be slow to discover a busy graph: go on if the nodes run
            log(f'  (graph runner: {exc}; supervising anyway)')
            if runner.dead():
                raise
        if wall_limit is None:
            code = runner.supervise()
        else:
            # counted from the start of the simulator's loop, by the stamp of its log line
            # (the runner's probe can take long to see a busy graph)
            sim = next(p for p in runner.procs if p.spec.name == 'hand_sim_node')
            deadline = None
            while (deadline is None or time.time() < deadline) and not runner.dead():
                if deadline is None:
                    m = re.search(r'\[(\d+\.\d+)\] \[hand_sim_node\]: starting realtime', _read(sim.log_path))
                    if m:
                        deadline = float(m.group(1)) + wall_limit
                time.sleep(0.5)
            code = 1 if runner.dead() else 0
            if code:
                log(f'  {runner._death_report(runner.dead())}')
            t_stop = time.time()
    finally:
        runner.stop()
        sampler.stop()
    logs = {p.spec.name: _read(p.log_path) for p in runner.procs}
    out = _graph_result(code, logs, sampler, bag, kind='graph', t_stop=t_stop)
    out['run_dir'] = run_dir
    out['watchdog_trips'] = logs.get('hand_sim_node', '').count('ramping the spools to the pretension hold')
    stats = out.get('stats') or {}
    if stats.get('epoch_start') and stats.get('epoch_end'):
        t1 = min(stats['epoch_end'], t_stop - 0.5) if t_stop else stats['epoch_end']
        out['rss_points'] = sampler.rss_points(stats['epoch_start'], t1)
    return out


def run_relay_measured(mode: str, delay: int, duration: float, domain: int, work: str,
                       log=print) -> dict:
    """The transport-only graph: four ``bench relay`` processes + the real recorder."""
    from .graph import executable_path
    from .graph_spec import RECORDER
    run_dir = tempfile.mkdtemp(prefix=f'relay_{mode}_d{delay}_', dir=work)
    bag = os.path.join(run_dir, 'bag')
    env = _ros_env(domain)
    procs: dict[str, subprocess.Popen] = {}
    paths: dict[str, str] = {}

    def spawn(name, argv):
        paths[name] = os.path.join(run_dir, f'{name}.log')
        with open(paths[name], 'wb') as fh:
            procs[name] = subprocess.Popen(argv, env=env, stdout=fh, stderr=subprocess.STDOUT,
                                           start_new_session=True)

    me = [sys.executable, '-m', 'finger_bringup.bench', 'relay']
    spawn('recorder', [executable_path(RECORDER), '--ros-args', '-r', '__node:=recorder',
                       '-p', f'output:={bag}'])
    for role, name in (('tendon', 'tendon_controller'), ('ik', 'ik_solver'),
                       ('impedance', 'impedance_controller')):
        spawn(name, me + [role])
    spawn('hand_sim_node', me + ['sim', '--mode', mode, '--delay', str(delay),
                                 '--duration', str(duration), '--subscribers', '3'])
    sampler = Sampler({n: p.pid for n, p in procs.items()})
    sampler.start()
    code = 1
    try:
        try:
            code = procs['hand_sim_node'].wait(timeout=120 + 3 * duration)
        except subprocess.TimeoutExpired:
            code = 1
    finally:
        for group in ([n for n in procs if n != 'recorder'], ['recorder']):
            for n in group:
                if procs[n].poll() is None:
                    procs[n].send_signal(signal.SIGINT)
            for n in group:
                try:
                    procs[n].wait(15)
                except subprocess.TimeoutExpired:
                    os.killpg(procs[n].pid, signal.SIGKILL)
                    procs[n].wait()
        sampler.stop()
    logs = {n: _read(p) for n, p in paths.items()}
    return _graph_result(code, logs, sampler, bag, kind='relay')


def _graph_result(code, logs, sampler, bag, kind, t_stop: float | None = None) -> dict:
    """``t_stop``: epoch time the run was stopped (SIGINT to every node at once): the CPU and
    memory windows end there, before the controllers exit and the simulator closes."""
    stats = _loop_stats(logs.get('hand_sim_node', ''))
    out = {'kind': kind, 'exit': code, 'stats': stats}
    if not stats or sampler is None:
        out['error'] = 'no loop stats: ' + logs.get('hand_sim_node', '')[-1500:]
        return out
    t0, t1 = stats.get('epoch_start'), stats.get('epoch_end')
    if t1 and t_stop:
        t1 = min(t1, t_stop - 0.5)
    if t0 and t1 and t1 > t0:
        out['cpu'] = sampler.window(t0, t1)
        out['memory'] = sampler.memory(t0, t1)
    counts = _bag_counts(bag)
    out['recorded'] = counts
    # messages published per topic (by the node logs) against those the recorder wrote and
    # the steps each downstream node completed
    states = stats['states_published']
    comp = {n: _computed(logs.get(n, '')) for n in ('impedance_controller', 'ik_solver', 'tendon_controller')}
    if kind == 'relay':
        comp = {}
        for n in ('impedance_controller', 'ik_solver', 'tendon_controller'):
            m = re.findall(r'"processed": (\d+)', logs.get(n, ''))
            comp[n] = int(m[-1]) if m else None
    out['computed'] = comp
    published = {t: states for t in ('/clock', '/joint_states', '/fingertip_wrench', '/tendon_states',
                                     '/environment_pose')}
    if comp['impedance_controller'] is not None:
        for t in ('/fingertip_reference', '/fingertip_desired', '/joint_desired',
                  '/impedance_controller/adaptive_state'):
            published[t] = comp['impedance_controller']
    if comp['ik_solver'] is not None:
        published['/joint_reference'] = comp['ik_solver']
    if comp['tendon_controller'] is not None:
        published['/tendon_commands'] = comp['tendon_controller']
    out['lost_before_recorder'] = {t: n - counts.get(t, 0) for t, n in published.items()} if counts else None
    imp, ik, ten = comp['impedance_controller'], comp['ik_solver'], comp['tendon_controller']
    if None not in (imp, ik, ten):
        out['lost_in_loop'] = {
            '/joint_states+/fingertip_wrench -> impedance_controller': states - imp,
            '/fingertip_reference -> ik_solver': imp - ik,
            '/joint_reference+/joint_states -> tendon_controller': min(ik, states) - ten,
            '/tendon_commands -> hand_sim_node': ten - stats['commands_received']}
    return out


def bench_lockstep(duration: float, delays, repeats: int, domain: int, work: str, log=print) -> dict:
    out = {'duration': duration, 'runs': []}
    for rep in range(repeats):
        for d in delays:
            for kind in ('graph', 'relay'):
                if kind == 'graph':
                    r = run_graph_measured('contact_10k', 'lockstep', d, duration, domain, work, log)
                else:
                    r = run_relay_measured('lockstep', d, duration, domain, work, log)
                r['delay'] = d
                r['repeat'] = rep
                s = r.get('stats') or {}
                log(f'  lockstep {kind:5s} D={d}: {s.get("steps_per_s")} steps/s '
                    f'(loop latency p50 {(s.get("loop_latency") or {}).get("p50_ms")} ms; '
                    f'others used {(r.get("cpu") or {}).get("others_pct")}% CPU)')
                out['runs'].append(r)
    return out


def bench_realtime(duration: float, baseline_duration: float, domain: int, work: str, log=print) -> dict:
    g = run_graph_measured('contact_10k', 'realtime', 1, duration, domain, work, log)
    r = run_relay_measured('realtime', 1, baseline_duration, domain, work, log) if baseline_duration > 0 else None
    return {'graph': g, 'relay': r, 'duration': duration, 'baseline_duration': baseline_duration}


def _hog_processes(n: int) -> list[subprocess.Popen]:
    """``n`` CPU-heavy processes (a Python busy loop each) for the soak."""
    return [subprocess.Popen([sys.executable, '-c', 'while True: pass'], stdin=subprocess.DEVNULL,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
            for _ in range(n)]


def bench_soak(duration: float, real_time_factor: float, hogs: int, domain: int, work: str,
               log=print) -> dict:
    """Issue 8 soak: one long realtime run (+ recorder) with ``hogs`` busy-loop processes."""
    procs = _hog_processes(hogs)
    try:
        # sim time long enough never to end first: the run is stopped after `duration` s of wall time
        r = run_graph_measured('contact_10k', 'realtime', 1, 10.0 * duration * real_time_factor + 60.0,
                               domain, work, log, real_time_factor=real_time_factor,
                               extra_pids={f'hog{i + 1}': p.pid for i, p in enumerate(procs)},
                               sample_period=1.0, wall_limit=duration)
    finally:
        for p in procs:
            p.kill()
            p.wait()
    return {'graph': r, 'duration': duration, 'real_time_factor': real_time_factor, 'hogs': hogs}


#: target of the soak: no node's RSS grows by more than this (%) from start to end
SOAK_GROWTH_PCT = 10.0
_NODES = ('hand_sim_node', 'impedance_controller', 'ik_solver', 'tendon_controller')


def soak_summary(soak: dict) -> dict:
    """The soak's verdicts: memory growth per node, missed periods, bag completeness."""
    g = soak['graph']
    s = g.get('stats') or {}
    pts = g.get('rss_points') or {}
    growth = {n: pts[n]['growth_pct'] for n in _NODES if n in pts}
    lost = g.get('lost_before_recorder')
    return {'finished': g.get('exit') == 0 and bool(s),
            'max_node_growth_pct': max(growth.values()) if growth else None,
            'memory_ok': bool(growth) and len(growth) == len(_NODES) and max(growth.values()) <= SOAK_GROWTH_PCT,
            'missed_periods': s.get('missed_periods'), 'periods': s.get('periods'),
            'missed_fraction': s.get('missed_fraction'),
            'bag_lost': sum(max(0, v) for v in lost.values()) if lost else None,
            'bag_complete': bool(lost) and all(v == 0 for v in lost.values())}


def render_soak(soak: dict, machine: dict, command: str) -> str:
    g = soak['graph']
    s = g.get('stats') or {}
    sm = soak_summary(soak)
    L = [f'Measured {machine["date"]} with `{command}` on {machine["cores"]} cores; load average at start '
         f'{", ".join(f"{x:.2f}" for x in machine["load_average"])}. Realtime graph + recorder, '
         f'`contact_10k` for {soak["duration"]} s of wall time at real-time factor {soak["real_time_factor"]} '
         f'(wall period {(s.get("period_ns") or 0) / 1e6:.2f} ms), with {soak["hogs"]} other process(es) '
         'spinning a core each (`python -c "while True: pass"`), stopped by SIGINT (nodes first, then the '
         'recorder).', '']
    if not s:
        L.append(f'**The run failed** (exit {g.get("exit")}): {g.get("error", "")[-600:]}')
        return '\n'.join(L)
    la, lt = s.get('start_lateness') or {}, s.get('loop_latency') or {}
    c = g.get('cpu') or {}
    mf = sm['missed_fraction'] or 0.0
    L += ['| figure | value |', '| --- | --- |',
          f'| run | exit {g.get("exit")}, {s.get("steps")} steps in {s.get("wall_s")} s of wall time '
          f'({s.get("sim_s_per_wall_s")} sim s per wall s) |',
          f'| missed periods | {sm["missed_periods"]} of {(sm["periods"] or 0) + (sm["missed_periods"] or 0)} '
          f'({100 * mf:.2f} %) |',
          f'| start lateness p50 / p99 / max (ms) | {_fmt(la.get("p50_ms"), 2)} / {_fmt(la.get("p99_ms"), 2)} / '
          f'{_fmt(la.get("max_ms"), 2)} |',
          f'| loop latency p50 / p99 / max (ms) | {_fmt(lt.get("p50_ms"), 2)} / {_fmt(lt.get("p99_ms"), 2)} / '
          f'{_fmt(lt.get("max_ms"), 2)} |',
          f'| command watchdog trips (20 ms of sim time without a command) | {g.get("watchdog_trips")} |',
          f'| superseded commands | {s.get("superseded_commands")} |',
          f'| CPU % (of one core) per process | ' + ', '.join(f'{n} {v}' for n, v in (c.get('process_cpu_pct') or {}).items())
          + f'; other processes {_fmt(c.get("others_pct"))} |',
          f'| memory: no node grows > {SOAK_GROWTH_PCT:.0f} % | {"**yes**" if sm["memory_ok"] else "**no**"} '
          f'(largest node growth {_fmt(sm["max_node_growth_pct"], 2)} %) |',
          f'| bag complete (every message published was recorded) | {"**yes**" if sm["bag_complete"] else "**no**"} '
          f'({sm["bag_lost"]} lost) |', '',
          'RSS per process (MB, sampled every second):', '',
          '| process | start | middle | end | max | growth (MB) | growth (%) | growth in the second half (MB) |',
          '| --- | --- | --- | --- | --- | --- | --- | --- |']
    for n, m in (g.get('rss_points') or {}).items():
        if n.startswith('hog'):
            continue
        L.append(f'| {n} | {m["rss_start_mb"]} | {m["rss_mid_mb"]} | {m["rss_end_mb"]} | {m["rss_max_mb"]} | '
                 f'{m["growth_mb"]} | {_fmt(m["growth_pct"], 2)} | {round(m["rss_end_mb"] - m["rss_mid_mb"], 2)} |')
    if g.get('lost_before_recorder') is not None:
        L += ['', 'Bag: messages published per topic (by the node\'s own count) against those the recorder wrote:', '',
              '| topic | published | recorded | lost |', '| --- | --- | --- | --- |']
        for t, lost in sorted(g['lost_before_recorder'].items()):
            rec = g['recorded'].get(t, 0)
            L.append(f'| `{t}` | {rec + lost} | {rec} | {lost} |')
    if g.get('lost_in_loop'):
        L += ['', 'Steps lost inside the loop (inputs published minus steps the consumer completed; in realtime an '
              'overloaded controller computes only the newest step):', '']
        L += [f'- {k}: {v}' for k, v in g['lost_in_loop'].items()]
    return '\n'.join(L)


# ------------------------------------------------------------------------------ reporting
def _fmt(v, nd=1):
    if v is None:
        return '-'
    if isinstance(v, float):
        return f'{v:.{nd}f}'
    return str(v)


def _best(runs, kind, d):
    sel = [r for r in runs if r['kind'] == kind and r['delay'] == d and (r.get('stats') or {}).get('steps_per_s')]
    return max(sel, key=lambda r: r['stats']['steps_per_s']) if sel else None


def targets(res: dict) -> list[tuple[str, str, bool | None, str]]:
    """(target, measured, met?, note) rows."""
    rows = []
    e = res.get('embedded')
    if e:
        rows.append(('embedded ≥ 20× real time (contact_10k)', f'{e["real_time_factor"]}×', e['real_time_factor'] >= 20,
                     f'{e["us_per_step"]} µs/step = {e["cost_relative_to_bare"]}× bare MuJoCo '
                     f'({e["bare_mujoco_us_per_step"]} µs/step)'))
    ik = res.get('ik')
    if ik:
        sp = ik['trajectory']['speedup']
        rows.append(('IK fast path ≥ 20× the scipy path', f'{sp}×', sp >= 20,
                     f'{ik["trajectory"]["newton"]["us_per_solve"]} vs {ik["trajectory"]["scipy"]["us_per_solve"]} µs per solve'))
    ls = res.get('lockstep')
    if ls:
        g2 = _best(ls['runs'], 'graph', 2)
        r2 = _best(ls['runs'], 'relay', 2)
        if g2:
            v = g2['stats']['steps_per_s']
            rows.append(('lockstep graph + recorder ≥ 1,000 steps/s (D = 2)', f'{v} steps/s', v >= 1000,
                         f'transport-only baseline {r2["stats"]["steps_per_s"] if r2 else "-"} steps/s in the same run'))
    rt = res.get('realtime')
    if rt and rt['graph'].get('stats'):
        s = rt['graph']['stats']
        mf = s.get('missed_fraction') or 0.0
        rows.append(('realtime: missed periods < 1 %', f'{100 * mf:.2f} %', mf < 0.01, f'{s["missed_periods"]} of {s["periods"] + s["missed_periods"]}'))
        p99 = (s.get('loop_latency') or {}).get('p99_ms')
        rows.append(('realtime: loop latency p99 < 3 ms', f'{p99} ms', p99 is not None and p99 < 3.0,
                     f'p50 {(s.get("loop_latency") or {}).get("p50_ms")} ms'))
        lost = rt['graph'].get('lost_before_recorder') or {}
        loop = rt['graph'].get('lost_in_loop') or {}
        total = sum(max(0, v) for v in lost.values()) + sum(max(0, v) for v in loop.values())
        rows.append(('realtime: 0 messages dropped per topic', f'{total} lost', total == 0,
                     'recorder and loop consumers, every topic'))
        mem = rt['graph'].get('memory') or {}
        if mem:
            peak = max(m['peak_rss_mb'] for m in mem.values())
            growth = max(m.get('growth_second_half_mb', 0.0) for m in mem.values())
            rows.append(('memory: < 150 MB peak RSS per process', f'{peak} MB max', peak < 150, ''))
            rows.append(('memory: no growth in the second half', f'{growth} MB max', growth <= 1.0,
                         'RSS at the end minus RSS at mid-run (≤ 1 MB counted as none)'))
    return rows


def render(res: dict, command: str) -> str:
    m = res['machine']
    L = []
    L.append(f'Measured {m["date"]} with `{command}` on {m["cores"]} cores ({m["usable_cores"]} usable, '
             f'{m["cpu"] or "unknown CPU"}); load average at start {", ".join(f"{x:.2f}" for x in m["load_average"])}; '
             f'Python {m["python"]}, MuJoCo {m["mujoco"]}, numpy {m["numpy"]}.')
    L.append('')
    L.append('### Targets')
    L.append('')
    L.append('| target | measured | met | note |')
    L.append('| --- | --- | --- | --- |')
    for t, v, ok, note in targets(res):
        L.append(f'| {t} | {v} | {"yes" if ok else "**no**"} | {note} |')
    e = res.get('embedded')
    if e:
        L.append('')
        L.append('### 1. Embedded runner')
        L.append('')
        L.append(f'`run_embedded` of `{e["scenario"]}` for {e["sim_seconds"]} s of sim time ({e["steps"]} control '
                 f'steps of {e["substeps"]} MuJoCo sub-steps), best of {len(e["wall_s_all"]) }:')
        L.append('')
        L.append('| | µs per control step | real-time factor |')
        L.append('| --- | --- | --- |')
        L.append(f'| full stack + time series (`run_embedded`) | {e["us_per_step"]} | {e["real_time_factor"]}× |')
        L.append(f'| full stack without the time series | {e["loop_without_time_series_us"]} | {e["loop_without_time_series_rtf"]}× |')
        L.append(f'| **baseline**: bare `mj_step(nstep={e["substeps"]})`, same model, same spool commands | {e["bare_mujoco_us_per_step"]} | {e["bare_mujoco_real_time_factor"]}× |')
        L.append('')
        L.append(f'Cost per control step relative to bare MuJoCo: **{e["cost_relative_to_bare"]}×**. '
                 'Split (µs per step, one timed pass): ' + ', '.join(f'{k} {v}' for k, v in e['split_us_per_step'].items()) + '.')
        L.append('')
        L.append('cProfile of one run, by self time (µs per control step; profiling inflates small calls):')
        L.append('')
        L.append('| function | calls/step | self µs | cumulative µs |')
        L.append('| --- | --- | --- | --- |')
        for t in e['profile_top'][:12]:
            L.append(f'| `{t["function"]}` | {t["calls_per_step"]} | {t["self_us_per_step"]} | {t["cum_us_per_step"]} |')
    ik = res.get('ik')
    if ik:
        L.append('')
        L.append('### 2. IK: fast (Newton) path vs scipy path')
        L.append('')
        L.append('| targets | newton µs/solve | scipy µs/solve | speed-up | newton residual max (m) | scipy residual max (m) | max θ difference (rad) |')
        L.append('| --- | --- | --- | --- | --- | --- | --- |')
        for name, r in ik.items():
            L.append(f'| {name} ({r["targets"]}) | {r["newton"]["us_per_solve"]} | {r["scipy"]["us_per_solve"]} | '
                     f'{r["speedup"]}× | {r["newton"]["residual_max_m"]:.1e} | {r["scipy"]["residual_max_m"]:.1e} | '
                     f'{r["max_theta_difference_rad"]:.1e} |')
        L.append('')
        L.append('Both paths warm-start along the sequence (the trajectory: the Xr of an embedded contact_10k run; '
                 'random: reachable points drawn in the joint box).')
    ls = res.get('lockstep')
    if ls:
        L.append('')
        L.append(f'### 3. Graph, lockstep ({ls["duration"]} s of sim time per run, recorder on)')
        L.append('')
        L.append('| run | D | steps/s | loop latency p50 / p99 (ms) | CPU % per process (sim, impedance, ik, tendon, recorder) | CPU µs per step (ours) | other processes on the machine |')
        L.append('| --- | --- | --- | --- | --- | --- | --- |')
        order = ('hand_sim_node', 'impedance_controller', 'ik_solver', 'tendon_controller', 'recorder')
        for r in ls['runs']:
            s = r.get('stats') or {}
            c = r.get('cpu') or {}
            pc = c.get('process_cpu_pct') or {}
            lat = s.get('loop_latency') or {}
            per_step = (round(c['ours_pct'] / 100.0 / s['steps_per_s'] * 1e6) if c.get('ours_pct') and s.get('steps_per_s') else '-')
            name = 'four nodes' if r['kind'] == 'graph' else '**baseline**: transport-only relays'
            L.append(f'| {name} | {r["delay"]} | {_fmt(s.get("steps_per_s"))} | {_fmt(lat.get("p50_ms"), 2)} / {_fmt(lat.get("p99_ms"), 2)} | '
                     f'{", ".join(_fmt(pc.get(n)) for n in order)} | {per_step} | {_fmt(c.get("others_pct"))} % |')
    rt = res.get('realtime')
    if rt:
        L.append('')
        L.append(f'### 4. Graph, realtime ({rt["duration"]} s at 1 kHz, recorder on)')
        L.append('')
        L.append('| run | periods | missed | start lateness p50 / p99 (ms) | period p50 / p99 (ms) | loop latency p50 / p99 / max (ms) | superseded commands | other processes |')
        L.append('| --- | --- | --- | --- | --- | --- | --- | --- |')
        for name, r in (('four nodes', rt['graph']), (f'**baseline**: transport-only relays ({rt["baseline_duration"]} s)', rt.get('relay'))):
            if not r or not r.get('stats'):
                continue
            s = r['stats']
            la, pi, lt = s.get('start_lateness') or {}, s.get('period_interval') or {}, s.get('loop_latency') or {}
            L.append(f'| {name} | {s.get("periods")} | {s.get("missed_periods")} ({100 * (s.get("missed_fraction") or 0):.2f} %) | '
                     f'{_fmt(la.get("p50_ms"), 2)} / {_fmt(la.get("p99_ms"), 2)} | {_fmt(pi.get("p50_ms"), 2)} / {_fmt(pi.get("p99_ms"), 2)} | '
                     f'{_fmt(lt.get("p50_ms"), 2)} / {_fmt(lt.get("p99_ms"), 2)} / {_fmt(lt.get("max_ms"), 2)} | {s.get("superseded_commands", "-")} | '
                     f'{_fmt((r.get("cpu") or {}).get("others_pct"))} % |')
        g = rt['graph']
        if g.get('lost_before_recorder') is not None:
            L.append('')
            L.append('Messages lost per topic (published by the node, according to its own count, minus written by the recorder):')
            L.append('')
            L.append('| topic | published | recorded | lost |')
            L.append('| --- | --- | --- | --- |')
            for t, lost in sorted(g['lost_before_recorder'].items()):
                rec = g['recorded'].get(t, 0)
                L.append(f'| `{t}` | {rec + lost} | {rec} | {lost} |')
        if g.get('lost_in_loop'):
            L.append('')
            L.append('Steps lost inside the loop (inputs published minus steps the consumer completed):')
            L.append('')
            for k, v in g['lost_in_loop'].items():
                L.append(f'- {k}: {v}')
        L.append('')
        L.append('### 5. Memory over the realtime run')
        L.append('')
        L.append('| process | peak RSS (MB) | RSS at mid-run (MB) | RSS at the end (MB) | growth in the second half (MB) | baseline relay peak RSS (MB) |')
        L.append('| --- | --- | --- | --- | --- | --- |')
        base = (rt.get('relay') or {}).get('memory') or {}
        for n, mm in (g.get('memory') or {}).items():
            L.append(f'| {n} | {mm.get("peak_rss_mb")} | {mm.get("rss_mid_mb", "-")} | {mm.get("rss_end_mb", "-")} | '
                     f'{mm.get("growth_second_half_mb", "-")} | {(base.get(n) or {}).get("peak_rss_mb", "-")} |')
    return '\n'.join(L)


BEGIN, END = '<!-- bench:begin (generated by python -m finger_bringup.bench; do not edit by hand) -->', '<!-- bench:end -->'
SOAK_BEGIN = '<!-- soak:begin (generated by python -m finger_bringup.bench --sections soak; do not edit by hand) -->'
SOAK_END = '<!-- soak:end -->'


def write_markdown(path: str, block: str, begin: str = BEGIN, end: str = END) -> None:
    """Replace the generated block between ``begin`` and ``end`` of ``path`` (or add it:
    the bench block to a new file, the soak block after the bench block, else at the end)."""
    text = _read(path)
    new = f'{begin}\n{block}\n{end}'
    if begin in text and end in text:
        text = text[:text.index(begin)] + new + text[text.index(end) + len(end):]
    elif begin == SOAK_BEGIN:
        section = ('\n\n## Soak (issue 8)\n\n`python -m finger_bringup.bench --sections soak` (not part of '
                   '`make bench`): a 10-minute realtime run with another CPU-heavy process.\n\n' + new)
        at = text.index(END) + len(END) if END in text else len(text.rstrip())
        text = text[:at] + section + ('\n' if at >= len(text.rstrip()) else '') + text[at:]
    else:
        text = ('# Benchmarks (issue 7)\n\nRun `make bench` (= `python -m finger_bringup.bench`) to '
                'refresh the figures below.\n\n## Latest figures\n\n' + new + '\n')
    with open(path, 'w', encoding='utf-8') as fh:
        fh.write(text)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv and argv[0] == 'relay':
        return relay_main(argv[1:])
    ap = argparse.ArgumentParser(prog='bench', description=__doc__.split('\n\n')[0])
    ap.add_argument('--sections', default='embedded,ik,lockstep,realtime')
    ap.add_argument('--quick', action='store_true', help='short runs (a first look, noisier)')
    ap.add_argument('--embedded-duration', type=float, default=2.0)
    ap.add_argument('--lockstep-duration', type=float, default=5.0)
    ap.add_argument('--lockstep-repeats', type=int, default=2)
    ap.add_argument('--realtime-duration', type=float, default=60.0)
    ap.add_argument('--realtime-baseline-duration', type=float, default=20.0)
    ap.add_argument('--soak-duration', type=float, default=600.0,
                    help='soak: wall-clock seconds of the realtime run (then stopped with SIGINT)')
    ap.add_argument('--soak-real-time-factor', type=float, default=1.0,
                    help='soak: sim seconds per wall second (hand_sim_node real_time_factor)')
    ap.add_argument('--hog', type=int, default=1, metavar='N',
                    help='soak: CPU-heavy processes (a busy loop each) running during the soak')
    ap.add_argument('--domain', type=int, default=int(os.environ.get('BENCH_ROS_DOMAIN_ID', 101)),
                    help='ROS_DOMAIN_ID of the graph runs (default 101, or $BENCH_ROS_DOMAIN_ID)')
    ap.add_argument('--out', default=None, help='markdown file to update (default BENCHMARKS.md at the project root)')
    ap.add_argument('--json', default=None, help='also write every figure as JSON here')
    ap.add_argument('--no-write', action='store_true', help='print only')
    ns = ap.parse_args(argv)
    if ns.quick:
        ns.embedded_duration, ns.lockstep_duration, ns.lockstep_repeats = 1.0, 2.0, 1
        ns.realtime_duration, ns.realtime_baseline_duration = 10.0, 5.0
    sections = [s.strip() for s in ns.sections.split(',') if s.strip()]
    unknown = set(sections) - {'embedded', 'ik', 'lockstep', 'realtime', 'soak'}
    if unknown:
        print(f'[bench] unknown sections {sorted(unknown)}', file=sys.stderr)
        return 2
    from .graph_spec import project_root
    out_md = ns.out or os.path.join(project_root(), 'BENCHMARKS.md')
    command = 'python -m finger_bringup.bench' + ('' if argv == [] else ' ' + ' '.join(argv))
    say = lambda m: print(m, flush=True)  # noqa: E731
    res: dict = {'machine': machine_info(), 'command': command}
    say(f'[bench] {res["machine"]["cores"]} cores, load average {res["machine"]["load_average"]}; sections {sections}')
    work = tempfile.mkdtemp(prefix='bench_')
    if 'embedded' in sections:
        say('[bench] 1. embedded runner ...')
        e = res['embedded'] = bench_embedded('contact_10k', ns.embedded_duration, 5 if not ns.quick else 2, say)
        say(f'  full stack {e["us_per_step"]} µs/step = {e["real_time_factor"]}× real time; '
            f'baseline bare MuJoCo {e["bare_mujoco_us_per_step"]} µs/step ({e["bare_mujoco_real_time_factor"]}×): '
            f'{e["cost_relative_to_bare"]}× its cost; split {e["split_us_per_step"]}')
    if 'ik' in sections:
        say('[bench] 2. IK ...')
        ik = res['ik'] = bench_ik(3 if not ns.quick else 1, say)
        for name, r in ik.items():
            say(f'  {name}: newton {r["newton"]["us_per_solve"]} µs vs baseline scipy {r["scipy"]["us_per_solve"]} µs '
                f'per solve = {r["speedup"]}× (residual max {r["newton"]["residual_max_m"]:.1e} / '
                f'{r["scipy"]["residual_max_m"]:.1e} m)')
    if 'lockstep' in sections:
        say('[bench] 3. graph lockstep (four nodes + recorder vs transport-only relays) ...')
        res['lockstep'] = bench_lockstep(ns.lockstep_duration, (2, 1), ns.lockstep_repeats, ns.domain, work, say)
    if 'realtime' in sections:
        say(f'[bench] 4./5. graph realtime {ns.realtime_duration} s (+ relays {ns.realtime_baseline_duration} s) ...')
        rt = res['realtime'] = bench_realtime(ns.realtime_duration, ns.realtime_baseline_duration, ns.domain, work, say)
        for name in ('graph', 'relay'):
            r = rt.get(name)
            if r and r.get('stats'):
                s = r['stats']
                say(f'  {name}: missed {s["missed_periods"]} of {s["periods"] + s["missed_periods"]} periods; '
                    f'start lateness p99 {s["start_lateness"]["p99_ms"]} ms; loop latency p50/p99 '
                    f'{s["loop_latency"]["p50_ms"]}/{s["loop_latency"]["p99_ms"]} ms; memory '
                    + ', '.join(f'{n} {m["peak_rss_mb"]} MB' for n, m in (r.get('memory') or {}).items()))
            elif r:
                say(f'  {name}: failed: {r.get("error", "")[-300:]}')
    if 'soak' in sections:
        say(f'[bench] soak: realtime {ns.soak_duration} s at real-time factor {ns.soak_real_time_factor} '
            f'with {ns.hog} CPU hog(s) ...')
        soak = res['soak'] = bench_soak(ns.soak_duration, ns.soak_real_time_factor, ns.hog, ns.domain, work, say)
        g, sm = soak['graph'], soak_summary(soak)
        for n, m in (g.get('rss_points') or {}).items():
            say(f'  {n}: RSS start {m["rss_start_mb"]} / mid {m["rss_mid_mb"]} / end {m["rss_end_mb"]} MB '
                f'(growth {m["growth_mb"]} MB = {m["growth_pct"]} %)')
        say(f'  missed periods {sm["missed_periods"]} of {(sm["periods"] or 0) + (sm["missed_periods"] or 0)}; '
            f'watchdog trips {g.get("watchdog_trips")}; bag complete: {sm["bag_complete"]} ({sm["bag_lost"]} lost); '
            f'no node grew > {SOAK_GROWTH_PCT:.0f} %: {sm["memory_ok"]}' + ('' if g.get('stats') else
                                                                            f'; FAILED: {g.get("error", "")[-300:]}'))
    regular = [x for x in sections if x != 'soak']
    if regular:
        say('[bench] targets:')
        for t, v, ok, note in targets(res):
            say(f'  [{"met" if ok else "NOT MET"}] {t}: {v} ({note})')
    if ns.json:
        with open(ns.json, 'w', encoding='utf-8') as fh:
            json.dump(res, fh, indent=1, default=str)
    if not ns.no_write:
        if regular:
            write_markdown(out_md, render(res, command))
        if 'soak' in sections:
            write_markdown(out_md, render_soak(res['soak'], res['machine'], command), SOAK_BEGIN, SOAK_END)
        say(f'[bench] wrote {out_md}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
