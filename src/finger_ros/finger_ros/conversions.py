"""Messages <-> arrays. Every conversion from a message validates it and raises
``finger_core.errors.InputError`` with the topic's name on NaN/Inf, wrong length or names."""
from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import PointStamped, WrenchStamped
from sensor_msgs.msg import JointState

from finger_core.errors import InputError


_isfinite = math.isfinite


def _finite(values, topic: str, what: str) -> np.ndarray:
    # math.isfinite over the few values of a message beats np.isfinite + np.all on them
    for v in values:
        if not _isfinite(v):
            arr = np.asarray(values, dtype=float)
            raise InputError(f'{topic}: {what} contains NaN or Inf: {arr.tolist()}')
    return np.array(values, dtype=float)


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
    n_got = len(got)
    for f in fields:
        vals = getattr(msg, f)
        if len(vals) == 0 and f not in required:
            out[f] = np.zeros(n)
            continue
        if len(vals) != n_got:
            raise InputError(f'{topic}: {f} has {len(vals)} entries for {n_got} names')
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


def force_to_array(msg: WrenchStamped, topic: str) -> np.ndarray:
    """(3,) [Fx, Fy, Fz] of a WrenchStamped, the whole wrench validated (= wrench_to_array[:3])."""
    f, t = msg.wrench.force, msg.wrench.torque
    fx, fy, fz = f.x, f.y, f.z
    if not (_isfinite(fx) and _isfinite(fy) and _isfinite(fz) and _isfinite(t.x)
            and _isfinite(t.y) and _isfinite(t.z)):
        _finite([fx, fy, fz, t.x, t.y, t.z], topic, 'wrench')
    return np.array((fx, fy, fz))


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
