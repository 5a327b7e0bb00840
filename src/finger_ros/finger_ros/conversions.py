"""Messages <-> arrays. Every conversion from a message validates it and raises
``finger_core.errors.InputError`` with the topic's name on NaN/Inf, wrong length or names."""
from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import PointStamped, WrenchStamped
from sensor_msgs.msg import JointState

from finger_core.errors import InputError
from finger_core.validation import finite_array
from finger_ros.stamps import stamp_to_ns


_isfinite = math.isfinite


def _finite(values, topic: str, what: str) -> np.ndarray:
    """``values`` as a finite float64 array, InputError naming the topic and the field."""
    return finite_array(values, None, f'{topic}: {what}')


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


# ---------------------------------------------------------------------------------------
# Serialized (raw) messages: the loop's fast path (finger_ros.cdr). Same values, same
# refusals and error texts: whatever the fast reader does not accept is deserialized and
# goes through the functions above.

def _deserialize(data: bytes, msg_type, topic: str):
    from rclpy.serialization import deserialize_message
    try:
        return deserialize_message(data, msg_type)
    except Exception as exc:  # noqa: BLE001 - a malformed payload is a bad input
        raise InputError(f'{topic}: cannot deserialize the message: {exc}') from None


def raw_stamp_ns(data: bytes, msg_type) -> int:
    """Header stamp (ns) of a serialized stamped message: read from the CDR bytes
    (``finger_ros.cdr.stamp_ns``) or, when they are not little-endian CDR, by rclpy."""
    from finger_ros.cdr import stamp_ns
    ns = stamp_ns(data)
    if ns is None:
        from rclpy.serialization import deserialize_message
        ns = stamp_to_ns(deserialize_message(data, msg_type).header.stamp)
    return ns


def joint_state_converter(names: tuple[str, ...], fields: tuple[str, ...] = ('position',),
                          required: tuple[str, ...] = ('position',)):
    """``convert(data, topic) -> [array per field]`` for serialized JointStates: the arrays
    ``named_arrays(msg, names, topic, fields, required)`` gives (the same values, the same
    InputError), read without deserializing when the message has exactly ``names``."""
    from sensor_msgs.msg import JointState

    from finger_ros.cdr import JointStateReader
    reader = JointStateReader(names, required=required, check=fields)
    all_fields = ('position', 'velocity', 'effort')
    idx = tuple(2 + all_fields.index(f) for f in fields)
    n = len(names)
    array, zeros = np.array, np.zeros

    def convert(data: bytes, topic: str):
        r = reader.read(data)
        if r is not None:
            return [array(r[i], dtype=float) if r[i] else zeros(n) for i in idx]
        a = named_arrays(_deserialize(data, JointState, topic), names, topic, fields, required)
        return [a[f] for f in fields]

    return convert


def stamped_converter(msg_type, n: int, frames: tuple[str, ...], fast, slow):
    """``convert(data, topic)`` for a serialized Header + ``n`` float64 message
    (PointStamped n=3, WrenchStamped n=6): ``fast(values tuple)`` when the frame is one of
    ``frames`` and every value is finite, else ``slow(msg, topic)`` of the deserialized
    message (which validates and raises; it must give what ``fast`` gives otherwise)."""
    from finger_ros.cdr import StampedDoublesReader
    read = StampedDoublesReader(n).read
    ok = frozenset(f.encode() for f in frames)

    def convert(data: bytes, topic: str):
        r = read(data)
        if r is not None and r[1] in ok:
            return fast(r[2])
        return slow(_deserialize(data, msg_type, topic), topic)

    return convert


def raw_publish(publisher):
    """``publish(data: bytes)`` of an rclpy publisher, without the type check and the
    wrapper of ``Publisher.publish`` (the serialized message goes straight to rcl)."""
    return publisher.handle.publish_raw
