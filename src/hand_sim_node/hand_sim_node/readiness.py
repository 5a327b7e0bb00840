"""When the simulator node may start its loop: the graph's start condition.

Own endpoints matched, and every node of ``wait_for_nodes`` announced on ``/loop_ready``
that all of its loop endpoints are matched; then, for at most ``_PEERS_SETTLE`` s, until
every state publisher has matched every subscription the ROS graph shows, and every
controller's announced matches cover the subscribers this node sees on the controller's
topics (a late match loses a subscriber's first steps).
"""
from __future__ import annotations

import time

import rclpy
from std_msgs.msg import String

from finger_ros.readiness import READY_READER_QOS, READY_TOPIC, endpoints_complete, parse_announcement

#: Seconds the start condition must hold before the loop starts.
_GRAPH_SETTLE = 0.5
#: Longest wait (s) for peers' matches the ROS graph promises (a dead process's endpoints can
#: stay in the graph until its lease expires: then start anyway, with a warning).
_PEERS_SETTLE = 10.0


class LoopReadiness:
    """``wait(executor, params, stop)`` blocks until the graph is up (True) or the start
    timeout passes / a stop is requested (False). ``state_pubs[0]`` is ``/joint_states``."""

    def __init__(self, node, state_pubs, cmd_sub):
        self._node = node
        self._pubs = tuple(state_pubs)
        self._cmd = cmd_sub
        self._ready_nodes: set[str] = set()
        self._announced: dict[str, dict[str, int]] = {}
        self._matched_since = None
        node.create_subscription(String, READY_TOPIC, self._on_ready, READY_READER_QOS)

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
                    seen = len(self._node.get_subscriptions_info_by_topic(topic))
                    if n < seen:
                        out.append(f'{name} {topic} {n}/{seen}')
        except Exception:  # noqa: BLE001 - a graph query failing only skips this check
            return []
        return out

    def ready(self, p) -> bool:
        """The start condition (module docstring) for the node parameters ``p``."""
        if not (self._pubs[0].get_subscription_count() >= p.expected_state_subscribers
                and self._cmd.get_publisher_count() >= 1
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
        own = endpoints_complete(self._node, self._pubs, (self._cmd,))
        peers = self._unmatched_peers()
        if own and not peers:
            return True
        if waited >= _PEERS_SETTLE:
            self._node.get_logger().warn(
                f'starting after {_PEERS_SETTLE} s although not every subscriber is matched yet '
                f'(own endpoints complete: {own}; unmatched: {peers}): they may miss the first steps')
            return True
        return False

    def _describe(self, p) -> str:
        return (f'/joint_states has {self._pubs[0].get_subscription_count()} of '
                f'{p.expected_state_subscribers} subscribers, /tendon_commands '
                f'{self._cmd.get_publisher_count()} publishers, ready nodes '
                f'{sorted(self._ready_nodes)} of {list(p.wait_for_nodes)}')

    def wait(self, executor, p, stop) -> bool:
        node = self._node
        start = time.monotonic()
        deadline = start + p.start_timeout
        next_note = start + 10.0
        while rclpy.ok(context=node.context) and not stop.requested and not self.ready(p):
            now = time.monotonic()
            if now > deadline:
                node.get_logger().error(f'graph not up after {p.start_timeout} s: {self._describe(p)}')
                return False
            if now > next_note:
                node.get_logger().info(f'waiting for the graph: {self._describe(p)}')
                next_note = now + 10.0
            executor.spin_once(timeout_sec=0.05)
        return not stop.requested and rclpy.ok(context=node.context)
