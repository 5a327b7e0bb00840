"""The simulator node's ``/diagnostics``: every DiagnosticArray it publishes is built here.

Statuses are named ``hand_sim_node: <what>`` with hardware id ``tendon_finger`` and stamped
with the sim time of the newest state (``stamp()``). Values come as a mapping; nested
mappings are flattened to dotted keys (``loop_latency.p99_ms``).
"""
from __future__ import annotations

from typing import Callable, Mapping

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR
HARDWARE_ID = 'tendon_finger'
PREFIX = 'hand_sim_node: '


def key_values(values: Mapping | None, prefix: str = '') -> list[KeyValue]:
    """KeyValue list of ``values`` (sorted keys; nested mappings as ``outer.inner``)."""
    out = []
    for key, v in sorted((values or {}).items()):
        name = f'{prefix}{key}'
        if isinstance(v, Mapping):
            out += key_values(v, f'{name}.')
        else:
            out.append(KeyValue(key=name, value=str(v)))
    return out


def status(level, what: str, message: str, values: Mapping | None = None) -> DiagnosticStatus:
    """One status ``hand_sim_node: <what>``."""
    return DiagnosticStatus(level=level, name=PREFIX + what, message=message,
                            hardware_id=HARDWARE_ID, values=key_values(values))


class Diagnostics:
    """Publishes statuses on ``publisher`` as one DiagnosticArray stamped ``stamp()``."""

    def __init__(self, publisher, stamp: Callable[[], object]):
        self._pub = publisher
        self._stamp = stamp

    def publish(self, level, what: str, message: str, values: Mapping | None = None) -> bool:
        """Publish one status; False if the context is already shut down."""
        arr = DiagnosticArray()
        arr.header.stamp = self._stamp()
        arr.status = [status(level, what, message, values)]
        try:
            self._pub.publish(arr)
        except Exception:  # noqa: BLE001 - context shutting down: nothing more to deliver
            return False
        return True
