"""rosbag2-compatible MCAP bags: write, inspect and recover (no rclpy needed).

A bag is a directory, as ``ros2 bag record -s mcap`` (ROS 2 Jazzy) writes it::

    <bag>/metadata.yaml       rosbag2 metadata, version 9
    <bag>/<bag>_0.mcap        one MCAP file: profile ``ros2``, ``ros2msg`` schemas,
                              ``cdr`` channels, zstd-compressed chunks, full summary

:class:`BagWriter` writes the CDR bytes it is given unchanged (a recorder hands it what a
``raw=True`` subscription received). The MCAP records come from the ``mcap`` library's
writer; the schema text is built from the installed ``.msg`` files exactly as rosbag2's
``LocalMessageDefinitionSource`` builds it; ``metadata.yaml`` has the fields and the layout
rosbag2 Jazzy writes.

**Timestamps.** ``log_time`` and ``publish_time`` of every message are the message's own
stamp: ``header.stamp`` for stamped types, the ``clock`` field of ``rosgraph_msgs/Clock``,
and the receive time (wall clock) only for types that carry neither. (``ros2 bag record``
stores the receive time as ``log_time``; here the stamps are simulation time, so a bag of a
lockstep run is indexed by simulation time and two runs of one scenario line up.)

**Crash safety.** The file is written through an unbuffered descriptor: each chunk reaches
the operating system the moment it is complete, so a SIGKILL loses only the chunk in
progress. :func:`recover_bag` rewrites such a file with its summary and index and writes
``metadata.yaml``.

Command line::

    python -m finger_bringup.bag info <bag>       # like `ros2 bag info`
    python -m finger_bringup.bag recover <bag>    # after the recorder was killed
"""
from __future__ import annotations

import argparse
import functools
import json
import math
import os
import re
import struct
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Mapping, Sequence

import yaml
from mcap.exceptions import EndOfFile, McapError
from mcap.reader import make_reader
from mcap.records import (Channel, Chunk, DataEnd, Footer, Header, Message, MessageIndex, Metadata,
                          Schema)
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer

from finger_core.errors import FingerError
from finger_ros.stamps import sec_nanosec_to_ns

ROSBAG2_VERSION = 9
ROS_DISTRO = 'jazzy'
STORAGE_ID = 'mcap'
SERIALIZATION_FORMAT = 'cdr'
#: rosbag2's MCAP plugin default chunk size (mcap::McapWriterOptions::chunkSize), bytes.
DEFAULT_CHUNK_SIZE = 768 * 1024
#: Separator between the definitions of a type and of its dependencies (rosbag2, MCAP spec).
DEFINITION_SEPARATOR = '=' * 80 + '\n'
#: RMW_DURATION_INFINITE as rosbag2 writes it: {sec: 9223372036, nsec: 854775807}.
INFINITE_NS = 2**63 - 1
LIBRARY = f'finger_bringup.bag; {LIBRARY_IDENTIFIER}'
_MAX_DEFINITION_DEPTH = 50  # ROSBAG2_CPP_LOCAL_MESSAGE_DEFINITION_SOURCE_MAX_RECURSION_DEPTH


class BagError(FingerError):
    """A bag cannot be written, read or recovered; the message names the bag or topic."""


class BagExistsError(BagError, FileExistsError):
    """The output bag directory exists already; bags are never overwritten."""


# --------------------------------------------------------------------------------------
# Message definitions, type hashes, stamps (from the installed interface files)
# --------------------------------------------------------------------------------------

_PRIMITIVE_TYPES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'})
# rosbag2_cpp local_message_definition_source.cpp: MSG_FIELD_TYPE_REGEX
_MSG_FIELD_TYPE_RE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_ROS_NAME = r'[a-zA-Z][a-zA-Z0-9_]*'
_TYPE_RE = re.compile(rf'^({_ROS_NAME})/(?:({_ROS_NAME})/)?({_ROS_NAME})$')


def _share_directory(package: str) -> Path:
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
        try:
            return Path(get_package_share_directory(package))
        except PackageNotFoundError:
            pass
    except ImportError:  # pragma: no cover - ament_index_python ships with rclpy
        pass
    candidate = Path(sys.prefix) / 'share' / package
    if candidate.is_dir():
        return candidate
    raise BagError(f'interface package {package!r} not found (is the workspace sourced?)')


def _split_type(msgtype: str) -> tuple[str, str, str]:
    """'pkg/msg/Type' or 'pkg/Type' -> (pkg, 'msg', Type)."""
    match = _TYPE_RE.match(msgtype)
    if not match:
        raise BagError(f'message type {msgtype!r} is not of the form pkg/msg/Type')
    package, namespace, name = match.groups()
    return package, namespace or 'msg', name


@functools.lru_cache(maxsize=None)
def _msg_text(msgtype: str) -> str:
    package, namespace, name = _split_type(msgtype)
    path = _share_directory(package) / namespace / f'{name}.msg'
    try:
        return path.read_bytes().decode('utf-8')
    except FileNotFoundError:
        raise BagError(f'no message definition for {msgtype!r}: {path} does not exist') from None


def _msg_dependencies(text: str, package: str) -> list[str]:
    deps = set()
    for match in _MSG_FIELD_TYPE_RE.finditer(text):
        name = match.group(1)
        if name in _PRIMITIVE_TYPES:
            continue
        deps.add(name if '/' in name else f'{package}/{name}')
    return sorted(deps)  # rosbag2 keeps them in a std::set<std::string>


