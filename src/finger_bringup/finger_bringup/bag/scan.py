"""Reading MCAP files record by record: the intact prefix of a damaged file, summaries,
the bag's file list and each topic's first and last log time in a file."""
from __future__ import annotations

import os
import re
import struct
from pathlib import Path

from mcap.data_stream import ReadDataStream
from mcap.exceptions import EndOfFile, McapError
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Footer, Message
from mcap.stream_reader import StreamReader, breakup_chunk

from .errors import BagError
from .metadata import read_metadata_yaml

_INDEX_RE = re.compile(r'_(\d+)\.mcap$')


def file_index(path: Path) -> int:
    """The N of ``<bag>_N.mcap`` (-1 when the name has no index)."""
    match = _INDEX_RE.search(Path(path).name)
    return int(match.group(1)) if match else -1


def mcap_files_on_disk(bag_dir: Path) -> list[Path]:
    """The ``.mcap`` files of a bag directory, in file-index order."""
    return sorted(Path(bag_dir).glob('*.mcap'), key=lambda p: (file_index(p), p.name))


def bag_files(bag_dir: Path) -> list[Path]:
    """The files of a bag: as metadata.yaml lists them, else the ``.mcap`` files present."""
    meta = read_metadata_yaml(bag_dir)
    if meta is not None:
        return [bag_dir / Path(p).name for p in meta['relative_file_paths']]
    files = mcap_files_on_disk(bag_dir)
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



class _CountingReader:
    """File wrapper that remembers how far a reader got (offset of the last whole record)."""

    def __init__(self, stream):
        self._stream = stream
        self.pos = 0

    def read(self, n=-1):
        data = self._stream.read(n)
        self.pos += len(data)
        return data


def scan_records(path: Path):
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

    for item in scan_records(Path(path)):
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




def _read_chunk(stream, index) -> list:
    stream.seek(index.chunk_start_offset + 9)  # opcode (1 byte) and record length (8)
    return breakup_chunk(Chunk.read(ReadDataStream(stream)), validate_crc=True)


def topic_time_ranges(path: str | os.PathLike) -> tuple[dict[str, int], dict[str, int]]:
    """``({topic: first log time}, {topic: last log time})`` of a finalized MCAP file.

    Reads only the chunks where a topic's messages begin or end (found through the chunk
    indexes), not the whole file. BagError if the file has no summary.
    """
    with open(path, 'rb') as stream:
        summary = make_reader(stream).get_summary()
        if summary is None:
            raise BagError(f'{path}: no MCAP summary (run recover first)')
        chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)  # as written
        first_chunk: dict[int, int] = {}
        last_chunk: dict[int, int] = {}
        for i, index in enumerate(chunks):
            channels = index.message_index_offsets or summary.channels  # no index: any
            for cid in channels:
                first_chunk.setdefault(cid, i)
                last_chunk[cid] = i
        first: dict[str, int] = {}
        last: dict[str, int] = {}
        for i in sorted(set(first_chunk.values()) | set(last_chunk.values())):
            for record in _read_chunk(stream, chunks[i]):
                if not isinstance(record, Message) or record.channel_id not in summary.channels:
                    continue
                topic = summary.channels[record.channel_id].topic
                if first_chunk.get(record.channel_id) == i:
                    first[topic] = min(record.log_time, first.get(topic, record.log_time))
                if last_chunk.get(record.channel_id) == i:
                    last[topic] = max(record.log_time, last.get(topic, record.log_time))
    return first, last
