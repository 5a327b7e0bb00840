"""The MCAP file layer under :class:`~finger_bringup.bag.writer.BagWriter`.

``_LeanWriter`` (the ``mcap`` library's writer with a one-``struct.pack`` message path and a
rollback to the last complete chunk), ``_UnbufferedFile`` (every chunk reaches the OS the
moment it is complete; a SIGKILL loses only the chunk in progress) and ``SpaceReserve``
(disk space held back so that a full disk still leaves room to close the file).
"""
from __future__ import annotations

import copy
import errno
import os
import struct
from collections import defaultdict
from pathlib import Path

from mcap.records import MessageIndex
from mcap.writer import LIBRARY_IDENTIFIER, Writer

#: rosbag2's MCAP plugin default chunk size (mcap::McapWriterOptions::chunkSize), bytes.
DEFAULT_CHUNK_SIZE = 768 * 1024
LIBRARY = f'finger_bringup.bag; {LIBRARY_IDENTIFIER}'
#: Errors that mean "the disk (or the quota) is full".
DISK_FULL_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT})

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

    def snapshot(self):
        """The writer's statistics now (call it when a chunk is complete)."""
        stats = copy.copy(self._Writer__statistics)
        stats.channel_message_counts = defaultdict(int, stats.channel_message_counts)
        return stats

    def rollback(self, snapshot, end: int) -> None:
        """Forget everything after offset ``end``, where ``snapshot`` was taken.

        Used when writing a chunk failed (disk full): the chunk in progress and any
        half-written record are dropped, and so are index entries of records not wholly
        before ``end``; :meth:`finish` then closes the file at the last complete chunk.
        """
        stats = copy.copy(snapshot)
        stats.channel_message_counts = defaultdict(int, snapshot.channel_message_counts)
        self._Writer__chunk_builder.reset()
        self._Writer__record_builder.end()
        chunks = self._Writer__chunk_indices
        chunks[:] = [c for c in chunks if c.chunk_start_offset + c.chunk_length <= end]
        metadata = self._Writer__metadata_indexes
        metadata[:] = [m for m in metadata if m.offset + m.length <= end]
        stats.chunk_count = len(chunks)
        stats.metadata_count = len(metadata)
        self._Writer__statistics = stats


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

    def truncate(self, size: int) -> None:
        """Cut the file back to ``size`` bytes (a record boundary) and write from there."""
        os.ftruncate(self._fd, size)
        os.lseek(self._fd, size, os.SEEK_SET)
        self._pos = size

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


class SpaceReserve:
    """A hidden file of zeros (``.<name>.reserve``) holding disk space for closing a file.

    When a write fails with ENOSPC the reserve is deleted and the space it held takes the
    summary, the indexes and metadata.yaml. :meth:`ensure` grows it with the file's index.
    """

    def __init__(self, path: Path, size: int):
        self.path = path
        self.size = 0
        self.ensure(size)

    def ensure(self, size: int) -> None:
        """Hold at least ``size`` bytes (OSError ENOSPC if the disk cannot give them)."""
        if size <= self.size:
            return
        fd = os.open(self.path, os.O_WRONLY | os.O_CREAT, 0o644)
        try:
            try:
                os.posix_fallocate(fd, 0, size)
            except OSError as exc:
                if exc.errno in DISK_FULL_ERRNOS:
                    raise
                os.lseek(fd, self.size, os.SEEK_SET)  # no fallocate: write the zeros
                os.write(fd, bytes(size - self.size))
        finally:
            os.close(fd)
        self.size = size

    def release(self) -> None:
        """Give the space back (delete the file)."""
        self.path.unlink(missing_ok=True)
        self.size = 0