@functools.lru_cache(maxsize=None)
def message_definition(msgtype: str) -> str:
    """Full ``ros2msg`` text of ``msgtype`` with its dependencies, as rosbag2 stores it.

    The type's own ``.msg`` file verbatim, then for each dependency not yet included (sorted,
    depth first) ``"\\n" + "=" * 80 + "\\nMSG: pkg/Type\\n"`` and that type's text, the way
    rosbag2_cpp's ``LocalMessageDefinitionSource::get_full_text`` concatenates them.
    """
    seen: set[str] = set()

    def append(type_name: str, depth: int) -> str:
        if depth <= 0:
            raise BagError(f'reached max recursion depth resolving definition of {msgtype}')
        text = _msg_text(type_name)
        result = text
        for dep in _msg_dependencies(text, _split_type(type_name)[0]):
            if dep not in seen:
                seen.add(dep)
                result += '\n' + DEFINITION_SEPARATOR + 'MSG: ' + dep + '\n'
                result += append(dep, depth - 1)
        return result

    return append(msgtype, _MAX_DEFINITION_DEPTH)


@functools.lru_cache(maxsize=None)
def type_description_hash(msgtype: str) -> str:
    """RIHS01 hash of ``msgtype`` from the ``.json`` type description rosidl installs."""
    package, namespace, name = _split_type(msgtype)
    path = _share_directory(package) / namespace / f'{name}.json'
    full = f'{package}/{namespace}/{name}'
    try:
        for entry in json.loads(path.read_text())['type_hashes']:
            if entry['type_name'] == full:
                return entry['hash_string']
    except (OSError, KeyError, ValueError):
        pass
    from rosbags.typesys import Stores, get_typestore
    try:
        return get_typestore(Stores.ROS2_JAZZY).hash_rihs01(full)
    except Exception as exc:  # noqa: BLE001 - unknown to both sources
        raise BagError(f'cannot compute the type hash of {msgtype!r}: {exc}') from None


@functools.lru_cache(maxsize=None)
def is_stamped(msgtype: str) -> bool:
    """True when the CDR payload of ``msgtype`` begins with a builtin_interfaces/Time.

    That is: the type is Time or Header itself, or its first field is a ``std_msgs/Header``
    (``header.stamp``) or a ``builtin_interfaces/Time`` (e.g. ``rosgraph_msgs/Clock.clock``).
    """
    package, _, name = _split_type(msgtype)
    if (package, name) in {('builtin_interfaces', 'Time'), ('std_msgs', 'Header')}:
        return True
    for line in _msg_text(msgtype).splitlines():
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        parts = line.split()
        if '=' in line or len(parts) < 2:  # a constant
            continue
        first = parts[0] if '/' in parts[0] else f'{package}/{parts[0]}'
        return first in {'std_msgs/Header', 'builtin_interfaces/Time'}
    return False


_STAMP_LE = struct.Struct('<iI')
_STAMP_BE = struct.Struct('>iI')


def stamp_ns(data: bytes) -> int | None:
    """The builtin_interfaces/Time at the start of a CDR payload, in ns (None if negative)."""
    sec, nanosec = (_STAMP_LE if data[1] & 1 else _STAMP_BE).unpack_from(data, 4)
    if sec < 0:
        return None
    return sec_nanosec_to_ns(sec, nanosec)


# --------------------------------------------------------------------------------------
# YAML in rosbag2's (yaml-cpp's) layout
# --------------------------------------------------------------------------------------

class _Rosbag2Dumper(yaml.SafeDumper):
    """Block style, sequences indented under their key, ``""`` and ``~`` as yaml-cpp emits."""

    def increase_indent(self, flow=False, indentless=False):
        return super().increase_indent(flow, False)


def _represent_str(dumper, value):
    if value == '':
        return dumper.represent_scalar('tag:yaml.org,2002:str', '', style='"')
    return dumper.represent_str(value)


def _represent_none(dumper, _value):
    return dumper.represent_scalar('tag:yaml.org,2002:null', '~')


_Rosbag2Dumper.add_representer(str, _represent_str)
_Rosbag2Dumper.add_representer(type(None), _represent_none)


def dump_yaml(data) -> str:
    """YAML text laid out the way rosbag2 writes it (keys in the given order)."""
    return yaml.dump(data, Dumper=_Rosbag2Dumper, default_flow_style=False, sort_keys=False,
                     width=math.inf, allow_unicode=True)


