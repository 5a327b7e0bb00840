"""Base class of the three controller nodes: inputs matched by header stamp, one core call
per stamp, outputs stamped with the same step.

Every input message is converted to arrays (``finger_ros.conversions``, which refuses NaN,
Inf, wrong lengths and unknown names). When all inputs of a stamp are present the subclass's
``compute(ns, inputs)`` runs once and publishes. A rejected input is replaced by the node's
last good output for that stamp (a throttled warning names the topic), so the loop keeps
going and nothing downstream ever sees a bad value. Stale stamps (older than the newest
processed one) are dropped with a warning.

Spinning (:meth:`StageNode.spin`, used by ``finger_ros.node_main.run_node``): the loop inputs
are not dispatched by an executor (75-100 µs of executor overhead per message measured on
these machines, more than the control law itself) but by a :class:`TakeLoop`: one reused
wait set holding the input subscriptions, and after every wake-up each subscription's queue
is emptied with ``take_message``, as rclpy's own ``wait_for_message`` takes a message. The
executor still runs for everything else of the node (parameter services, the readiness
timer, ``/desired_wrench``) a few times a second and whenever the loop is idle.
"""
from __future__ import annotations

import gc
import math
import signal
import threading
import time
from typing import Any, Callable

from rclpy.callback_groups import CallbackGroup
from rclpy.executors import SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import uninstall_signal_handlers
from std_msgs.msg import String

from finger_core.errors import FingerError, InputError
from finger_ros.conversions import raw_stamp_ns
from finger_ros.qos import LATCHED_QOS, STATE_QOS
from finger_ros.stamps import stamp_to_ns


#: Transient-local topic on which each controller node announces (its node name, then the
#: matched subscriptions of each of its publishers: ``ready_announcement``) that every one of
#: its publishers and subscriptions is matched; the simulator starts lockstep once the nodes
#: it waits for have announced, so no message of the first step is lost.
READY_TOPIC = '/loop_ready'

#: Longest time (s) readiness waits, once every loop endpoint has one peer, for the peers
#: the ROS graph shows but the DDS endpoints have not matched yet (a peer that died without
#: leaving the graph would otherwise hold the start until its lease expires).
READY_SETTLE = 2.0

#: How long (s) a node keeps re-announcing its matched counts when they change.
ANNOUNCE_PERIOD = 30.0


def ready_announcement(node: Node) -> str:
    """``'<node name> <topic>=<matched subscriptions> ...'`` for every publisher of ``node``
    (ROS-internal and /loop_ready itself left out): the /loop_ready message."""
    parts = [node.get_name()]
    for pub in node.publishers:
        topic = pub.topic_name
        if topic in (READY_TOPIC, '/rosout', '/parameter_events'):
            continue
        parts.append(f'{topic}={pub.get_subscription_count()}')
    return ' '.join(parts)


def parse_announcement(text: str) -> tuple[str, dict[str, int]]:
    """(node name, {topic: matched subscriptions}) of a /loop_ready message (a bare name too)."""
    name, *rest = text.split()
    counts = {}
    for item in rest:
        topic, _, n = item.rpartition('=')
        if topic and n.isdigit():
            counts[topic] = int(n)
    return name, counts


def endpoints_complete(node: Node, pubs, subs) -> bool:
    """Every publisher matched with every subscription the ROS graph shows on its topic,
    and every subscription with every publisher."""
    try:
        return (all(p.get_subscription_count() >= len(node.get_subscriptions_info_by_topic(p.topic_name))
                    for p in pubs)
                and all(s.get_publisher_count() >= len(node.get_publishers_info_by_topic(s.topic_name))
                        for s in subs))
    except Exception:  # noqa: BLE001 - a graph query failing only skips the extra check
        return True


#: More completed steps than this in one take: a realtime node behind; compute the newest only.
BACKLOG_SKIP = 10

