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
from .definitions import (DEFINITION_SEPARATOR, _share_directory, is_stamped,  # noqa: F401
                          message_definition, stamp_ns, type_description_hash,
                          type_description_hash_or_empty)
from .errors import BagError, BagExistsError, BagFullError  # noqa: F401
from .mcap_file import DEFAULT_CHUNK_SIZE, LIBRARY, _LeanWriter  # noqa: F401
from .metadata import (INFINITE_NS, ROS_DISTRO, ROSBAG2_VERSION, SERIALIZATION_FORMAT,  # noqa: F401
                       STORAGE_ID, bag_metadata, dump_yaml, qos_profile_dict, qos_profiles_yaml)
from .scan import mcap_summary, scan_mcap, topic_time_ranges  # noqa: F401
from .writer import BagWriter, WriterStats  # noqa: F401
from .info import BagInfo, TopicSummary, format_bag_info, read_bag_info  # noqa: F401
from .recovery import RecoveryReport, recover_bag  # noqa: F401
from .resume import resume_writer  # noqa: F401
from .cli import main  # noqa: F401