def qos_profile_dict(*, history: str = 'unknown', depth: int = 0, reliability: str = 'reliable',
                     durability: str = 'volatile', deadline_ns: int = INFINITE_NS,
                     lifespan_ns: int = INFINITE_NS, liveliness: str = 'automatic',
                     liveliness_lease_duration_ns: int = INFINITE_NS,
                     avoid_ros_namespace_conventions: bool = False) -> dict:
    """One offered QoS profile as rosbag2 v9 writes it (policy names as strings).

    The defaults are what a publisher with the default profile shows through graph
    discovery (history unknown, depth 0: DDS does not propagate them).
    """
    def duration(ns: int) -> dict:
        return {'sec': int(ns) // 1_000_000_000, 'nsec': int(ns) % 1_000_000_000}

    return {
        'history': history, 'depth': int(depth), 'reliability': reliability,
        'durability': durability, 'deadline': duration(deadline_ns),
        'lifespan': duration(lifespan_ns), 'liveliness': liveliness,
        'liveliness_lease_duration': duration(liveliness_lease_duration_ns),
        'avoid_ros_namespace_conventions': bool(avoid_ros_namespace_conventions),
    }


def qos_profiles_yaml(profiles: Sequence[Mapping]) -> str:
    """The ``offered_qos_profiles`` string of an MCAP channel (YAML list; ``[]`` if none)."""
    if not profiles:
        return '[]'
    return dump_yaml([dict(p) for p in profiles]).rstrip('\n')


def _parse_qos_profiles(text: str | None) -> list[dict]:
    if not text:
        return []
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        return []
    return value if isinstance(value, list) else []


def bag_metadata(*, file_name: str, topics: Sequence[Mapping], starting_time: int,
                 duration: int, custom_data: Mapping[str, str] | None = None) -> dict:
    """The ``rosbag2_bagfile_information`` mapping (rosbag2 version 9, one MCAP file).

    ``topics``: mappings with name, type, offered_qos_profiles (list of
    :func:`qos_profile_dict`), type_description_hash and message_count.
    """
    total = sum(int(t['message_count']) for t in topics)
    return {
        'version': ROSBAG2_VERSION,
        'storage_identifier': STORAGE_ID,
        'duration': {'nanoseconds': int(duration)},
        'starting_time': {'nanoseconds_since_epoch': int(starting_time)},
        'message_count': total,
        'topics_with_message_count': [
            {'topic_metadata': {
                'name': t['name'],
                'type': t['type'],
                'serialization_format': t.get('serialization_format', SERIALIZATION_FORMAT),
                'offered_qos_profiles': [dict(p) for p in t.get('offered_qos_profiles', [])],
                'type_description_hash': t.get('type_description_hash', ''),
            }, 'message_count': int(t['message_count'])}
            for t in topics],
        'compression_format': '',  # compression is inside the MCAP file (chunks)
        'compression_mode': '',
        'relative_file_paths': [file_name],
        'files': [{
            'path': file_name,
            'starting_time': {'nanoseconds_since_epoch': int(starting_time)},
            'duration': {'nanoseconds': int(duration)},
            'message_count': total,
        }],
        'custom_data': dict(custom_data) if custom_data else None,
        'ros_distro': ROS_DISTRO,
    }


def _write_metadata_yaml(bag_dir: Path, metadata: dict) -> None:
    path = bag_dir / 'metadata.yaml'
    tmp = path.with_suffix('.yaml.tmp')
    with open(tmp, 'w', encoding='utf-8') as out:
        out.write(dump_yaml({'rosbag2_bagfile_information': metadata}))
        out.flush()
        os.fsync(out.fileno())
    os.replace(tmp, path)


# --------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------

_MESSAGE_HEAD = struct.Struct('<BQHIQQ')  # opcode, record length, channel, sequence, times
_MESSAGE_OPCODE = 0x05                      # mcap.opcode.Opcode.MESSAGE


class _LeanWriter(Writer):
    """``mcap.writer.Writer`` whose ``add_message`` appends the Message record to the chunk
    in progress with one ``struct.pack`` (the stock path builds a ``Message`` and writes each
    field through the record builder: ~40 Python calls, the recorder's largest cost per
    message). The bytes and the bookkeeping (statistics, the chunk's time range and message
    index) are exactly the stock writer's: test_bag.py writes the same messages with both
    and compares the files byte for byte. Falls back to the stock method when chunking is
    off or the installed mcap lacks the attributes used here."""

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int,
                    sequence: int = 0):
        cb = getattr(self, '_Writer__chunk_builder', None)
        stats = getattr(self, '_Writer__statistics', None)
        buf = getattr(getattr(cb, 'record_writer', None), '_buffer', None)
        if buf is None or stats is None:
            return super().add_message(channel_id, log_time, data, publish_time, sequence)
        if stats.message_count == 0 or log_time < stats.message_start_time:
            stats.message_start_time = log_time
        if log_time > stats.message_end_time:
            stats.message_end_time = log_time
        stats.channel_message_counts[channel_id] += 1
        stats.message_count += 1
        if cb.num_messages == 0 or log_time < cb.message_start_time:
            cb.message_start_time = log_time
        if log_time > cb.message_end_time:
            cb.message_end_time = log_time
        index = cb.message_indices.get(channel_id)
        if not index:
            index = cb.message_indices[channel_id] = MessageIndex(channel_id=channel_id,
                                                                  records=[])
        offset = buf.tell()
        index.records.append((log_time, offset))
        cb.num_messages += 1
        buf.write(_MESSAGE_HEAD.pack(_MESSAGE_OPCODE, 22 + len(data), channel_id, sequence,
                                     log_time, publish_time))
        buf.write(data)
        if offset + 31 + len(data) > self._Writer__chunk_size:
            self._Writer__finalize_chunk()


