"""Resume a bag: after its writer died, write the next file of the same bag.

:func:`resume_writer` first recovers every file of the bag that has no summary (the file
of the killed writer) and writes ``metadata.yaml`` for the files so far, then opens
``<bag>_<N+1>.mcap``. When that writer closes, metadata.yaml lists every file and, in
``custom_data['gaps']``, the gap between the last old file and the new one (metadata.py).
"""
from __future__ import annotations

import os
from pathlib import Path

from .metadata import read_metadata_yaml
from .recovery import RecoveryReport, recover_bag
from .scan import file_index, mcap_files_on_disk, topic_time_ranges
from .writer import BagWriter, PreviousFiles


def resume_writer(path: str | os.PathLike, **writer_options) -> tuple[BagWriter,
                                                                       RecoveryReport | None]:
    """A :class:`BagWriter` for the next file of the bag at ``path``.

    A missing directory, or one without ``.mcap`` files, is simply started (the report is
    then None). ``writer_options`` are BagWriter's (chunk_size, custom_data, ...).
    """
    bag_dir = Path(path)
    if not bag_dir.is_dir():
        return BagWriter(bag_dir, **writer_options), None
    files = mcap_files_on_disk(bag_dir)
    if not files:
        return BagWriter(bag_dir, _new_dir=False, **writer_options), None
    report = recover_bag(bag_dir)
    previous = PreviousFiles(read_metadata_yaml(bag_dir), topic_time_ranges(files[-1])[1])
    index = max(file_index(f) for f in files) + 1
    writer = BagWriter(bag_dir, previous=previous, _file_name=f'{bag_dir.name}_{index}.mcap',
                       _new_dir=False, **writer_options)
    return writer, report
