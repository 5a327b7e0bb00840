"""``info``: what ``ros2 bag info`` prints, cross-checked against the MCAP summaries, plus
the gaps between the bag's files and the nodes that published (metadata.py's custom_data)."""
from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path

from .errors import BagError
from .metadata import (GAPS_KEY, PUBLISHERS_KEY, SERIALIZATION_FORMAT, STORAGE_ID, custom_json,
                       read_metadata_yaml)
from .scan import bag_files, mcap_summary, scan_mcap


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
    gaps: list[dict] = field(default_factory=list)
    publishers: dict[str, dict[str, int]] = field(default_factory=dict)


def read_bag_info(path: str | os.PathLike) -> BagInfo:
    """Metadata of a bag directory, cross-checked against the MCAP summary."""
    bag_dir = Path(path)
    if not bag_dir.is_dir():
        raise BagError(f'{bag_dir} is not a bag directory')
    files = bag_files(bag_dir)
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
    meta = read_metadata_yaml(bag_dir)
    gaps, publishers = [], {}
    if meta is not None:
        gaps = custom_json(meta, GAPS_KEY, [])
        publishers = custom_json(meta, PUBLISHERS_KEY, {})
        listed = {f.name for f in files}
        for extra in sorted(p.name for p in bag_dir.glob('*.mcap') if p.name not in listed):
            problems.append(f'{extra}: not in metadata.yaml (its writer is running or was '
                            f'killed); run `python -m finger_bringup.bag recover {bag_dir}`')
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
    for topic, nodes in publishers.items():
        for node, n in nodes.items():
            if int(n) > 1:
                problems.append(f'{topic}: {n} publishers named {node} at once (a second '
                                'graph on the same ROS domain?)')
    return BagInfo(bag_dir, [f.name for f in files], size, storage, distro, start, duration,
                   count, topics, finalized, problems, gaps, publishers)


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


def _seconds(ns) -> str:
    return '?' if ns is None else f'{ns / 1e9:.3f} s'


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
    for gap in info.gaps:
        lines.append(f'Gap:               {gap["after"]} -> {gap["before"]}: log time '
                     f'{_seconds(gap["start_ns"])} to {_seconds(gap["end_ns"])} '
                     '(messages in between may be missing)')
    for topic, nodes in info.publishers.items():
        names = ', '.join(node if int(n) == 1 else f'{node} (x{n} at once)'
                          for node, n in sorted(nodes.items()))
        lines.append(f'Publishers:        {topic}: {names}')
    for problem in info.problems:
        lines.append(f'Problem:           {problem}')
    return '\n'.join(lines)