class _UnbufferedFile:
    """Write-only stream for ``mcap.writer.Writer``: every write() goes straight to the OS.

    The MCAP writer only writes when a chunk is complete (chunk, then its message indexes),
    so this costs three system calls per chunk and guarantees that a completed chunk is in
    the page cache, where a SIGKILL of the process cannot lose it.
    """

    def __init__(self, path: Path):
        self.path = path
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        self._pos = 0

    def write(self, data) -> int:
        view = memoryview(data).cast('B')
        done = 0
        while done < len(view):
            done += os.write(self._fd, view[done:])
        self._pos += done
        return done

    def tell(self) -> int:
        return self._pos

    def flush(self) -> None:
        pass

    def fsync(self) -> None:
        os.fsync(self._fd)

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


@dataclass
class _Topic:
    channel_id: int
    name: str
    type: str
    offered_qos_profiles: list
    type_description_hash: str
    stamped: bool
    count: int = 0


@dataclass
class WriterStats:
    """Progress of a :class:`BagWriter` (what a SIGKILL now would keep: ``durable_*``)."""

    messages: int
    durable_messages: int
    chunks: int
    bytes_written: int
    first_log_time: int | None
    last_log_time: int | None
    durable_until: int | None
    counts: dict[str, int]


class BagWriter:
    """Write a rosbag2 bag directory holding one chunked, zstd-compressed MCAP file.

    >>> with BagWriter('run1') as bag:                              # doctest: +SKIP
    ...     ch = bag.add_topic('/fingertip_wrench', 'geometry_msgs/msg/WrenchStamped')
    ...     bag.write(ch, cdr_bytes)          # log/publish time = header.stamp

    ``chunk_size``: uncompressed bytes per chunk (a chunk is closed as soon as it exceeds
    it). ``chunk_interval``: also close the chunk in progress once it is this many seconds
    (wall clock) old, so that a crash at low data rates loses at most that long; 0 disables.
    The directory must not exist; :class:`BagExistsError` otherwise.
    """

    def __init__(self, path: str | os.PathLike, *, chunk_size: int = DEFAULT_CHUNK_SIZE,
                 chunk_interval: float = 0.0, custom_data: Mapping[str, str] | None = None,
                 clock=time.time_ns, _file_name: str | None = None, _new_dir: bool = True,
                 _write_suffix: str = ''):
        self.path = Path(path)
        if chunk_size < 1:
            raise BagError(f'chunk_size must be >= 1 byte, got {chunk_size}')
        if _new_dir:
            try:
                self.path.mkdir(parents=True)
            except FileExistsError:
                raise BagExistsError(
                    f'bag {self.path} exists already; refusing to overwrite it '
                    '(choose another output directory)') from None
        self.file_name = _file_name or f'{self.path.name}_0.mcap'
        self._file = _UnbufferedFile(self.path / (self.file_name + _write_suffix))
        self._mcap = _LeanWriter(self._file, chunk_size=int(chunk_size),
                            compression=CompressionType.ZSTD)
        self._mcap.start(profile='ros2', library=LIBRARY)
        self.chunk_size = int(chunk_size)
        self.chunk_interval = float(chunk_interval)
        self.custom_data = dict(custom_data or {})
        self._clock = clock
        self._topics: dict[int, _Topic] = {}
        self._by_name: dict[str, _Topic] = {}
        self._schemas: dict[str, int] = {}
        self._messages = 0
        self._durable_messages = 0
        self._chunks = 0
        self._first = None
        self._last = None
        self._durable_until = None
        self._chunk_opened = None
        self._closed = False

    # -- topics ------------------------------------------------------------------------
    def add_topic(self, name: str, msgtype: str, *,
                  offered_qos_profiles: Sequence[Mapping] = (),
                  type_description_hash: str | None = None,
                  definition: str | None = None, schema_encoding: str = 'ros2msg',
                  stamped: bool | None = None) -> int:
        """Register a topic (an MCAP channel); returns its channel id for :meth:`write`.

        The schema (``ros2msg``, the full definition) is looked up from the installed
        ``.msg`` files unless ``definition`` is given; ``offered_qos_profiles`` are the
        publishers' profiles as :func:`qos_profile_dict` mappings.
        """
        self._check_open()
        if name in self._by_name:
            raise BagError(f'topic {name} is already in bag {self.path}')
        if msgtype not in self._schemas:
            text = message_definition(msgtype) if definition is None else definition
            self._schemas[msgtype] = self._mcap.register_schema(
                name=msgtype, encoding=schema_encoding, data=text.encode('utf-8'))
        if type_description_hash is None:
            type_description_hash = type_description_hash_or_empty(msgtype)
        profiles = [dict(p) for p in offered_qos_profiles]
        channel_id = self._mcap.register_channel(
            topic=name, message_encoding=SERIALIZATION_FORMAT,
            schema_id=self._schemas[msgtype],
            metadata={'offered_qos_profiles': qos_profiles_yaml(profiles),
                      'topic_type_hash': type_description_hash})
        topic = _Topic(channel_id, name, msgtype, profiles, type_description_hash,
                       is_stamped(msgtype) if stamped is None else bool(stamped))
        self._topics[channel_id] = topic
        self._by_name[name] = topic
        return channel_id

    def channel_id(self, name: str) -> int | None:
        topic = self._by_name.get(name)
        return topic.channel_id if topic else None

    # -- messages ----------------------------------------------------------------------
    def write(self, channel_id: int, data: bytes, receive_time: int | None = None,
              sequence: int | None = None) -> int:
        """Append one CDR message unchanged; returns the log time used (ns).

        The time is the payload's leading stamp for stamped types, else ``receive_time``
        (default: now, wall clock). ``sequence``: the publisher's sequence number, stored in
        the MCAP message (default: a per-topic counter from 1).
        """
        topic = self._topics[channel_id]
        t = stamp_ns(data) if topic.stamped else None
        if t is None:
            t = self._clock() if receive_time is None else receive_time
        self._append(topic, data, t, t, sequence)
        return t

    def write_at(self, channel_id: int, data: bytes, log_time: int, publish_time: int,
                 sequence: int | None = None) -> None:
        """Append one message with explicit times (used by recovery and tests)."""
        self._append(self._topics[channel_id], data, log_time, publish_time, sequence)

    def _append(self, topic: _Topic, data, log_time: int, publish_time: int,
                sequence: int | None = None) -> None:
        if self._closed:
            raise BagError(f'bag {self.path} is closed')
        topic.count += 1
        self._messages += 1
        if self._first is None or log_time < self._first:
            self._first = log_time
        if self._last is None or log_time > self._last:
            self._last = log_time
        before = self._file.tell()
        self._mcap.add_message(topic.channel_id, log_time=log_time, data=data,
                               publish_time=publish_time,
                               sequence=topic.count if sequence is None else sequence)
        if self._file.tell() != before:
            self._chunk_done()
        elif self.chunk_interval > 0:
            now = time.monotonic()
            if self._chunk_opened is None:
                self._chunk_opened = now
            elif now - self._chunk_opened >= self.chunk_interval:
                self.flush()

    def _chunk_done(self) -> None:
        self._chunks += 1
        self._durable_messages = self._messages
        self._durable_until = self._last
        self._chunk_opened = None

    def flush(self) -> None:
        """Close the chunk in progress now (if it holds messages), making it crash-safe."""
        self._check_open()
        if self._durable_messages != self._messages:
            self._mcap.flush()
            self._chunk_done()

    def poll(self) -> None:
        """Apply ``chunk_interval`` while no messages arrive (call it now and then)."""
        if (self.chunk_interval > 0 and self._chunk_opened is not None and not self._closed
                and time.monotonic() - self._chunk_opened >= self.chunk_interval):
            self.flush()

    # -- state -------------------------------------------------------------------------
    @property
    def counts(self) -> dict[str, int]:
        """Messages written per topic."""
        return {t.name: t.count for t in self._topics.values()}

    def stats(self) -> WriterStats:
        return WriterStats(self._messages, self._durable_messages, self._chunks,
                           self._file.tell(), self._first, self._last, self._durable_until,
                           self.counts)

    def metadata(self) -> dict:
        """The rosbag2 metadata of what has been written so far."""
        first = self._first if self._first is not None else 0
        last = self._last if self._last is not None else first
        return bag_metadata(
            file_name=self.file_name, starting_time=first, duration=last - first,
            custom_data=self.custom_data,
            topics=[{'name': t.name, 'type': t.type,
                     'offered_qos_profiles': t.offered_qos_profiles,
                     'type_description_hash': t.type_description_hash,
                     'message_count': t.count} for t in self._topics.values()])

    # -- closing -----------------------------------------------------------------------
    def close(self, *, write_metadata: bool = True) -> dict:
        """Finish the MCAP file (last chunk, summary, indexes) and write metadata.yaml."""
        if self._closed:
            return self.metadata()
        metadata = self.metadata()
        # rosbag2 stores its metadata in the MCAP file too (MCAPStorage::update_metadata).
        self._mcap.add_metadata('rosbag2', {'serialized_metadata': dump_yaml(metadata)})
        self._mcap.finish()
        if self._messages != self._durable_messages:
            self._chunk_done()
        self._file.fsync()
        self._file.close()
        self._closed = True
        if write_metadata:
            _write_metadata_yaml(self.path, metadata)
        return metadata

    def abort(self) -> None:
        """Close the file without a summary (what a crash leaves; see recover_bag)."""
        if not self._closed:
            self._file.close()
            self._closed = True

    def _check_open(self) -> None:
        if self._closed:
            raise BagError(f'bag {self.path} is closed')

    def __enter__(self) -> 'BagWriter':
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        if exc_type is None or issubclass(exc_type, (KeyboardInterrupt, SystemExit)):
            self.close()
        else:
            self.abort()
        return False


