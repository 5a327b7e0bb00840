"""finger_ros.cdr: the hand-packed loop messages are the bytes rclpy serializes (every byte
but the padding, which rclpy leaves uninitialized) and the readers give the values back bit
for bit, or None (the slow, validating path) for anything unusual."""
import math
import random
import struct

import pytest
from geometry_msgs.msg import PointStamped, PoseStamped, WrenchStamped
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from finger_core.geometry import JOINT_NAMES, TENDON_NAMES
from finger_ros import cdr


def bits(values):
    return [struct.pack('<d', float(v)) for v in values]


def assert_same_bytes(mine: bytes, msg):
    """mine is rclpy's serialization of msg but for padding (zeros in mine; rclpy leaves
    it uninitialized) and for the few trailing bytes of serialize_message's over-estimated
    size (rmw_fastrtps publishes the content only, as mine)."""
    ref = serialize_message(msg)
    assert 0 <= len(ref) - len(mine) < 16
    back = deserialize_message(mine, type(msg))
    assert repr(back) == repr(msg)
    # a non-zero byte of mine must be rclpy's; a zero byte of mine that rclpy has non-zero
    # must be padding: zeroing it in rclpy's bytes leaves the message unchanged
    for i, (m, a) in enumerate(zip(mine, ref)):
        if m != a:
            assert m == 0, f'byte {i}: {m} != {a}'
            changed = bytearray(ref)
            changed[i] = 0
            assert repr(deserialize_message(bytes(changed), type(msg))) == repr(msg), f'byte {i}'


def rand_values(rng, n):
    return [rng.choice([0.0, -0.0, 1e-300, -1e300, 5e-324]) if rng.random() < 0.2
            else rng.uniform(-10, 10) for _ in range(n)]


@pytest.mark.parametrize('frame_id', ['', 'finger_base', 'abc', 'abcd'])
@pytest.mark.parametrize('names', [JOINT_NAMES, TENDON_NAMES, ('a',), ('fd_x', 'e_y', 'kp_zz'), ()])
@pytest.mark.parametrize('sizes', [(1, 0, 0), (1, 1, 1), (1, 0, 1), (0, 1, 0), (0, 0, 0), (1, 1, 0)])
def test_joint_state_writer_matches_rclpy(frame_id, names, sizes):
    rng = random.Random(hash((frame_id, names, sizes)) & 0xffff)
    n = len(names)
    sizes = tuple(n * s for s in sizes)
    w = cdr.JointStateWriter(frame_id, names, sizes)
    for _ in range(5):
        sec, nsec = rng.randrange(0, 2**31), rng.randrange(0, 10**9)
        fields = [rand_values(rng, s) for s in sizes]
        m = JointState()
        m.header.stamp.sec, m.header.stamp.nanosec = sec, nsec
        m.header.frame_id = frame_id
        m.name = list(names)
        m.position, m.velocity, m.effort = fields
        mine = w.pack(sec, nsec, *fields)
        assert_same_bytes(mine, m)
        back = deserialize_message(mine, JointState)
        for got, want in zip((back.position, back.velocity, back.effort), fields):
            assert bits(got) == bits(want)
        r = cdr.JointStateReader(names, required=()).read(mine)
        assert r is not None
        ns, frame, *vals = r
        assert ns == sec * 10**9 + nsec and frame == frame_id.encode()
        for got, want in zip(vals, fields):
            assert bits(got) == bits(want)


@pytest.mark.parametrize('msg_type, n, frame_id', [(PointStamped, 3, 'finger_base'),
                                                    (WrenchStamped, 6, 'finger_base'),
                                                    (PoseStamped, 7, 'finger_base'),
                                                    (PointStamped, 3, ''), (PointStamped, 3, 'world1')])
def test_stamped_doubles_writer_matches_rclpy(msg_type, n, frame_id):
    rng = random.Random(n)
    w = cdr.StampedDoublesWriter(frame_id, n)
    for _ in range(5):
        sec, nsec = rng.randrange(0, 2**31), rng.randrange(0, 10**9)
        v = rand_values(rng, n)
        m = msg_type()
        m.header.stamp.sec, m.header.stamp.nanosec = sec, nsec
        m.header.frame_id = frame_id
        if msg_type is PointStamped:
            m.point.x, m.point.y, m.point.z = v
        elif msg_type is WrenchStamped:
            f, t = m.wrench.force, m.wrench.torque
            f.x, f.y, f.z, t.x, t.y, t.z = v
        else:
            p, q = m.pose.position, m.pose.orientation
            p.x, p.y, p.z, q.x, q.y, q.z, q.w = v
        mine = w.pack(sec, nsec, *v)
        assert_same_bytes(mine, m)
        ns, frame, vals = cdr.StampedDoublesReader(n).read(mine)
        assert ns == sec * 10**9 + nsec and frame == frame_id.encode() and bits(vals) == bits(v)
        # and the reader reads rclpy's own bytes the same way
        assert cdr.StampedDoublesReader(n).read(serialize_message(m))[2] == tuple(vals)


def test_clock_writer_matches_rclpy():
    w = cdr.StampedDoublesWriter(None, 0)
    c = Clock()
    c.clock.sec, c.clock.nanosec = 1234, 999_999_999
    assert w.pack(1234, 999_999_999) == serialize_message(c)[:12]


def test_readers_refuse_what_is_off_the_fast_path():
    m = JointState()
    m.header.frame_id = 'finger_base'
    m.name = list(JOINT_NAMES)
    m.position = [1.0, 2.0, 3.0, 4.0]
    m.velocity = [0.0] * 4
    r = cdr.JointStateReader(JOINT_NAMES, required=('position', 'velocity'))
    assert r.read(serialize_message(m))[2] == (1.0, 2.0, 3.0, 4.0)
    for change in (lambda m: setattr(m, 'name', list(JOINT_NAMES[::-1])),
                   lambda m: setattr(m, 'name', list(JOINT_NAMES[:3]) + ['bogus']),
                   lambda m: setattr(m, 'position', [1.0, 2.0, math.nan, 4.0]),
                   lambda m: setattr(m, 'velocity', [0.0, math.inf, 0.0, 0.0]),
                   lambda m: setattr(m, 'velocity', []),
                   lambda m: setattr(m, 'position', [1.0, 2.0, 3.0]),
                   lambda m: setattr(m, 'effort', [1.0])):
        bad = JointState()
        bad.header.frame_id, bad.name = m.header.frame_id, list(m.name)
        bad.position, bad.velocity = list(m.position), list(m.velocity)
        change(bad)
        assert r.read(serialize_message(bad)) is None
    # an optional field may be empty; not-checked fields may hold NaN
    r2 = cdr.JointStateReader(JOINT_NAMES, required=('position',), check=('position',))
    ok = JointState()
    ok.name, ok.position, ok.effort = list(JOINT_NAMES), [0.0] * 4, [math.nan] * 4
    assert r2.read(serialize_message(ok))[3] == ()
    big_endian = b'\x00\x00' + serialize_message(m)[2:]
    assert r.read(big_endian) is None
    p = PointStamped()
    p.point.y = math.nan
    assert cdr.StampedDoublesReader(3).read(serialize_message(p)) is None


def test_self_check_passes():
    cdr.self_check()
