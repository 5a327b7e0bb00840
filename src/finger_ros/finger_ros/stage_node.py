"""Base class of the three controller nodes: inputs matched by header stamp, one core call
per stamp, outputs stamped with the same step.

Every input message is converted to arrays (``finger_ros.conversions``, which refuses NaN,
Inf, wrong lengths and unknown names). When all inputs of a stamp are present the subclass's
``compute(ns, inputs)`` runs once and publishes. A rejected input is replaced by the node's
last good output for that stamp (a throttled warning names the topic), so the loop keeps
going and nothing downstream ever sees a bad value. Stale stamps (older than the newest
processed one) are dropped with a warning.
"""
from __future__ import annotations

import time
from typing import Any, Callable

from rclpy.node import Node
from std_msgs.msg import String

from finger_core.errors import FingerError, InputError
from finger_ros.qos import LATCHED_QOS, STATE_QOS
from finger_ros.stamps import stamp_to_ns

#: Transient-local topic on which each controller node announces (its node name) that every
#: one of its publishers and subscriptions is matched; the simulator starts lockstep once the
#: nodes it waits for have announced, so no message of the first step is lost.
READY_TOPIC = '/loop_ready'


class StageNode(Node):
    """Subclasses call ``add_input`` for each topic, then implement ``compute`` and ``hold``."""

    def __init__(self, name: str, **kwargs):
        super().__init__(name, **kwargs)
        self._inputs: list[str] = []
        self._pending: dict[int, dict[str, Any]] = {}
        self._bad: set[int] = set()
        self._last_ns = -1
        self._warn_t: dict[str, float] = {}
        self.processed = 0
        self.rejected = 0
        self._subs = []
        self._pubs = []
        self._ready_pub = self.create_publisher(String, READY_TOPIC, LATCHED_QOS)
        self._ready_timer = self.create_timer(0.02, self._check_ready)

    def create_loop_publisher(self, msg_type, topic: str, qos=STATE_QOS):
        """A publisher on the control loop (readiness waits until it is matched)."""
        pub = self.create_publisher(msg_type, topic, qos)
        self._pubs.append(pub)
        return pub

    def _check_ready(self):
        """Announce readiness once every loop endpoint of this node is matched."""
        if all(s.get_publisher_count() >= 1 for s in self._subs) and \
                all(p.get_subscription_count() >= 1 for p in self._pubs):
            self._ready_pub.publish(String(data=self.get_name()))
            self.get_logger().info('all loop topics matched: ready')
            self._ready_timer.cancel()

    def add_input(self, msg_type, topic: str, convert: Callable[[Any, str], Any], qos=STATE_QOS):
        self._inputs.append(topic)

        def callback(msg, _topic=topic):
            self._on_input(_topic, msg, convert)

        sub = self.create_subscription(msg_type, topic, callback, qos)
        self._subs.append(sub)
        return sub

    def warn_throttled(self, key: str, text: str, period: float = 1.0):
        now = time.monotonic()
        if now - self._warn_t.get(key, -1e9) >= period:
            self._warn_t[key] = now
            self.get_logger().warn(text)

    def _on_input(self, topic: str, msg, convert):
        ns = stamp_to_ns(msg.header.stamp)
        if ns == self._last_ns and topic == self._inputs[0]:
            # the simulator re-sent a state whose result got lost: send the result again
            self.warn_throttled('resend', f'{topic}: step {ns} ns again; re-sending its output')
            self.hold(ns)
            return
        if ns <= self._last_ns:
            self.warn_throttled(f'stale{topic}', f'{topic}: stale stamp {ns} ns (already at '
                                f'{self._last_ns} ns); dropped')
            return
        slot = self._pending.setdefault(ns, {})
        try:
            slot[topic] = convert(msg, topic)
        except InputError as exc:
            self.rejected += 1
            self.warn_throttled(f'bad{topic}', f'rejected input: {exc}; holding the last good output')
            slot[topic] = None
            self._bad.add(ns)
        if len(slot) == len(self._inputs):
            del self._pending[ns]
            bad = ns in self._bad
            self._bad.discard(ns)
            # everything older than this stamp can no longer complete
            for old in [k for k in self._pending if k < ns]:
                del self._pending[old]
                self._bad.discard(old)
            self._last_ns = ns
            if bad:
                self.hold(ns)
                return
            try:
                self.compute(ns, slot)
                self.processed += 1
            except FingerError as exc:
                self.rejected += 1
                self.warn_throttled('compute', f'core refused the input at {ns} ns: {exc}; holding')
                self.hold(ns)

    def close(self):
        """Let reliable subscribers receive what was published before the process ends."""
        from rclpy.duration import Duration
        for pub in list(self.publishers):
            try:
                pub.wait_for_all_acked(Duration(seconds=1.0))
            except Exception:  # context already shut down
                break
        self.get_logger().info(f'closing: {self.processed} steps computed, {self.rejected} inputs rejected')

    def compute(self, ns: int, inputs: dict[str, Any]) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def hold(self, ns: int) -> None:  # pragma: no cover - abstract
        """Publish the last good output again, stamped ``ns``."""
        raise NotImplementedError