def type_description_hash_or_empty(msgtype: str) -> str:
    try:
        return type_description_hash(msgtype)
    except BagError:
        return ''


# --------------------------------------------------------------------------------------
# Reading: info
# --------------------------------------------------------------------------------------

@dataclass
class TopicSummary:
    name: str
    type: str
    count: int
    serialization_format: str = SERIALIZATION_FORMAT
    mcap_count: int | None = None


@dataclass
class BagInfo:
    """What ``info`` prints; ``problems`` lists any inconsistency found."""

    path: Path
    files: list[str]
    size_bytes: int
    storage_identifier: str
    ros_distro: str
    starting_time: int
    duration: int
    message_count: int
    topics: list[TopicSummary]
    finalized: bool
    problems: list[str] = field(default_factory=list)


def _mcap_files(bag_dir: Path) -> list[Path]:
    meta = bag_dir / 'metadata.yaml'
    if meta.exists():
        info = yaml.safe_load(meta.read_text())['rosbag2_bagfile_information']
        return [bag_dir / Path(p).name for p in info['relative_file_paths']]
    files = sorted(p for p in bag_dir.glob('*.mcap'))
    if not files:
        raise BagError(f'{bag_dir}: no metadata.yaml and no .mcap file')
    return files


def mcap_summary(path: str | os.PathLike):
    """The summary section of an MCAP file, or None when the file was not finalized."""
    with open(path, 'rb') as stream:
        try:
            return make_reader(stream).get_summary()
        except (McapError, struct.error, OSError, ValueError):
            return None


