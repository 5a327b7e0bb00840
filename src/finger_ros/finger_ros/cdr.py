"""Serialized (CDR) messages of the control loop, packed and read with ``struct``.

Why: per message, rclpy's typed path costs a Python -> C conversion and the serialization
on publish (~4.5 µs for a JointState here, against ~0.7 µs for ``publish_raw`` of the same
bytes), and on take the deserialization into a fresh Python message (~11 µs) plus the
setters' per-element checks when a message is filled. The loop's messages have a fixed
layout (fixed names, frame ids and array lengths), so they are packed in one
``struct.pack`` and read with a few ``unpack_from``: the same bytes on the wire (same fields,
same values bit for bit; only padding bytes, which the serializer leaves uninitialized,
are zeros here).

Layout (ROS 2's XCDR1 little endian, as rmw_fastrtps writes it): a 4-byte encapsulation
header ``00 01 00 00``, then the fields in order, each primitive aligned to its size relative
to the end of the encapsulation header; a string is a uint32 length (with the NUL) and the
bytes with a NUL; a sequence a uint32 count and the elements; a sequence of float64 is
aligned to 8 after its count unless it is empty. A message is its content: no trailing
padding (what rmw_fastrtps publishes; ``serialize_message`` returns a few more bytes, the
over-estimated size). Checked against ``serialize_message`` in finger_ros/test/test_cdr.py,
and by :func:`self_check` at a node's start-up.

Readers return ``None`` for anything off their fast path (another encapsulation, other
names, other lengths, NaN/Inf): the caller then deserializes the message with rclpy and
validates it the slow way (``finger_ros.conversions``), which raises the precise error.
"""
from __future__ import annotations

import math
import struct

from .stamps import sec_nanosec_to_ns as _ns

ENCAP_LE = b'\x00\x01\x00\x00'

_U32 = struct.Struct('<I')
_STAMP = struct.Struct('<iI')
_HEAD = struct.Struct('<iII')      # stamp sec, nanosec, frame_id length
_isfinite = math.isfinite
_DOUBLES: dict[int, struct.Struct] = {}


def _doubles(n: int) -> struct.Struct:
    s = _DOUBLES.get(n)
    if s is None:
        s = _DOUBLES[n] = struct.Struct(f'<{n}d')
    return s


def _string(text: str) -> bytes:
    b = text.encode('utf-8') + b'\x00'
    return _U32.pack(len(b)) + b


class _Layout:
    """A fixed message layout as a ``struct`` format: runs of constant bytes (padding as
    zeros included) between the variable fields; ``pack(*variables)`` interleaves them."""

    def __init__(self):
        self.items: list = [[bytearray(ENCAP_LE)]]  # [const bytearray] or (fmt, nargs)
        self.off = 0                # offset in the payload (after the encapsulation)

    def _const(self) -> bytearray:
        if not isinstance(self.items[-1], list):
            self.items.append([bytearray()])
        return self.items[-1][0]

    def align(self, a: int) -> None:
        pad = (-self.off) % a
        if pad:
            self._const().extend(b'\x00' * pad)
            self.off += pad

    def const(self, b: bytes) -> None:
        self._const().extend(b)
        self.off += len(b)

    def var(self, fmt: str, nargs: int, size: int) -> None:
        self.items.append((fmt, nargs))
        self.off += size

    def header(self, frame_id: str | None) -> None:
        self.var('iI', 2, 8)
        if frame_id is not None:
            self.const(_string(frame_id))

    def u32(self, v: int) -> None:
        self.align(4)
        self.const(_U32.pack(v))

    def string_seq(self, items) -> None:
        self.u32(len(items))
        for s in items:
            self.align(4)
            self.const(_string(s))

    def double_seq(self, n: int) -> None:
        self.u32(n)
        if n:  # an empty sequence is not aligned (what rmw_fastrtps puts on the wire)
            self.doubles(n)

    def doubles(self, n: int) -> None:
        self.align(8)
        if n:
            self.var(f'{n}d', n, 8 * n)

    def build(self):
        """(struct.Struct, constants in order)."""
        fmt, consts = ['<'], []
        for it in self.items:
            if isinstance(it, list):
                if it[0]:
                    fmt.append(f'{len(it[0])}s')
                    consts.append(bytes(it[0]))
            else:
                fmt.append(it[0])
        return struct.Struct(''.join(fmt)), consts


# -------------------------------------------------------------------------------- writers

class StampedDoublesWriter:
    """A message that is a ``std_msgs/Header`` followed by ``n`` float64 (alignment 8):
    PointStamped (3: x, y, z), WrenchStamped (6: force xyz, torque xyz), PoseStamped (7:
    position xyz, orientation x y z w); ``rosgraph_msgs/Clock`` with ``frame_id=None`` and
    ``n=0`` (the stamp only). ``pack(sec, nanosec, *values) -> bytes``."""

    def __init__(self, frame_id: str | None, n: int):
        lay = _Layout()
        lay.header(frame_id)
        lay.doubles(n)
        s, consts = lay.build()
        self.n = n
        pk = s.pack
        if n == 0:
            (enc,) = consts
            self.pack = lambda sec, nsec: pk(enc, sec, nsec)
        else:
            enc, frame = consts
            self.pack = lambda sec, nsec, *v: pk(enc, sec, nsec, frame, *v)


