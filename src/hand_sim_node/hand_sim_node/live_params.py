"""Run-time parameter changes of the simulator node (ROS-free; issue 14 item 4).

Every parameter is either applied at run time or refused with the reason:

* the node's own (``SimNodeParams``): those in :data:`READ_ONLY` are fixed at start and
  refused; the others (``watchdog.*``, ``stall_timeout``, ``duration``, ``command_window``,
  ``command_publisher``, ``foreign_publishers``, ``shutdown_timeout``) apply at once;
* the physics (``SimConfig``): handed to ``FingerSimulator.reconfigure(new)``, which applies
  what it can change while running and raises ``ConfigError(key, reason)`` for the rest
  (``physics.control_dt``, ``model_file``, ...). A simulator without ``reconfigure``
  refuses every change.

A refusal is a ``ConfigError``; ``finger_ros.params.DataclassParameters`` turns it into an
unsuccessful ``SetParametersResult`` with ``key: reason`` (what ``ros2 param set`` prints).
"""
from __future__ import annotations

import dataclasses

from finger_core.errors import ConfigError

#: Node parameters fixed at start.
READ_ONLY = ('mode', 'lockstep_delay', 'real_time_factor', 'expected_state_subscribers',
             'wait_for_nodes', 'start_timeout')
FIXED = 'read-only while the node runs (fixed at start); restart the node to change it'


def leaves(obj, prefix: str = '') -> dict:
    """{dotted name: value} of a (nested) parameter dataclass instance."""
    out = {}
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        name = f'{prefix}{f.name}'
        out.update(leaves(v, name + '.') if dataclasses.is_dataclass(v) else {name: v})
    return out


def changed_keys(old, new) -> list[str]:
    """Dotted names of the leaves that differ between two instances of one dataclass."""
    a, b = leaves(old), leaves(new)
    return [k for k in a if a[k] != b[k]]


def check_node_change(old, new) -> list[str]:
    """The changed node parameters; ConfigError for the first read-only one."""
    keys = changed_keys(old, new)
    for key in keys:
        if key in READ_ONLY:
            raise ConfigError(key, FIXED)
    return keys


def apply_sim_change(sim, old, new) -> list[str]:
    """Hand a physics change to ``sim.reconfigure(new)``; returns the changed keys.
    ConfigError (from the simulator, or here if it has no ``reconfigure``) refuses it."""
    keys = changed_keys(old, new)
    if not keys:
        return keys
    reconfigure = getattr(sim, 'reconfigure', None)
    if reconfigure is None:
        raise ConfigError(keys[0], 'this simulator cannot change its configuration while running; '
                                   'restart the node to change it')
    reconfigure(new)
    return keys
