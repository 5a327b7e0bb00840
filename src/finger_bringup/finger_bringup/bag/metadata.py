"""rosbag2 metadata (version 9): the YAML layout, QoS profiles, files, gaps and publishers.

``metadata.yaml`` has the fields and the layout rosbag2 Jazzy (yaml-cpp) writes. A bag may
hold several MCAP files (``relative_file_paths`` and ``files``, as a split rosbag2 bag); a
recorder restarted with ``resume`` adds one. What rosbag2 has no field for is stored in
``custom_data`` (a string -> string map in rosbag2), as compact JSON under these keys:

``gaps``
    ``[{"after": file, "before": file, "start_ns": t0, "end_ns": t1,
    "topics": {topic: [last_ns_before, first_ns_after]}}]``: of each topic, what is stamped
    strictly between its two times may be missing, nothing else (None: the topic has no
    message on that side, so everything before its first / after its last may be missing).
    ``start_ns``/``end_ns`` span the topics that are on both sides.
``recovered_files``
    ``{file: where reading stopped}`` for files rebuilt after their writer was killed.
``publishers``
    ``{topic: {node: n}}``: every node (fully qualified name) seen publishing on the
    topic, and the most publishers of that name seen on it at once. ``n > 1`` means two
    nodes of the same name (another graph on the same ROS domain).
"""
from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Mapping, Sequence

import yaml

ROSBAG2_VERSION = 9
ROS_DISTRO = 'jazzy'
STORAGE_ID = 'mcap'
SERIALIZATION_FORMAT = 'cdr'
#: RMW_DURATION_INFINITE as rosbag2 writes it: {sec: 9223372036, nsec: 854775807}.
INFINITE_NS = 2**63 - 1
#: custom_data keys this package derives (see the module docstring).
GAPS_KEY, RECOVERED_KEY, PUBLISHERS_KEY = 'gaps', 'recovered_files', 'publishers'
#: custom_data keys of a single recovered file (kept as they were before multi-file bags).
RECOVERED_FROM_KEY, RECOVERY_STOPPED_KEY = 'recovered_from', 'recovery_stopped_at'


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


def parse_qos_profiles(text: str | None) -> list[dict]:
    """The list of profiles in a channel's ``offered_qos_profiles`` string ([] if none)."""
    if not text:
        return []
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        return []
    return value if isinstance(value, list) else []


