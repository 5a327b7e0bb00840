"""Messages <-> arrays. Every conversion from a message validates it and raises
``finger_core.errors.InputError`` with the topic's name on NaN/Inf, wrong length or names."""
from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import PointStamped, WrenchStamped
from sensor_msgs.msg import JointState

from finger_core.errors import InputError


def _finite(values, topic: str, what: str) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise InputError(f'{topic}: {what} contains NaN or Inf: {arr.tolist()}')
    return arr


def named_arrays(msg: JointState, names: tuple[str, ...], topic: str,
                 fields: tuple[str, ...] = ('position', 'velocity', 'effort'),
                 required: tuple[str, ...] = ('position',)) -> dict[str, np.ndarray]:
    """Arrays of a JointState in the order ``names``; unknown/missing names are refused.

    Fields in ``required`` must have one entry per name; optional fields may be empty
    (returned as zeros) but, if present, must have the right length too.
    """
    got = tuple(msg.name)
    if got != names:
        if sorted(got) != sorted(names):
            missing = sorted(set(names) - set(got))
            unknown = sorted(set(got) - set(names))
            raise InputError(f'{topic}: names {list(got)} do not match {list(names)}'
                             f' (missing {missing}, unknown {unknown})')
        order = [got.index(n) for n in names]
    else:
        order = None
    out = {}
    n = len(names)
    for f in fields:
        vals = getattr(msg, f)
        if len(vals) == 0 and f not in required:
            out[f] = np.zeros(n)
            continue
        if len(vals) != len(got):
            raise InputError(f'{topic}: {f} has {len(vals)} entries for {len(got)} names')
        arr = _finite(vals, topic, f)
        out[f] = arr[order] if order is not None else arr
    return out


def fill_joint_state(msg: JointState, names, position, velocity=None, effort=None) -> JointState:
    msg.name = list(names)
    msg.position = [float(v) for v in position]
    msg.velocity = [] if velocity is None else [float(v) for v in velocity]
    msg.effort = [] if effort is None else [float(v) for v in effort]
    return msg


def wrench_to_array(msg: WrenchStamped, topic: str) -> np.ndarray:
    """(6,) [Fx, Fy, Fz, Tx, Ty, Tz] from a WrenchStamped, validated."""
    f, t = msg.wrench.force, msg.wrench.torque
    return _finite([f.x, f.y, f.z, t.x, t.y, t.z], topic, 'wrench')


def fill_wrench(msg: WrenchStamped, w) -> WrenchStamped:
    f, t = msg.wrench.force, msg.wrench.torque
    f.x, f.y, f.z, t.x, t.y, t.z = (float(v) for v in w)
    return msg


def point_to_array(msg: PointStamped, topic: str) -> np.ndarray:
    p = msg.point
    return _finite([p.x, p.y, p.z], topic, 'point')


def fill_point(msg: PointStamped, p) -> PointStamped:
    msg.point.x, msg.point.y, msg.point.z = (float(v) for v in p)
    return msg


def all_finite(values) -> bool:
    return all(math.isfinite(float(v)) for v in values)