class JointStateWriter:
    """``sensor_msgs/JointState`` with fixed ``frame_id`` and ``names``; ``sizes`` is the
    number of position, velocity, effort entries (each len(names) or 0).

    ``pack(sec, nanosec, position, velocity=(), effort=()) -> bytes`` (sequences of floats
    of the declared sizes)."""

    def __init__(self, frame_id: str, names, sizes=None):
        names = list(names)
        n = len(names)
        sizes = tuple(sizes) if sizes is not None else (n, 0, 0)
        if len(sizes) != 3 or any(s not in (0, n) for s in sizes):
            raise ValueError(f'sizes {sizes} must each be 0 or {n}')
        self.names, self.sizes = tuple(names), sizes
        lay = _Layout()
        lay.header(frame_id)
        lay.string_seq(names)
        for size in sizes:
            lay.double_seq(size)
        s, c = lay.build()
        pk = s.pack
        # constants: c[0] encapsulation, c[1] frame..first count, then one after each run
        used = tuple(bool(size) for size in sizes)
        if n == 0 or used == (False, False, False):
            self.pack = lambda sec, nsec, pos=(), vel=(), eff=(): pk(c[0], sec, nsec, *c[1:])
        elif used == (True, False, False):
            c0, c1, c2 = c
            self.pack = lambda sec, nsec, pos, vel=(), eff=(): pk(c0, sec, nsec, c1, *pos, c2)
        elif used == (True, False, True) and len(c) == 3:
            c0, c1, c2 = c
            self.pack = lambda sec, nsec, pos, vel=(), eff=(): pk(c0, sec, nsec, c1, *pos, c2,
                                                                 *eff)
        else:
            def pack(sec, nsec, pos=(), vel=(), eff=()):
                args = [c[0], sec, nsec, c[1]]
                i = 2
                for u, v in zip(used, (pos, vel, eff)):
                    if u:
                        args += v
                        if i < len(c):
                            args.append(c[i])
                        i += 1
                return pk(*args)
            self.pack = pack


# -------------------------------------------------------------------------------- readers

def stamp_ns(data: bytes) -> int | None:
    """Header stamp (ns) of a serialized stamped message; None if not little-endian CDR."""
    if data[1] != 1:
        return None
    sec, nsec = _STAMP.unpack_from(data, 4)
    return _ns(sec, nsec)


def read_header(data: bytes):
    """(stamp ns, frame_id bytes, payload offset after the header) or None."""
    if len(data) < 16 or data[0] != 0 or data[1] != 1:
        return None
    sec, nsec, flen = _HEAD.unpack_from(data, 4)
    if flen == 0:
        return None
    end = 12 + flen
    return _ns(sec, nsec), data[16:15 + flen], end


class StampedDoublesReader:
    """Reads a Header + ``n`` float64 message (see :class:`StampedDoublesWriter`);
    ``read(data) -> (ns, frame_id bytes, values tuple)``, or None off the fast path
    (not LE CDR, truncated, or a value NaN/Inf)."""

    def __init__(self, n: int):
        self._s = _doubles(n)
        self._size = 8 * n

    def read(self, data: bytes):
        if data[1] != 1 or data[0] != 0:
            return None
        sec, nsec, flen = _HEAD.unpack_from(data, 4)
        off = 12 + flen
        off += (-off) % 8
        if flen == 0 or len(data) < 4 + off + self._size:
            return None
        vals = self._s.unpack_from(data, 4 + off)
        for v in vals:
            if not _isfinite(v):
                return None
        return _ns(sec, nsec), data[16:15 + flen], vals