#: Longest wait (ns) of a loop for new data before it looks at every queue anyway: Fast DDS
#: wait sets were seen to leave a ready sample unreported (until the next one arrives).
LOOP_WAIT_NS = 2_000_000
#: How often (s) a loop lets the executor serve the node's other entities (parameter
#: services, timers, other subscriptions). One ``spin_once`` costs ~0.3 ms here even when
#: nothing is ready, so not more often than this while messages flow ...
HOUSEKEEPING_PERIOD = 0.1
#: ... and this often once nothing was taken for a while (start-up, between runs).
IDLE_HOUSEKEEPING_PERIOD = 0.05


#: Young-generation threshold of Python's cyclic garbage collector in a loop process.
GC_THRESHOLD = (20_000, 20, 20)


def tune_gc() -> None:
    """Garbage collector settings for a loop process: called once, after start-up.

    Everything allocated during start-up (rclpy, numpy, MuJoCo, the message modules: some
    10^5 objects) is moved to the permanent generation (``gc.freeze``), so that the
    collections triggered by the per-step allocations (messages, small arrays) no longer
    walk it: a full collection of that heap took tens of milliseconds, a latency spike in a
    1 kHz loop, and the collector was ~10 % of a node's CPU. Collection stays on (a cycle
    made by the loop is still freed), only less often.
    """
    gc.collect()
    gc.freeze()
    gc.set_threshold(*GC_THRESHOLD)


class StopSignals:
    """SIGINT/SIGTERM end a loop process in order, from its own thread.

    rclpy's handlers shut the context down from another thread while the loop may still be
    using it; closing the node then raced with that shutdown (``wait_for_all_acked`` and
    ``destroy_node`` were seen to crash with SIGSEGV). Here the handlers only set
    :attr:`requested`; the loop returns, the node is closed and destroyed, and the context is
    shut down afterwards by ``run_node``. Use as a context manager around the loop.
    """

    def __init__(self):
        self._event = threading.Event()
        self._old = {}

    @property
    def requested(self) -> bool:
        return self._event.is_set()

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            uninstall_signal_handlers()
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, lambda *_: self._event.set())
        return self

    def __exit__(self, *exc):
        for sig, handler in self._old.items():
            signal.signal(sig, handler)
        return False


class TakeLoopGroup(CallbackGroup):
    """Callback group of the subscriptions a :class:`TakeLoop` serves: the executor never
    waits on or takes them (``can_execute`` is False), so it cannot steal a loop message and
    its wait set stays small."""

    def can_execute(self, entity) -> bool:
        return False

    def beginning_execution(self, entity) -> bool:
        return False

    def ending_execution(self, entity) -> None:
        pass


class TakeLoop:
    """One reused rcl wait set over a node's loop subscriptions, taken without an executor.

    ``entries``: ``(subscription, handler)`` pairs; ``handler(msg)`` is called for every
    message taken, in arrival order per subscription. :meth:`wait` blocks until a
    subscription of ``wake`` (default: all of them) is ready or the timeout passes;
    :meth:`take_all` then empties every queue, whether or not the wait set reported it
    ready (Fast DDS can miss one). Waking only on the input that arrives last in a step
    saves a wake-up (a sleep and a context switch) per step for the others.
    """

    def __init__(self, node: Node, entries, wake=None):
        self._node = node
        self._subs = [sub for sub, _ in entries] if wake is None else list(wake)
        self._entries = [(sub.handle, sub.msg_type, sub.raw, handler) for sub, handler in entries]
        self._wait_set = _rclpy.WaitSet(len(self._subs), 0, 0, 0, 0, 0, node.context.handle)
        self.wakeups = 0
        self.taken = 0

    def wait(self, timeout_ns: int) -> None:
        ws = self._wait_set
        ws.clear_entities()
        for sub in self._subs:
            ws.add_subscription(sub.handle)
        ws.wait(timeout_ns)
        self.wakeups += 1

    def take_all(self) -> int:
        """Take every queued message of every subscription; returns how many."""
        n = 0
        for handle, msg_type, raw, handler in self._entries:
            while (taken := handle.take_message(msg_type, raw)) is not None:
                n += 1
                self.taken += 1
                handler(taken[0])
        return n

    def destroy(self) -> None:
        """Release the wait set before the node is destroyed."""
        ws, self._wait_set = self._wait_set, None
        if ws is not None:
            ws.clear_entities()
            ws.destroy_when_not_in_use()
        self._subs, self._entries = [], []


