"""rosbag2-compatible MCAP bags: write, inspect, recover and resume (no rclpy needed).

A bag is a directory, as ``ros2 bag record -s mcap`` (ROS 2 Jazzy) writes it::

    <bag>/metadata.yaml       rosbag2 metadata, version 9
    <bag>/<bag>_0.mcap        MCAP files: profile ``ros2``, ``ros2msg`` schemas,
    <bag>/<bag>_1.mcap ...    ``cdr`` channels, zstd-compressed chunks, full summary

One job per module:

* :mod:`.definitions`: message definitions (as rosbag2 builds them), RIHS01 type hashes,
  stamps;
* :mod:`.metadata`: metadata.yaml in rosbag2's layout, several files, gaps, publishers;
* :mod:`.mcap_file`, :mod:`.writer`: :class:`BagWriter` (log time = the message's own
  stamp; each chunk reaches the OS when complete; a full disk closes the file at its last
  complete chunk, :class:`BagFullError`);
* :mod:`.scan`, :mod:`.info`: reading, ``info`` (like ``ros2 bag info``);
* :mod:`.recovery`, :mod:`.resume`: ``recover`` after a SIGKILL (in place or ``--output``),
  and the next file of a bag whose recorder was restarted;
* :mod:`.cli`: ``python -m finger_bringup.bag info|recover ...``.

See docs/recording.md.
"""
from .cli import main
from .definitions import (DEFINITION_SEPARATOR, _share_directory, is_stamped, message_definition,
                          stamp_ns, type_description_hash, type_description_hash_or_empty)
from .errors import BagError, BagExistsError, BagFullError
from .info import BagInfo, TopicSummary, format_bag_info, read_bag_info
from .mcap_file import DEFAULT_CHUNK_SIZE, LIBRARY, _LeanWriter
from .metadata import (INFINITE_NS, ROS_DISTRO, ROSBAG2_VERSION, SERIALIZATION_FORMAT, STORAGE_ID,
                       bag_metadata, dump_yaml, qos_profile_dict, qos_profiles_yaml)
from .recovery import RecoveryReport, recover_bag
from .resume import resume_writer
from .scan import mcap_summary, scan_mcap, topic_time_ranges
from .writer import BagWriter, WriterStats

__all__ = [
    'DEFAULT_CHUNK_SIZE', 'DEFINITION_SEPARATOR', 'INFINITE_NS', 'LIBRARY', 'ROSBAG2_VERSION',
    'ROS_DISTRO', 'SERIALIZATION_FORMAT', 'STORAGE_ID', 'BagError', 'BagExistsError',
    'BagFullError', 'BagInfo', 'BagWriter', 'RecoveryReport', 'TopicSummary', 'WriterStats',
    '_LeanWriter', '_share_directory', 'bag_metadata', 'dump_yaml', 'format_bag_info',
    'is_stamped', 'main', 'mcap_summary', 'message_definition', 'qos_profile_dict',
    'qos_profiles_yaml', 'read_bag_info', 'recover_bag', 'resume_writer', 'scan_mcap',
    'stamp_ns', 'topic_time_ranges', 'type_description_hash', 'type_description_hash_or_empty',
]