def bag_metadata(*, file_name: str, topics: Sequence[Mapping], starting_time: int,
                 duration: int, custom_data: Mapping[str, str] | None = None) -> dict:
    """The ``rosbag2_bagfile_information`` mapping (rosbag2 version 9) of one MCAP file.

    ``topics``: mappings with name, type, offered_qos_profiles (list of
    :func:`qos_profile_dict`), type_description_hash and message_count. Several files are
    joined with :func:`combine_metadata`.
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


def json_value(data) -> str:
    """A custom_data value: compact JSON (custom_data is a string map in rosbag2)."""
    return json.dumps(data, separators=(',', ':'), sort_keys=True)


def custom_json(metadata: Mapping, key: str, default):
    """The JSON value of ``custom_data[key]`` (``default`` if absent or unreadable)."""
    text = (metadata.get('custom_data') or {}).get(key)
    try:
        return json.loads(text) if text else default
    except ValueError:
        return default


def merge_publishers(*records: Mapping) -> dict:
    """``{topic: {node: n}}`` records joined, keeping the largest ``n`` of each node."""
    out: dict[str, dict[str, int]] = {}
    for record in records:
        for topic, nodes in record.items():
            mine = out.setdefault(topic, {})
            for node, n in nodes.items():
                mine[node] = max(int(n), mine.get(node, 0))
    return out


def gap_record(after: str, before: str, last: Mapping[str, int],
               first: Mapping[str, int]) -> dict:
    """The gap between two consecutive files of a bag (see the module docstring).

    ``last``: per topic the latest log time in ``after``; ``first``: the earliest in
    ``before``. Per topic ``[last, first]``, with None for a side the topic is not on; a
    topic on both sides with ``first <= last`` (a latched sample delivered again to the
    restarted recorder) has no gap and is left out. ``start_ns``/``end_ns`` span the topics
    on both sides (or, if there is none, the latest time before and the earliest after).
    """
    topics: dict[str, list] = {}
    for topic in sorted(set(last) | set(first)):
        before_ns, after_ns = last.get(topic), first.get(topic)
        if before_ns is None or after_ns is None or after_ns > before_ns:
            topics[topic] = [before_ns, after_ns]
    both = [v for v in topics.values() if None not in v]
    if both:
        start = min(v[0] for v in both)
        end = max(v[1] for v in both)
    else:
        start = max(last.values()) if last else None
        end = min(first.values()) if first else None
    return {'after': after, 'before': before, 'start_ns': start, 'end_ns': end,
            'topics': topics}


def _file_custom(metadata: Mapping) -> tuple[dict, dict, dict, list]:
    """custom_data of one (possibly combined) metadata mapping, split into its parts:
    (plain keys, recovered files, publishers, gaps)."""
    custom = dict(metadata.get('custom_data') or {})
    recovered = custom_json(metadata, RECOVERED_KEY, {})
    if RECOVERY_STOPPED_KEY in custom:
        recovered[custom.get(RECOVERED_FROM_KEY, metadata['relative_file_paths'][0])] = \
            custom[RECOVERY_STOPPED_KEY]
    publishers = custom_json(metadata, PUBLISHERS_KEY, {})
    gaps = custom_json(metadata, GAPS_KEY, [])
    for key in (RECOVERED_KEY, PUBLISHERS_KEY, GAPS_KEY, RECOVERED_FROM_KEY,
                RECOVERY_STOPPED_KEY):
        custom.pop(key, None)
    return custom, recovered, publishers, gaps


def combine_metadata(previous: Mapping, own: Mapping, gap: Mapping | None) -> dict:
    """The metadata of a bag whose files are ``previous``'s, then ``own``'s (one file).

    Files and their paths are concatenated, per-topic counts added (a topic's QoS and hash
    are the first file's), start and duration span all files; custom_data joins the plain
    keys (``own`` wins), the recovered files, the publishers and the gaps (``gap`` last).
    """
    topics: dict[str, dict] = {}
    for meta in (previous, own):
        for entry in meta['topics_with_message_count']:
            name = entry['topic_metadata']['name']
            if name in topics:
                topics[name]['message_count'] += int(entry['message_count'])
            else:
                topics[name] = {'topic_metadata': dict(entry['topic_metadata']),
                                'message_count': int(entry['message_count'])}
    files = [dict(f) for f in previous['files']] + [dict(f) for f in own['files']]
    spans = [(int(f['starting_time']['nanoseconds_since_epoch']),
              int(f['starting_time']['nanoseconds_since_epoch'])
              + int(f['duration']['nanoseconds'])) for f in files if int(f['message_count'])]
    start = min((s for s, _ in spans), default=0)
    end = max((e for _, e in spans), default=start)
    plain_prev, rec_prev, pub_prev, gaps_prev = _file_custom(previous)
    plain_own, rec_own, pub_own, _ = _file_custom(own)
    custom = {**plain_prev, **plain_own}
    recovered = {**rec_prev, **rec_own}
    publishers = merge_publishers(pub_prev, pub_own)
    gaps = gaps_prev + ([dict(gap)] if gap is not None else [])
    if recovered:
        custom[RECOVERED_KEY] = json_value(recovered)
    if publishers:
        custom[PUBLISHERS_KEY] = json_value(publishers)
    if gaps:
        custom[GAPS_KEY] = json_value(gaps)
    out = dict(own)
    out.update({
        'duration': {'nanoseconds': end - start},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': sum(t['message_count'] for t in topics.values()),
        'topics_with_message_count': list(topics.values()),
        'relative_file_paths': [f['path'] for f in files],
        'files': files,
        'custom_data': custom or None,
    })
    return out


def write_metadata_yaml(bag_dir: Path, metadata: dict) -> None:
    """Write ``metadata.yaml`` atomically (temporary file, fsync, rename)."""
    path = Path(bag_dir) / 'metadata.yaml'
    tmp = path.with_suffix('.yaml.tmp')
    try:
        with open(tmp, 'w', encoding='utf-8') as out:
            out.write(dump_yaml({'rosbag2_bagfile_information': metadata}))
            out.flush()
            os.fsync(out.fileno())
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    os.replace(tmp, path)


def read_metadata_yaml(bag_dir: Path) -> dict | None:
    """``rosbag2_bagfile_information`` of ``bag_dir/metadata.yaml`` (None if there is none)."""
    path = Path(bag_dir) / 'metadata.yaml'
    if not path.exists():
        return None
    return yaml.safe_load(path.read_text())['rosbag2_bagfile_information']