#: /loop_ready as the simulator reads it: transient-local like its writers, but a history of
#: 50 (depth 1 kept only the last of several announcements arriving between two spins).
READY_READER_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=50,
                              reliability=ReliabilityPolicy.RELIABLE,
                              durability=DurabilityPolicy.TRANSIENT_LOCAL)

class Histogram:
    """Durations (ns), fixed memory, O(1) add: 10 µs bins up to 10 ms, 1 ms bins up to 1 s,
    one overflow bin (a percentile that falls there is reported as the maximum)."""

    FINE_NS, FINE = 10_000, 1_000          # 0 .. 10 ms
    COARSE_NS, COARSE = 1_000_000, 990     # 10 ms .. 1 s

    def __init__(self):
        self.counts = [0] * (self.FINE + self.COARSE + 1)
        self.n = 0
        self.max_ns = 0
        self.sum_ns = 0

    def add(self, ns: int) -> None:
        if ns < 0:
            ns = 0
        if ns < 10_000_000:
            i = ns // 10_000
        else:
            i = 1_000 + (ns - 10_000_000) // 1_000_000
            if i > 1_990:
                i = 1_990
        self.counts[i] += 1
        self.n += 1
        self.sum_ns += ns
        if ns > self.max_ns:
            self.max_ns = ns

    def _upper_ns(self, i: int) -> int:
        if i < self.FINE:
            return (i + 1) * self.FINE_NS
        if i < self.FINE + self.COARSE:
            return self.FINE * self.FINE_NS + (i - self.FINE + 1) * self.COARSE_NS
        return self.max_ns

    def percentile(self, p: float) -> float | None:
        """Upper edge (ms) of the bin holding the p-th percentile; None if empty."""
        if not self.n:
            return None
        want = max(1, math.ceil(p / 100.0 * self.n))
        acc = 0
        for i, c in enumerate(self.counts):
            acc += c
            if acc >= want:
                return round(min(self._upper_ns(i), self.max_ns) / 1e6, 3)
        return round(self.max_ns / 1e6, 3)  # pragma: no cover

    def summary(self) -> dict:
        return {'n': self.n, 'p50_ms': self.percentile(50), 'p99_ms': self.percentile(99),
                'max_ms': round(self.max_ns / 1e6, 3),
                'mean_ms': round(self.sum_ns / self.n / 1e6, 4) if self.n else None}