def read_bag_info(path: str | os.PathLike) -> BagInfo:
    """Metadata of a bag directory, cross-checked against the MCAP summary."""
    bag_dir = Path(path)
    if not bag_dir.is_dir():
        raise BagError(f'{bag_dir} is not a bag directory')
    files = _mcap_files(bag_dir)
    problems: list[str] = []
    summaries = {}
    for f in files:
        if not f.exists():
            problems.append(f'{f.name}: missing')
            continue
        summaries[f.name] = mcap_summary(f)
        if summaries[f.name] is None:
            problems.append(f'{f.name}: no MCAP summary (writer killed?); run '
                            f'`python -m finger_bringup.bag recover {bag_dir}`')
    size = sum(f.stat().st_size for f in files if f.exists())
    mcap_counts: dict[str, int] = {}
    for summary in summaries.values():
        if summary is None or summary.statistics is None:
            continue
        for cid, n in summary.statistics.channel_message_counts.items():
            topic = summary.channels[cid].topic
            mcap_counts[topic] = mcap_counts.get(topic, 0) + n
        for channel in summary.channels.values():
            mcap_counts.setdefault(channel.topic, 0)
    meta_path = bag_dir / 'metadata.yaml'
    if meta_path.exists():
        meta = yaml.safe_load(meta_path.read_text())['rosbag2_bagfile_information']
        topics = [TopicSummary(t['topic_metadata']['name'], t['topic_metadata']['type'],
                               int(t['message_count']),
                               t['topic_metadata']['serialization_format'])
                  for t in meta['topics_with_message_count']]
        start = int(meta['starting_time']['nanoseconds_since_epoch'])
        duration = int(meta['duration']['nanoseconds'])
        count = int(meta['message_count'])
        storage, distro = meta['storage_identifier'], meta.get('ros_distro', '')
    else:
        problems.append('metadata.yaml: missing')
        topics, start, duration, count, storage, distro = [], 0, 0, 0, STORAGE_ID, ''
        for summary in summaries.values():
            if summary is None:
                continue
            for channel in summary.channels.values():
                schema = summary.schemas.get(channel.schema_id)
                topics.append(TopicSummary(channel.topic, schema.name if schema else '',
                                           mcap_counts.get(channel.topic, 0),
                                           channel.message_encoding))
            if summary.statistics:
                start = summary.statistics.message_start_time
                duration = summary.statistics.message_end_time - start
                count = summary.statistics.message_count
    finalized = bool(summaries) and all(s is not None for s in summaries.values())
    if not finalized and not topics:
        for f, summary in summaries.items():
            if summary is None:
                counts, _, _ = scan_mcap(bag_dir / f)
                for name, n in counts.items():
                    topics.append(TopicSummary(name, '?', n, SERIALIZATION_FORMAT))
                count = sum(t.count for t in topics)
        problems.append('counts above are the messages in intact chunks (recoverable)')
    for t in topics:
        if finalized:
            t.mcap_count = mcap_counts.get(t.name, 0)
            if t.mcap_count != t.count:
                problems.append(f'{t.name}: metadata.yaml counts {t.count} messages, '
                                f'the MCAP summary {t.mcap_count}')
    return BagInfo(bag_dir, [f.name for f in files], size, storage, distro, start, duration,
                   count, topics, finalized, problems)


def _human_size(n: int) -> str:
    for unit in ('B', 'KiB', 'MiB', 'GiB'):
        if n < 1024 or unit == 'GiB':
            return f'{n:.1f} {unit}' if unit != 'B' else f'{n} B'
        n /= 1024
    return f'{n} B'  # pragma: no cover