class JointStateReader:
    """Reads a JointState whose names are exactly ``names`` (in that order).

    ``read(data) -> (ns, frame_id bytes, position, velocity, effort)`` (tuples of floats;
    an empty field is ``()``), or None when the message is off the fast path: other
    names or order, a field of another length than len(names) (or 0 for a field not in
    ``required``), NaN/Inf in a field of ``check``, another encoding. The caller then
    falls back to ``conversions.named_arrays`` on the deserialized message."""

    def __init__(self, names, required=('position',), check=('position', 'velocity', 'effort')):
        self.names = tuple(names)
        self._n = len(self.names)
        # the name sequence, as (offset from its start, bytes) pieces: the padding between
        # them is not compared (the serializer leaves it uninitialized)
        pieces = [[0, bytearray(_U32.pack(self._n))]]
        off = 4
        for s in self.names:
            pad = (-off) % 4
            off += pad
            b = _string(s)
            if pad:
                pieces.append([off, bytearray(b)])
            else:
                pieces[-1][1] += b
            off += len(b)
        self._pieces = tuple((o, o + len(b), bytes(b)) for o, b in pieces)
        self._block_len = off
        self._piece_bytes = tuple(b for _, _, b in self._pieces)
        self._fast: dict[int, tuple] = {}
        fields = ('position', 'velocity', 'effort')
        self._req = tuple(f in required for f in fields)
        self._check = tuple(f in check for f in fields)
        self._s = _doubles(self._n)

    def read(self, data: bytes):
        if data[1] != 1 or data[0] != 0:
            return None
        sec, nsec, flen = _HEAD.unpack_from(data, 4)
        fast = self._fast.get(flen)
        if fast is not None:
            # one unpack for the names, counts and values of the layout last seen with this
            # frame_id length (padding skipped); checked piece by piece
            st, names, k, counts, slices, checks = fast
            try:
                v = st.unpack_from(data, 4 + names)
            except struct.error:
                v = None
            if v is not None and v[:k] == self._piece_bytes and \
                    all(v[i] == c for i, c in counts):
                out = [v[a:b] for a, b in slices]
                for vals, check in zip(out, checks):
                    if check:
                        for x in vals:
                            if not _isfinite(x):
                                return None
                return _ns(sec, nsec), data[16:15 + flen], out[0], out[1], out[2]
        return self._read_slow(data, sec, nsec, flen)

    def _read_slow(self, data: bytes, sec: int, nsec: int, flen: int):
        if flen == 0:
            return None
        off = 12 + flen
        off += (-off) % 4
        start = off
        base = 4 + off
        for a, b, piece in self._pieces:
            if data[base + a:base + b] != piece:
                return None
        off += self._block_len
        n = self._n
        size = 8 * n
        unpack = self._s.unpack_from
        out = []
        got = []
        total = len(data) - 4
        for req, check in zip(self._req, self._check):
            off += (-off) % 4
            if off + 4 > total:
                return None
            (cnt,) = _U32.unpack_from(data, 4 + off)
            off += 4
            if cnt == n and n:
                off += (-off) % 8
                if off + size > total:
                    return None
                vals = unpack(data, 4 + off)
                off += size
                if check:
                    for v in vals:
                        if not _isfinite(v):
                            return None
                out.append(vals)
            elif cnt == 0 and not req:
                out.append(())
            else:
                return None
            got.append(cnt)
        self._learn(flen, start, tuple(got))
        return _ns(sec, nsec), data[16:15 + flen], out[0], out[1], out[2]

    def _learn(self, flen: int, start: int, counts: tuple) -> None:
        """Compile the one-unpack layout of messages like the last one (see :meth:`read`)."""
        fmt = ['<']
        off = start
        k = 0
        for a, b, piece in self._pieces:
            if start + a > off:
                fmt.append(f'{start + a - off}x')
            fmt.append(f'{len(piece)}s')
            off = start + b
            k += 1
        idx = k
        count_idx, slices = [], []
        for cnt in counts:
            pad = (-off) % 4
            if pad:
                fmt.append(f'{pad}x')
            off += pad
            fmt.append('I')
            count_idx.append((idx, cnt))
            idx += 1
            off += 4
            if cnt:
                pad = (-off) % 8
                if pad:
                    fmt.append(f'{pad}x')
                off += pad
                fmt.append(f'{cnt}d')
                off += 8 * cnt
            slices.append((idx, idx + cnt))
            idx += cnt
        self._fast[flen] = (struct.Struct(''.join(fmt)), start, k, tuple(count_idx),
                            tuple(slices), self._check)


# -------------------------------------------------------------------------------- checks

def self_check() -> None:
    """Pack sample messages and compare them with rclpy's own serialization of the same
    values (every byte but the padding); RuntimeError if they differ (e.g. another rmw
    or CDR version): the node must not start with a wrong encoder."""
    from rclpy.serialization import deserialize_message, serialize_message
    from geometry_msgs.msg import PointStamped
    from sensor_msgs.msg import JointState

    def same(mine: bytes, msg) -> bool:
        ref = serialize_message(msg)
        if not 0 <= len(ref) - len(mine) < 16:
            return False
        # the bytes that differ are padding (rclpy leaves it uninitialized, here zeros)
        return all(a == m or m == 0 for a, m in zip(ref, mine)) and \
            deserialize_message(mine, type(msg)) == msg

    js = JointState()
    js.header.stamp.sec, js.header.stamp.nanosec = 12, 345
    js.header.frame_id = 'finger_base'
    js.name = ['j1', 'joint_2', 'j3']
    js.position, js.effort = [0.5, -1.25, 3e-9], [1.0, 2.0, 3.0]
    w = JointStateWriter('finger_base', js.name, (3, 0, 3))
    if not same(w.pack(12, 345, js.position, (), js.effort), js):
        raise RuntimeError('finger_ros.cdr: JointState encoding differs from rclpy serialization')
    p = PointStamped()
    p.header.stamp.sec, p.header.stamp.nanosec = 1, 2
    p.header.frame_id = 'finger_base'
    p.point.x, p.point.y, p.point.z = 1.5, -2.5, 0.125
    if not same(StampedDoublesWriter('finger_base', 3).pack(1, 2, 1.5, -2.5, 0.125), p):
        raise RuntimeError('finger_ros.cdr: PointStamped encoding differs from rclpy serialization')