class StageNode(Node):
    """Subclasses call ``add_input`` for each topic, then implement ``compute`` and ``hold``."""

    def __init__(self, name: str, **kwargs):
        super().__init__(name, **kwargs)
        self._inputs: list[str] = []
        self._n_inputs = 0
        self._pending: dict[int, dict[str, Any]] = {}
        self._bad: set[int] = set()
        self._last_ns = -1
        self._warn_t: dict[str, float] = {}
        self.processed = 0
        self.rejected = 0
        self.skipped = 0
        self.housekeeping_spins = 0
        self._actions: list = []
        self._batching = False
        self._subs = []
        self._wake = []
        self._handlers = []
        self._side = []             # (subscription, callback) taken with the loop inputs
        self._pubs = []
        self._ready = False
        self._announced = None
        self._matched_since = None
        self._loop_group = TakeLoopGroup()
        self._ready_pub = self.create_publisher(String, READY_TOPIC, LATCHED_QOS)
        self._ready_timer = self.create_timer(0.02, self._check_ready)

    def create_loop_publisher(self, msg_type, topic: str, qos=STATE_QOS):
        """A publisher on the control loop (readiness waits until it is matched)."""
        pub = self.create_publisher(msg_type, topic, qos)
        self._pubs.append(pub)
        return pub

    def _check_ready(self):
        """Announce readiness once every loop endpoint of this node is matched: at least one
        peer each, and (for up to ``READY_SETTLE`` s more) every peer the ROS graph already
        shows on the topic, writer side included (a reader sees a writer before the writer
        has matched it; a sample published in between is not sent to that reader).

        The announcement (:func:`ready_announcement`) carries how many subscriptions each
        publisher of the node has matched, and is repeated whenever that changes, so the
        simulator can also wait for subscribers this node has not discovered yet."""
        if not (all(s.get_publisher_count() >= 1 for s in self._subs) and
                all(p.get_subscription_count() >= 1 for p in self._pubs)):
            return
        now = time.monotonic()
        if self._matched_since is None:
            self._matched_since = now
        if not self._ready and now - self._matched_since < READY_SETTLE and \
                not endpoints_complete(self, self._pubs, self._subs):
            return
        text = ready_announcement(self)
        if text != self._announced:
            self._ready_pub.publish(String(data=text))
            self._announced = text
            if not self._ready:
                self.get_logger().info('all loop topics matched: ready')
        self._ready = True
        if now - self._matched_since > ANNOUNCE_PERIOD:
            self._ready_timer.cancel()

    def add_input(self, msg_type, topic: str, convert: Callable[[Any, str], Any], qos=STATE_QOS,
                  wake: bool = True, raw: bool = False):
        """A loop input. ``wake=False``: its messages never wake the loop by themselves (they
        are taken with the others): for an input that always arrives before another one of
        the same step, e.g. /joint_states before the /joint_reference computed from it.

        ``raw=True``: the subscription takes the serialized message (no deserialization into
        a Python message, ~10 µs less per message); ``convert(data, topic)`` then gets the
        CDR bytes (``finger_ros.cdr``, ``finger_ros.conversions.joint_state_converter``) and
        the stamp is read from them."""
        self._inputs.append(topic)
        self._n_inputs = len(self._inputs)
        first = len(self._inputs) == 1
        store = self._store

        if raw:
            def callback(data, _topic=topic):
                store(_topic, raw_stamp_ns(data, msg_type), data, convert, first)
        else:
            def callback(msg, _topic=topic):
                store(_topic, stamp_to_ns(msg.header.stamp), msg, convert, first)

        sub = self.create_subscription(msg_type, topic, callback, qos,
                                       callback_group=self._loop_group, raw=raw)
        self._subs.append(sub)
        self._handlers.append(callback)
        if wake:
            self._wake.append(sub)
        return sub

    def add_side_input(self, msg_type, topic: str, callback: Callable[[Any], None], qos):
        """A subscription taken by the loop with its inputs, before them, but neither matched
        by stamp nor waking the loop nor awaited for readiness: for a low-rate status the
        next ``compute`` must already see (e.g. the simulator's ``command_hold``)."""
        sub = self.create_subscription(msg_type, topic, callback, qos,
                                       callback_group=self._loop_group)
        self._side.append((sub, callback))
        return sub

    def warn_throttled(self, key: str, text: str, period: float = 1.0):
        now = time.monotonic()
        if now - self._warn_t.get(key, -1e9) >= period:
            self._warn_t[key] = now
            self.get_logger().warn(text)

    def _on_input(self, topic: str, msg, convert, first: bool = False):
        """Store one (deserialized) input message: see :meth:`_store`."""
        stamp = msg.header.stamp
        self._store(topic, stamp.sec * 1_000_000_000 + stamp.nanosec, msg, convert, first)

    def _store(self, topic: str, ns: int, msg, convert, first: bool = False):
        """Store one input stamped ``ns``; a completed stamp (or a re-sent one) becomes an
        action that :meth:`_run_actions` executes: at once, or after the whole batch of a
        take."""
        if ns <= self._last_ns:
            if ns == self._last_ns and first:
                # the simulator re-sent a state whose result got lost: send the result again
                self.warn_throttled('resend', f'{topic}: step {ns} ns again; re-sending its output')
                self._actions.append((ns, None, True))
            else:
                self.warn_throttled(f'stale{topic}', f'{topic}: stale stamp {ns} ns (already at '
                                    f'{self._last_ns} ns); dropped')
        else:
            slot = self._pending.get(ns)
            if slot is None:
                slot = self._pending[ns] = {}
            try:
                slot[topic] = convert(msg, topic)
            except InputError as exc:
                self.rejected += 1
                self.warn_throttled(f'bad{topic}', f'rejected input: {exc}; holding the last good output')
                slot[topic] = None
                self._bad.add(ns)
            if len(slot) == self._n_inputs:
                pending = self._pending
                del pending[ns]
                bad = False
                if self._bad:
                    bad = ns in self._bad
                    self._bad.discard(ns)
                # everything older than this stamp can no longer complete
                if pending:
                    for old in [k for k in pending if k < ns]:
                        del pending[old]
                        self._bad.discard(old)
                self._last_ns = ns
                self._actions.append((ns, slot, bad))
        if not self._batching:
            self._run_actions()

    def _run_actions(self):
        """Compute (or hold) each completed stamp, in order. More than ``BACKLOG_SKIP`` of
        them in one batch cannot happen in lockstep (at most D <= 10 steps are in flight):
        that is a realtime node that fell behind, and only the newest is computed; the
        skipped ones are counted (``skipped``), so the loop's latency stays bounded."""
        actions = self._actions
        if not actions:
            return
        self._actions = []
        if len(actions) > BACKLOG_SKIP:
            self.skipped += len(actions) - 1
            self.warn_throttled('backlog', f'{len(actions)} steps queued: computing only the newest '
                                f'({self.skipped} skipped so far)')
            actions = actions[-1:]
        for ns, slot, bad in actions:
            if bad or slot is None:
                self.hold(ns)
                continue
            try:
                self.compute(ns, slot)
                self.processed += 1
            except FingerError as exc:
                self.rejected += 1
                self.warn_throttled('compute', f'core refused the input at {ns} ns: {exc}; holding')
                self.hold(ns)

    def spin(self):
        """Serve the loop inputs through a :class:`TakeLoop` until SIGINT/SIGTERM (see module)."""
        executor = SingleThreadedExecutor(context=self.context)
        executor.add_node(self)
        loop = TakeLoop(self, self._side + list(zip(self._subs, self._handlers)),
                        wake=self._wake or self._subs)
        self._loop = loop
        tune_gc()
        last_housekeeping = last_taken = 0.0
        with StopSignals() as stop:
            try:
                while not stop.requested and self.context.ok():
                    loop.wait(LOOP_WAIT_NS)
                    now = time.monotonic()
                    self._batching = True
                    try:
                        got = loop.take_all()
                    finally:
                        self._batching = False
                    self._run_actions()
                    if got:
                        last_taken = now
                    if now - last_housekeeping >= (IDLE_HOUSEKEEPING_PERIOD
                                                   if now - last_taken > 0.02 else HOUSEKEEPING_PERIOD):
                        # parameters, the readiness timer, /desired_wrench, ...
                        last_housekeeping = now
                        self.housekeeping_spins += 1
                        executor.spin_once(timeout_sec=0)
            finally:
                loop.destroy()
                executor.remove_node(self)

    def close(self):
        """Let reliable subscribers receive what was published before the process ends."""
        from rclpy.duration import Duration
        for pub in list(self.publishers):
            if not self.context.ok():
                break
            try:
                pub.wait_for_all_acked(Duration(seconds=1.0))
            except Exception:  # context already shut down
                break
        loop = getattr(self, '_loop', None)
        extra = (f', {loop.taken} messages taken in {loop.wakeups} wake-ups, '
                 f'{self.housekeeping_spins} executor turns') if loop else ''
        self.get_logger().info(f'closing: {self.processed} steps computed, '
                               f'{self.rejected} inputs rejected, {self.skipped} skipped{extra}')

    def compute(self, ns: int, inputs: dict[str, Any]) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def hold(self, ns: int) -> None:  # pragma: no cover - abstract
        """Publish the last good output again, stamped ``ns``."""
        raise NotImplementedError
