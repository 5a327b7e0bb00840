"""finger_bringup.bag: rosbag2 (v9) MCAP bags without ROS processes.

Messages are serialized with the rosbags typestore (ROS2_JAZZY), written with BagWriter,
and read back with the two independent readers (rosbags' rosbag2 Reader, and mcap with
mcap_ros2's decoder). Crash safety is checked on truncated copies of a bag at many offsets
and on a writer process killed with SIGKILL.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
import yaml

from finger_bringup import bag as bagmod
from finger_bringup.bag import (DEFINITION_SEPARATOR, BagExistsError, BagWriter, format_bag_info,
                                is_stamped, message_definition, qos_profile_dict,
                                read_bag_info, recover_bag, type_description_hash)

GRAPH_TYPES = sorted({
    'rosgraph_msgs/msg/Clock', 'sensor_msgs/msg/JointState', 'geometry_msgs/msg/WrenchStamped',
    'geometry_msgs/msg/PoseStamped', 'geometry_msgs/msg/PointStamped',
    'diagnostic_msgs/msg/DiagnosticArray'})
TOPICS = {'/clock': 'rosgraph_msgs/msg/Clock', '/joint_states': 'sensor_msgs/msg/JointState',
          '/fingertip_wrench': 'geometry_msgs/msg/WrenchStamped',
          '/environment_pose': 'geometry_msgs/msg/PoseStamped',
          '/fingertip_reference': 'geometry_msgs/msg/PointStamped',
          '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray'}
MS = 1_000_000


@pytest.fixture(scope='module')
def typestore():
    from rosbags.typesys import Stores, get_typestore
    return get_typestore(Stores.ROS2_JAZZY)


def make(ts, msgtype: str, k: int):
    """A message of ``msgtype`` for step k (stamp k ms), as a rosbags object."""
    import numpy as np
    T = ts.types
    stamp = T['builtin_interfaces/msg/Time'](sec=k // 1000, nanosec=(k % 1000) * MS)
    header = T['std_msgs/msg/Header'](stamp=stamp, frame_id='finger_base')
    vec = lambda x, y, z: T['geometry_msgs/msg/Vector3'](x=x, y=y, z=z)  # noqa: E731
    pt = lambda x, y, z: T['geometry_msgs/msg/Point'](x=x, y=y, z=z)  # noqa: E731
    f = 1e-3 * k
    if msgtype == 'rosgraph_msgs/msg/Clock':
        return T[msgtype](clock=stamp)
    if msgtype == 'sensor_msgs/msg/JointState':
        return T[msgtype](header=header, name=['j1_abduction', 'j2_mcp', 'j3_pip', 'j4_dip'],
                          position=np.array([f, f + 1, f + 2, f + 3]),
                          velocity=np.array([-f, 0.5, 0.25, 0.125]),
                          effort=np.array([f * f, 1.0, 2.0, 3.0]))
    if msgtype == 'geometry_msgs/msg/WrenchStamped':
        return T[msgtype](header=header, wrench=T['geometry_msgs/msg/Wrench'](
            force=vec(-3.0 + f, 6.0, 0.0), torque=vec(0.0, f, 0.0)))
    if msgtype == 'geometry_msgs/msg/PoseStamped':
        return T[msgtype](header=header, pose=T['geometry_msgs/msg/Pose'](
            position=pt(f, 0.0, 0.05),
            orientation=T['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0)))
    if msgtype == 'geometry_msgs/msg/PointStamped':
        return T[msgtype](header=header, point=pt(0.01, f, -0.02))
    if msgtype == 'diagnostic_msgs/msg/DiagnosticArray':
        status = T['diagnostic_msgs/msg/DiagnosticStatus'](
            level=0, name='hand_sim_node', message=f'step {k}', hardware_id='finger',
            values=[T['diagnostic_msgs/msg/KeyValue'](key='k', value=str(k))])
        return T[msgtype](header=header, status=[status])
    raise AssertionError(msgtype)


def plain(obj):
    """rosbags / mcap_ros2 decoded objects as nested dicts and lists (constants left out)."""
    import dataclasses
    if isinstance(obj, (bool, int, float, str)):
        return obj
    if dataclasses.is_dataclass(obj):
        names = [f.name for f in dataclasses.fields(obj)
                 if f.name != '__msgtype__' and not f.name.isupper()]
    elif hasattr(obj, '__slots__') and not isinstance(obj, (list, tuple)):
        names = [n for n in obj.__slots__ if not n.isupper()]
    else:
        return [plain(x) for x in obj]
    return {n: plain(getattr(obj, n)) for n in names}


def write_bag(path: Path, ts, steps: int, **kwargs) -> dict[str, list[bytes]]:
    """A bag of ``steps`` steps of every TOPICS entry; returns what was written per topic."""
    written = {t: [] for t in TOPICS}
    with BagWriter(path, **kwargs) as bag:
        channels = {t: bag.add_topic(t, msgtype, offered_qos_profiles=[
            qos_profile_dict(history='keep_last', depth=100)]) for t, msgtype in TOPICS.items()}
        for k in range(steps):
            for topic, msgtype in TOPICS.items():
                data = ts.serialize_cdr(make(ts, msgtype, k), msgtype)
                bag.write(channels[topic], data)
                written[topic].append(bytes(data))
    return written


def read_with_rosbags(path: Path):
    from rosbags.rosbag2 import Reader
    with Reader(path) as reader:
        return [(c.topic, c.msgtype, t, bytes(raw)) for c, t, raw in reader.messages()]


def read_with_mcap(path: Path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    out = []
    with open(next(path.glob('*.mcap')), 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            out.append((channel.topic, schema.name, message, decoded))
    return out


# -- message definitions, hashes, stamps --------------------------------------------------

def _share_msg(msgtype: str) -> str:
    pkg, _, name = msgtype.split('/')
    return (bagmod._share_directory(pkg) / 'msg' / f'{name}.msg').read_text()


def test_definition_is_the_msg_file_then_its_dependencies_like_rosbag2():
    text = message_definition('geometry_msgs/msg/WrenchStamped')
    sections = text.split('\n' + DEFINITION_SEPARATOR)
    assert sections[0] == _share_msg('geometry_msgs/msg/WrenchStamped')
    # rosbag2 (LocalMessageDefinitionSource): dependencies as written in the .msg files,
    # sorted, depth first, each once, after "MSG: <name>".
    names = [s.split('\n', 1)[0] for s in sections[1:]]
    assert names == ['MSG: geometry_msgs/Wrench', 'MSG: geometry_msgs/Vector3',
                     'MSG: std_msgs/Header', 'MSG: builtin_interfaces/Time']
    for section in sections[1:]:
        head, body = section.split('\n', 1)
        pkg, name = head[5:].split('/')
        assert body == _share_msg(f'{pkg}/msg/{name}')
    assert message_definition('rosgraph_msgs/msg/Clock') == (
        _share_msg('rosgraph_msgs/msg/Clock') + '\n' + '=' * 80 + '\n'
        + 'MSG: builtin_interfaces/Time\n' + _share_msg('builtin_interfaces/msg/Time'))


@pytest.mark.parametrize('msgtype', GRAPH_TYPES)
def test_definition_parses_with_both_readers_libraries(msgtype):
    from mcap_ros2._dynamic import generate_dynamic
    from rosbags.typesys import get_types_from_msg
    text = message_definition(msgtype)
    assert msgtype in generate_dynamic(msgtype, text)
    assert msgtype in get_types_from_msg(text.split('\n' + DEFINITION_SEPARATOR)[0], msgtype)


@pytest.mark.parametrize('msgtype', GRAPH_TYPES)
def test_type_hash_is_the_installed_rihs01(msgtype, typestore):
    assert type_description_hash(msgtype) == typestore.hash_rihs01(msgtype)


def test_stamped_types():
    assert all(is_stamped(t) for t in GRAPH_TYPES)
    assert not is_stamped('std_msgs/msg/String')
    assert not is_stamped('geometry_msgs/msg/Wrench')


def test_unknown_type_is_refused_with_its_name():
    with pytest.raises(bagmod.BagError, match='geometry_msgs/msg/NoSuchType'):
        message_definition('geometry_msgs/msg/NoSuchType')


# -- writing and reading -------------------------------------------------------------------

def test_round_trip_through_two_independent_readers(tmp_path, typestore):
    steps = 50
    written = write_bag(tmp_path / 'bag', typestore, steps, chunk_size=4096)

    rows = read_with_rosbags(tmp_path / 'bag')
    assert len(rows) == steps * len(TOPICS)
    for topic, msgtype, t, raw in rows:
        k = t // MS
        assert t == k * MS and raw == written[topic][k]  # bytes unchanged, log time = stamp
        assert plain(typestore.deserialize_cdr(raw, msgtype)) == plain(make(typestore, msgtype, k))

    rows = read_with_mcap(tmp_path / 'bag')
    assert len(rows) == steps * len(TOPICS)
    for topic, schema_name, message, decoded in rows:
        k = message.log_time // MS
        assert schema_name == TOPICS[topic]
        assert message.publish_time == message.log_time == k * MS
        assert message.data == written[topic][k]
        assert plain(decoded) == plain(make(typestore, TOPICS[topic], k))


def test_mcap_file_is_what_rosbag2_writes(tmp_path, typestore):
    write_bag(tmp_path / 'bag', typestore, 200, chunk_size=8192)
    from mcap.reader import make_reader
    path = tmp_path / 'bag' / 'bag_0.mcap'
    with open(path, 'rb') as stream:
        reader = make_reader(stream)
        header = reader.get_header()
        summary = reader.get_summary()
        metadata = list(reader.iter_metadata())
    assert header.profile == 'ros2'
    assert {s.encoding for s in summary.schemas.values()} == {'ros2msg'}
    assert {s.name: s.data.decode() for s in summary.schemas.values()} == \
        {t: message_definition(t) for t in TOPICS.values()}
    meta = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())
    info = meta['rosbag2_bagfile_information']
    by_topic = {t['topic_metadata']['name']: t for t in info['topics_with_message_count']}
    for channel in summary.channels.values():
        assert channel.message_encoding == 'cdr'
        assert set(channel.metadata) == {'offered_qos_profiles', 'topic_type_hash'}
        topic = by_topic[channel.topic]['topic_metadata']
        assert yaml.safe_load(channel.metadata['offered_qos_profiles']) == \
            topic['offered_qos_profiles']
        assert channel.metadata['topic_type_hash'] == topic['type_description_hash']
    assert len(summary.chunk_indexes) > 5
    assert {c.compression for c in summary.chunk_indexes} == {'zstd'}
    assert all(c.message_index_length > 0 for c in summary.chunk_indexes)
    assert summary.statistics.message_count == 200 * len(TOPICS)
    # rosbag2 also keeps its metadata inside the file (MCAPStorage::update_metadata).
    (record,) = [m for m in metadata if m.name == 'rosbag2']
    assert yaml.safe_load(record.metadata['serialized_metadata']) == info


def test_metadata_yaml_has_rosbag2_jazzy_fields_and_layout(tmp_path, typestore):
    path = tmp_path / 'bag'
    data = [typestore.serialize_cdr(make(typestore, 'geometry_msgs/msg/WrenchStamped', k),
                                    'geometry_msgs/msg/WrenchStamped') for k in (1, 2)]
    with BagWriter(path) as bag:
        ch = bag.add_topic('/fingertip_wrench', 'geometry_msgs/msg/WrenchStamped',
                           offered_qos_profiles=[qos_profile_dict()])
        for d in data:
            bag.write(ch, d)
    expected = textwrap.dedent('''\
        rosbag2_bagfile_information:
          version: 9
          storage_identifier: mcap
          duration:
            nanoseconds: 1000000
          starting_time:
            nanoseconds_since_epoch: 1000000
          message_count: 2
          topics_with_message_count:
            - topic_metadata:
                name: /fingertip_wrench
                type: geometry_msgs/msg/WrenchStamped
                serialization_format: cdr
                offered_qos_profiles:
                  - history: unknown
                    depth: 0
                    reliability: reliable
                    durability: volatile
                    deadline:
                      sec: 9223372036
                      nsec: 854775807
                    lifespan:
                      sec: 9223372036
                      nsec: 854775807
                    liveliness: automatic
                    liveliness_lease_duration:
                      sec: 9223372036
                      nsec: 854775807
                    avoid_ros_namespace_conventions: false
                type_description_hash: RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77
              message_count: 2
          compression_format: ""
          compression_mode: ""
          relative_file_paths:
            - bag_0.mcap
          files:
            - path: bag_0.mcap
              starting_time:
                nanoseconds_since_epoch: 1000000
              duration:
                nanoseconds: 1000000
              message_count: 2
          custom_data: ~
          ros_distro: jazzy
        ''')
    assert (path / 'metadata.yaml').read_text() == expected


def test_clock_uses_its_clock_field_and_unstamped_types_the_receive_time(tmp_path, typestore):
    clock = typestore.serialize_cdr(make(typestore, 'rosgraph_msgs/msg/Clock', 1234),
                                    'rosgraph_msgs/msg/Clock')
    text = typestore.serialize_cdr(typestore.types['std_msgs/msg/String'](data='hi'),
                                   'std_msgs/msg/String')
    with BagWriter(tmp_path / 'bag', clock=lambda: 42) as bag:
        c = bag.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
        s = bag.add_topic('/chatter', 'std_msgs/msg/String')
        assert bag.write(c, clock) == 1234 * MS
        assert bag.write(s, text, receive_time=7_000) == 7_000
        assert bag.write(s, text) == 42
    times = sorted((topic, t) for topic, _, t, _ in read_with_rosbags(tmp_path / 'bag'))
    assert times == [('/chatter', 42), ('/chatter', 7_000), ('/clock', 1234 * MS)]


def test_an_existing_bag_is_never_overwritten(tmp_path):
    (tmp_path / 'bag').mkdir()
    (tmp_path / 'bag' / 'keep').write_text('x')
    with pytest.raises(BagExistsError, match='exists already; refusing to overwrite'):
        BagWriter(tmp_path / 'bag')
    assert [p.name for p in (tmp_path / 'bag').iterdir()] == ['keep']


def test_info_reads_like_ros2_bag_info(tmp_path, typestore, capsys):
    write_bag(tmp_path / 'bag', typestore, 10)
    info = read_bag_info(tmp_path / 'bag')
    assert info.finalized and not info.problems
    assert {t.name: (t.count, t.mcap_count) for t in info.topics} == \
        {t: (10, 10) for t in TOPICS}
    text = format_bag_info(info)
    assert 'Files:             bag_0.mcap' in text
    assert 'Storage id:        mcap' in text and 'ROS Distro:        jazzy' in text
    assert 'Messages:          60' in text and 'Duration:          0.009s' in text
    assert 'Topic: /fingertip_wrench | Type: geometry_msgs/msg/WrenchStamped | Count: 10 | ' \
           'Serialization Format: cdr' in text
    assert bagmod.main(['info', str(tmp_path / 'bag')]) == 0
    assert 'Topic information: Topic: /clock' in capsys.readouterr().out


# -- crash safety ---------------------------------------------------------------------------

def _chunk_layout(path: Path):
    """[(end offset of the chunk record, messages per topic in it)] of a finalized file."""
    from mcap.reader import make_reader
    from mcap.records import Chunk
    from mcap.stream_reader import breakup_chunk
    from mcap.data_stream import ReadDataStream
    from mcap.records import Message
    out = []
    with open(path, 'rb') as stream:
        summary = make_reader(stream).get_summary()
        for ci in summary.chunk_indexes:
            stream.seek(ci.chunk_start_offset + 9)
            chunk = Chunk.read(ReadDataStream(stream))
            counts: dict[str, int] = {}
            for rec in breakup_chunk(chunk):
                if isinstance(rec, Message):
                    topic = summary.channels[rec.channel_id].topic
                    counts[topic] = counts.get(topic, 0) + 1
            out.append((ci.chunk_start_offset + ci.chunk_length, counts))
    return out


def test_recovery_of_a_file_cut_anywhere_keeps_every_complete_chunk(tmp_path, typestore):
    written = write_bag(tmp_path / 'full', typestore, 300, chunk_size=16384)
    full = tmp_path / 'full' / 'full_0.mcap'
    layout = _chunk_layout(full)
    assert len(layout) >= 8
    data_end = layout[-1][0]
    cuts = sorted({20, layout[0][0] - 1, layout[0][0], layout[0][0] + 5, layout[3][0] + 1000,
                   *range(50, data_end, max(1, data_end // 23))})
    for cut in cuts:
        bag = tmp_path / f'cut{cut}'
        bag.mkdir()
        with open(full, 'rb') as src, open(bag / f'cut{cut}_0.mcap', 'wb') as dst:
            dst.write(src.read(cut))
        report = recover_bag(bag)
        expected: dict[str, int] = {}
        for end, counts in layout:
            if end <= cut:
                for topic, n in counts.items():
                    expected[topic] = expected.get(topic, 0) + n
        got: dict[str, list] = {}
        for topic, _, t, raw in read_with_rosbags(bag):
            got.setdefault(topic, []).append((t, raw))
        assert {t: len(v) for t, v in got.items() if v} == expected, f'cut at {cut}'
        for topic, rows in got.items():  # the same messages, in order, bytes unchanged
            assert rows == [(k * MS, written[topic][k]) for k in range(len(rows))]
        assert report.rewritten and report.messages == sum(expected.values())
        assert (bag / f'cut{cut}_0.mcap.orig').stat().st_size == cut
        info = read_bag_info(bag)
        assert info.finalized and not info.problems, info.problems


def test_writer_killed_with_sigkill_then_recovered(tmp_path, typestore):
    bag = tmp_path / 'bag'
    code = textwrap.dedent(f'''
        import sys, time
        from rosbags.typesys import Stores, get_typestore
        from finger_bringup.bag import BagWriter
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        from test_bag import make, TOPICS
        ts = get_typestore(Stores.ROS2_JAZZY)
        bag = BagWriter({str(bag)!r}, chunk_size=8192)
        ch = {{t: bag.add_topic(t, m) for t, m in TOPICS.items()}}
        k = 0
        while True:
            for t, m in TOPICS.items():
                bag.write(ch[t], ts.serialize_cdr(make(ts, m, k), m))
            k += 1
            s = bag.stats()
            if k % 20 == 0:
                print(s.durable_messages, s.chunks, flush=True)
    ''')
    proc = subprocess.Popen([sys.executable, '-c', code], stdout=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while True:
            line = proc.stdout.readline()
            assert line, 'writer exited early'
            durable, chunks = map(int, line.split())
            if chunks >= 5:
                break
            assert time.monotonic() < deadline, 'writer too slow'
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.kill()
        proc.wait(10)
    assert not (bag / 'metadata.yaml').exists()
    info = read_bag_info(bag)
    assert not info.finalized and any('recover' in p for p in info.problems)
    assert bagmod.main(['recover', str(bag)]) == 0
    rows = read_with_rosbags(bag)
    assert len(rows) >= durable  # every message of a completed chunk before the kill
    per_topic: dict[str, list[int]] = {}
    for topic, msgtype, t, raw in rows:
        per_topic.setdefault(topic, []).append(t // MS)
        assert plain(typestore.deserialize_cdr(raw, msgtype)) == \
            plain(make(typestore, msgtype, t // MS))
    for ks in per_topic.values():
        assert ks == list(range(len(ks)))
    # A finalized file is not rewritten again; metadata.yaml is just rebuilt.
    before = (bag / 'bag_0.mcap').read_bytes()
    report = recover_bag(bag)
    assert not report.rewritten and (bag / 'bag_0.mcap').read_bytes() == before


def test_recover_refuses_a_directory_without_mcap(tmp_path):
    (tmp_path / 'empty').mkdir()
    with pytest.raises(bagmod.BagError, match='exactly one .mcap'):
        recover_bag(tmp_path / 'empty')
    assert bagmod.main(['recover', str(tmp_path / 'empty')]) == 2


def test_flush_and_chunk_interval_make_the_chunk_in_progress_durable(tmp_path, typestore):
    data = typestore.serialize_cdr(make(typestore, 'geometry_msgs/msg/PointStamped', 3),
                                   'geometry_msgs/msg/PointStamped')
    bag = BagWriter(tmp_path / 'bag', chunk_interval=0.05)
    ch = bag.add_topic('/p', 'geometry_msgs/msg/PointStamped')
    bag.write(ch, data)
    assert bag.stats().durable_messages == 0
    deadline = time.monotonic() + 10
    while bag.stats().durable_messages == 0:
        bag.poll()
        assert time.monotonic() < deadline
        time.sleep(0.01)
    bag.write(ch, data)
    bag.flush()
    assert bag.stats().durable_messages == 2 and bag.stats().chunks == 2
    bag.abort()
    assert recover_bag(tmp_path / 'bag').messages == 2