def _format_time(ns: int) -> str:
    sec = ns / 1e9
    stamp = time.strftime('%b %e %Y %H:%M:%S', time.localtime(ns // 1_000_000_000))
    return f'{stamp}.{(ns // 1_000_000) % 1000:03d} ({sec:.3f})'


def format_bag_info(info: BagInfo) -> str:
    """Text in the layout of ``ros2 bag info``."""
    pad = ' ' * 19
    lines = [
        '',
        f'Files:             {(chr(10) + pad).join(info.files)}',
        f'Bag size:          {_human_size(info.size_bytes)}',
        f'Storage id:        {info.storage_identifier}',
        f'ROS Distro:        {info.ros_distro}',
        f'Duration:          {info.duration / 1e9:.3f}s',
        f'Start:             {_format_time(info.starting_time)}',
        f'End:               {_format_time(info.starting_time + info.duration)}',
        f'Messages:          {info.message_count}',
    ]
    rows = [f'Topic: {t.name} | Type: {t.type} | Count: {t.count} | '
            f'Serialization Format: {t.serialization_format}' for t in info.topics]
    lines.append('Topic information: ' + (('\n' + pad).join(rows) if rows else ''))
    lines.append('Service:           0')
    lines.append('Service information: ')
    if not info.finalized:
        state = 'MISSING (not finalized)'
    elif info.problems:
        state = 'present'
    else:
        state = 'present, per-topic counts agree with metadata.yaml'
    lines.append(f'MCAP summary:      {state}')
    for problem in info.problems:
        lines.append(f'Problem:           {problem}')
    return '\n'.join(lines)


# --------------------------------------------------------------------------------------
# Recovery
# --------------------------------------------------------------------------------------

@dataclass
class RecoveryReport:
    """What :func:`recover_bag` did."""

    path: Path
    rewritten: bool
    chunks: int
    messages: int
    counts: dict[str, int]
    stopped_at: str
    dropped_bytes: int
    backup: Path | None


class _CountingReader:
    """File wrapper that remembers how far a reader got (offset of the last whole record)."""

    def __init__(self, stream):
        self._stream = stream
        self.pos = 0

    def read(self, n=-1):
        data = self._stream.read(n)
        self.pos += len(data)
        return data


def _scan_records(path: Path):
    """Yield every intact record of an MCAP file (chunks opened), then a (reason, offset).

    Reading stops at the first record that is incomplete or fails its CRC: everything
    before it is intact, because the writer only ever appends whole records.
    """
    with open(path, 'rb') as raw:
        stream = _CountingReader(raw)
        reader = StreamReader(stream, validate_crcs=True, emit_chunks=True,
                              record_size_limit=None)
        good = 0
        records = reader.records
        while True:
            try:
                record = next(records)
            except StopIteration:
                yield ('complete', stream.pos)
                return
            except EndOfFile:
                yield ('end of file inside a record (truncated)', good)
                return
            except Exception as exc:  # noqa: BLE001 - any damage ends the intact prefix
                yield (f'damaged record: {type(exc).__name__}: {exc}', good)
                return
            if isinstance(record, Chunk):
                try:
                    inner = breakup_chunk(record, validate_crc=True)
                except Exception as exc:  # noqa: BLE001
                    yield (f'damaged chunk: {type(exc).__name__}: {exc}', good)
                    return
                yield ('chunk', inner)
            else:
                yield record
            good = stream.pos
            if isinstance(record, Footer):
                yield ('complete', stream.pos)
                return


def scan_mcap(path: str | os.PathLike) -> tuple[dict[str, int], int, str]:
    """Messages per topic in the intact records of a (possibly unfinalized) MCAP file.

    Returns (counts, chunks, where reading stopped); what :func:`recover_bag` would keep.
    """
    topics: dict[int, str] = {}
    counts: dict[str, int] = {}
    chunks, stopped = 0, 'complete'

    def visit(record) -> None:
        if isinstance(record, Channel):
            topics.setdefault(record.id, record.topic)
            counts.setdefault(record.topic, 0)
        elif isinstance(record, Message) and record.channel_id in topics:
            counts[topics[record.channel_id]] += 1

    for item in _scan_records(Path(path)):
        if isinstance(item, tuple):
            if item[0] == 'chunk':
                chunks += 1
                for record in item[1]:
                    visit(record)
            else:
                stopped = item[0]
        else:
            visit(item)
    return counts, chunks, stopped


def recover_bag(path: str | os.PathLike, *, keep_backup: bool = True,
                chunk_size: int = DEFAULT_CHUNK_SIZE) -> RecoveryReport:
    """Make a bag whose writer was killed readable again.

    Reads the MCAP file front to back, keeping every intact record (all chunks completed
    before the kill), and rewrites it with summary, chunk and message indexes and the
    ``rosbag2`` metadata record; then writes ``metadata.yaml``. The original file is kept
    next to it as ``<file>.orig`` unless ``keep_backup`` is False. A bag whose MCAP file is
    already finalized is not rewritten; only a missing/stale metadata.yaml is rebuilt.
    """
    bag_dir = Path(path)
    if bag_dir.is_file() and bag_dir.suffix == '.mcap':
        bag_dir, files = bag_dir.parent, [bag_dir]
    else:
        if not bag_dir.is_dir():
            raise BagError(f'{bag_dir} is not a bag directory')
        files = sorted(bag_dir.glob('*.mcap'))
    if len(files) != 1:
        raise BagError(f'{bag_dir}: expected exactly one .mcap file, found '
                       f'{[f.name for f in files]}')
    src = files[0]
    summary = mcap_summary(src)
    if summary is not None and summary.statistics is not None:
        return _rebuild_metadata_from_summary(bag_dir, src, summary)

    suffix = '.recovering'
    tmp = src.with_name(src.name + suffix)
    tmp.unlink(missing_ok=True)
    out = BagWriter(bag_dir, chunk_size=chunk_size, _file_name=src.name, _new_dir=False,
                    _write_suffix=suffix)
    schema_ids: dict[int, int] = {}
    schemas: dict[int, Schema] = {}
    channel_ids: dict[int, int] = {}
    pending: dict[int, Channel] = {}
    chunks = 0
    stopped, good_end = 'complete', 0

    def add_schema(s: Schema) -> None:
        schemas.setdefault(s.id, s)

    def add_channel(c: Channel) -> None:
        if c.id in channel_ids:
            return
        schema = schemas.get(c.schema_id)
        if schema is None:
            pending[c.id] = c
            return
        qos = _parse_qos_profiles(c.metadata.get('offered_qos_profiles'))
        channel_ids[c.id] = out.add_topic(
            c.topic, schema.name, offered_qos_profiles=qos,
            type_description_hash=c.metadata.get('topic_type_hash', ''),
            definition=schema.data.decode('utf-8'), schema_encoding=schema.encoding,
            stamped=False)

    def add_message(m: Message) -> None:
        if m.channel_id not in channel_ids and m.channel_id in pending:
            add_channel(pending.pop(m.channel_id))
        if m.channel_id in channel_ids:
            out.write_at(channel_ids[m.channel_id], m.data, m.log_time, m.publish_time,
                         m.sequence)

    try:
        for item in _scan_records(src):
            if isinstance(item, tuple):
                kind, payload = item
                if kind == 'chunk':
                    chunks += 1
                    for record in payload:
                        if isinstance(record, Schema):
                            add_schema(record)
                        elif isinstance(record, Channel):
                            add_channel(record)
                        elif isinstance(record, Message):
                            add_message(record)
                    out.flush()  # keep the original chunk boundaries
                else:
                    stopped, good_end = kind, payload
                continue
            if isinstance(item, Schema):
                add_schema(item)
            elif isinstance(item, Channel):
                add_channel(item)
            elif isinstance(item, Message):
                add_message(item)
            elif isinstance(item, Metadata) and item.name != 'rosbag2':
                out._mcap.add_metadata(item.name, dict(item.metadata))
            elif isinstance(item, (Header, DataEnd)):
                pass
        out.custom_data = {'recovered_from': src.name, 'recovery_stopped_at': stopped}
        metadata = out.close(write_metadata=False)
    except BaseException:
        out.abort()
        tmp.unlink(missing_ok=True)
        raise
    dropped = src.stat().st_size - good_end
    backup = None
    if keep_backup:
        backup = src.with_name(src.name + '.orig')
        n = 1
        while backup.exists():
            backup = src.with_name(f'{src.name}.orig{n}')
            n += 1
        os.replace(src, backup)
    os.replace(tmp, src)
    _write_metadata_yaml(bag_dir, metadata)
    return RecoveryReport(bag_dir, True, chunks, metadata['message_count'],
                          {t['topic_metadata']['name']: t['message_count']
                           for t in metadata['topics_with_message_count']},
                          stopped, dropped, backup)


def _rebuild_metadata_from_summary(bag_dir: Path, src: Path, summary) -> RecoveryReport:
    stats = summary.statistics
    topics = []
    for cid, channel in sorted(summary.channels.items()):
        schema = summary.schemas.get(channel.schema_id)
        topics.append({'name': channel.topic, 'type': schema.name if schema else '',
                       'serialization_format': channel.message_encoding,
                       'offered_qos_profiles': _parse_qos_profiles(
                           channel.metadata.get('offered_qos_profiles')),
                       'type_description_hash': channel.metadata.get('topic_type_hash', ''),
                       'message_count': stats.channel_message_counts.get(cid, 0)})
    start = stats.message_start_time if stats.message_count else 0
    duration = (stats.message_end_time - start) if stats.message_count else 0
    custom = None
    with open(src, 'rb') as stream:
        for record in make_reader(stream).iter_metadata():
            if record.name == 'rosbag2' and 'serialized_metadata' in record.metadata:
                old = yaml.safe_load(record.metadata['serialized_metadata']) or {}
                custom = old.get('custom_data')
    metadata = bag_metadata(file_name=src.name, topics=topics, starting_time=start,
                            duration=duration, custom_data=custom)
    _write_metadata_yaml(bag_dir, metadata)
    return RecoveryReport(bag_dir, False, len(summary.chunk_indexes), stats.message_count,
                          {t['name']: t['message_count'] for t in topics}, 'complete', 0, None)


# --------------------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------------------

def main(argv: Iterable[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog='python -m finger_bringup.bag',
        description='Inspect or recover rosbag2 MCAP bags written by the finger recorder.')
    sub = parser.add_subparsers(dest='command', required=True)
    p_info = sub.add_parser('info', help='print a summary like `ros2 bag info`')
    p_info.add_argument('bag', help='bag directory')
    p_rec = sub.add_parser(
        'recover', help='rebuild summary, index and metadata.yaml after a crash (SIGKILL)')
    p_rec.add_argument('bag', help='bag directory (or its .mcap file)')
    p_rec.add_argument('--no-backup', action='store_true',
                       help='delete the damaged original instead of keeping <file>.orig')
    args = parser.parse_args(list(argv) if argv is not None else None)
    try:
        if args.command == 'info':
            info = read_bag_info(args.bag)
            print(format_bag_info(info))
            return 1 if info.problems else 0
        report = recover_bag(args.bag, keep_backup=not args.no_backup)
        if report.rewritten:
            print(f'recovered {report.messages} messages in {report.chunks} chunks into '
                  f'{report.path / _mcap_files(report.path)[0].name}')
            print(f'reading stopped at: {report.stopped_at}; {report.dropped_bytes} bytes '
                  'after the last intact record dropped')
            if report.backup:
                print(f'original kept as {report.backup}')
        else:
            print(f'MCAP file already finalized ({report.messages} messages); '
                  'metadata.yaml rebuilt from its summary')
        for name, n in report.counts.items():
            print(f'  {name}: {n}')
        return 0
    except (BagError, OSError, yaml.YAMLError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2


if __name__ == '__main__':
    sys.exit(main())
