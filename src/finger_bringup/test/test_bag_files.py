"""finger_bringup.bag without ROS processes: bags of several files (resume after a kill),
the gap between them, a full disk (ENOSPC), ``recover --output`` and the publishers record.

The full-disk tests run on a real 2 MiB tmpfs when this process may mount one (root), and
always with ENOSPC injected at the file layer (os.write of the MCAP file)."""
from __future__ import annotations

import contextlib
import errno
import json
import os
import shutil
import subprocess
import sys
import uuid
from pathlib import Path

import pytest
import yaml

from finger_bringup import bag as bagmod
from finger_bringup.bag import (BagFullError, BagWriter, format_bag_info, read_bag_info,
                                recover_bag, resume_writer)
from finger_bringup.bag import mcap_file

sys.path.insert(0, str(Path(__file__).parent))  # --import-mode=importlib: the sibling module
from test_bag import MS, TOPICS, make, read_with_rosbags  # noqa: E402


@pytest.fixture(scope='module')
def typestore():
    from rosbags.typesys import Stores, get_typestore
    return get_typestore(Stores.ROS2_JAZZY)


def write_steps(bag: BagWriter, ts, steps) -> None:
    channels = {t: bag.channel_id(t) if bag.channel_id(t) is not None else bag.add_topic(t, m)
                for t, m in TOPICS.items()}
    for k in steps:
        for topic, msgtype in TOPICS.items():
            bag.write(channels[topic], ts.serialize_cdr(make(ts, msgtype, k), msgtype))


def metadata(bag: Path) -> dict:
    return yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']


def steps_per_topic(bag: Path) -> dict[str, list[int]]:
    out: dict[str, list[int]] = {}
    for topic, _, t, _ in read_with_rosbags(bag):
        out.setdefault(topic, []).append(t // MS)
    return out


# -- several files: resume after a kill -------------------------------------------------

def test_resume_recovers_the_killed_file_then_writes_the_next_file_of_the_bag(tmp_path,
                                                                              typestore):
    bag = tmp_path / 'bag'
    first = BagWriter(bag, chunk_size=8192)
    write_steps(first, typestore, range(300))
    durable = first.stats().durable_messages
    first.abort()  # what SIGKILL leaves: no summary, no metadata.yaml
    durable_steps = durable // len(TOPICS)

    second, report = resume_writer(bag, chunk_size=8192)
    assert report.rebuilt == ['bag_0.mcap'] and second.file_name == 'bag_1.mcap'
    assert (bag / 'metadata.yaml').exists()  # the killed file is in the metadata already
    assert metadata(bag)['relative_file_paths'] == ['bag_0.mcap']
    write_steps(second, typestore, range(400, 500))
    second.close()

    meta = metadata(bag)
    assert meta['relative_file_paths'] == ['bag_0.mcap', 'bag_1.mcap']
    assert [f['path'] for f in meta['files']] == ['bag_0.mcap', 'bag_1.mcap']
    assert [f['message_count'] for f in meta['files']] == [report.messages, 100 * len(TOPICS)]
    assert meta['message_count'] == report.messages + 100 * len(TOPICS)
    assert meta['starting_time']['nanoseconds_since_epoch'] == 0
    assert meta['duration']['nanoseconds'] == 499 * MS
    [gap] = json.loads(meta['custom_data']['gaps'])
    got = steps_per_topic(bag)
    last_before = {t: max(k for k in ks if k < 400) for t, ks in got.items()}
    assert gap['after'] == 'bag_0.mcap' and gap['before'] == 'bag_1.mcap'
    assert gap['start_ns'] == min(last_before.values()) * MS and gap['end_ns'] == 400 * MS
    assert gap['topics'] == {t: [last_before[t] * MS, 400 * MS] for t in TOPICS}
    assert min(last_before.values()) >= durable_steps - 1  # every completed chunk kept
    for topic, ks in got.items():  # nothing lost outside the gap, nothing twice
        assert ks == list(range(last_before[topic] + 1)) + list(range(400, 500)), topic
    assert 'recovered_files' in meta['custom_data']

    info = read_bag_info(bag)
    assert info.finalized and not info.problems, info.problems
    assert info.files == ['bag_0.mcap', 'bag_1.mcap'] and info.gaps == [gap]
    text = format_bag_info(info)
    assert 'Files:             bag_0.mcap\n                   bag_1.mcap' in text
    assert 'Gap:               bag_0.mcap -> bag_1.mcap' in text


def test_recover_after_a_kill_of_the_resumed_writer_lists_every_file_and_gap(tmp_path,
                                                                             typestore):
    bag = tmp_path / 'bag'
    for n, steps in enumerate((range(0, 200), range(300, 500), range(600, 800))):
        writer = BagWriter(bag, chunk_size=8192) if n == 0 else resume_writer(
            bag, chunk_size=8192)[0]
        write_steps(writer, typestore, steps)
        writer.abort()
    report = recover_bag(bag)
    assert report.files == ['bag_0.mcap', 'bag_1.mcap', 'bag_2.mcap']
    assert report.rebuilt == ['bag_2.mcap']  # the others were recovered on each resume
    gaps = json.loads(metadata(bag)['custom_data']['gaps'])
    assert [(g['after'], g['before']) for g in gaps] == [('bag_0.mcap', 'bag_1.mcap'),
                                                         ('bag_1.mcap', 'bag_2.mcap')]
    assert [g['end_ns'] for g in gaps] == [300 * MS, 600 * MS]
    assert set(json.loads(metadata(bag)['custom_data']['recovered_files'])) == \
        {'bag_0.mcap', 'bag_1.mcap', 'bag_2.mcap'}
    got = steps_per_topic(bag)
    assert all(ks == sorted(set(ks)) for ks in got.values())
    info = read_bag_info(bag)
    assert info.finalized and not info.problems, info.problems


def test_an_unlisted_file_is_reported_by_info(tmp_path, typestore):
    bag = tmp_path / 'bag'
    with BagWriter(bag) as first:
        write_steps(first, typestore, range(10))
    second, _ = resume_writer(bag)
    write_steps(second, typestore, range(20, 30))
    second.abort()
    info = read_bag_info(bag)
    assert any('bag_1.mcap: not in metadata.yaml' in p for p in info.problems), info.problems


# -- recover --output ----------------------------------------------------------------

def test_recover_output_writes_elsewhere_and_leaves_the_original(tmp_path, typestore):
    bag = tmp_path / 'bag'
    writer = BagWriter(bag, chunk_size=8192)
    write_steps(writer, typestore, range(200))
    writer.abort()
    before = {p.name: p.read_bytes() for p in bag.iterdir()}
    assert bagmod.main(['recover', str(bag), '--output', str(tmp_path / 'out')]) == 0
    assert {p.name: p.read_bytes() for p in bag.iterdir()} == before
    assert sorted(p.name for p in (tmp_path / 'out').iterdir()) == ['bag_0.mcap',
                                                                    'metadata.yaml']
    info = read_bag_info(tmp_path / 'out')
    assert info.finalized and not info.problems
    assert info.message_count == len(read_with_rosbags(tmp_path / 'out')) > 0
    # An existing output is refused, nothing written.
    assert bagmod.main(['recover', str(bag), '--output', str(tmp_path / 'out')]) == 2


# -- publishers ------------------------------------------------------------------------

def test_publishers_are_stored_and_a_second_graph_is_a_problem(tmp_path, typestore):
    bag = tmp_path / 'bag'
    writer = BagWriter(bag)
    write_steps(writer, typestore, range(5))
    writer.record_publishers({'/clock': {'/hand_sim_node': 1}})
    writer.abort()  # killed: the record is in the file already
    recover_bag(bag)
    assert json.loads(metadata(bag)['custom_data']['publishers']) == \
        {'/clock': {'/hand_sim_node': 1}}
    info = read_bag_info(bag)
    assert not info.problems and 'Publishers:        /clock: /hand_sim_node' in \
        format_bag_info(info)

    polluted = tmp_path / 'polluted'
    with BagWriter(polluted) as writer:
        write_steps(writer, typestore, range(5))
        writer.record_publishers({'/joint_states': {'/hand_sim_node': 2}})
    info = read_bag_info(polluted)
    assert info.problems == ['/joint_states: 2 publishers named /hand_sim_node at once '
                             '(a second graph on the same ROS domain?)']
    assert bagmod.main(['info', str(polluted)]) == 1


# -- a full disk -----------------------------------------------------------------------

def check_closed_at_last_chunk(bag: Path, exc: BagFullError, typestore) -> None:
    assert exc.finalized
    info = read_bag_info(bag)
    assert info.finalized and not info.problems, info.problems
    got = steps_per_topic(bag)
    assert sum(len(ks) for ks in got.values()) == info.message_count == exc.messages > 0
    for ks in got.values():  # a prefix of what was written: only the end is missing
        assert ks == list(range(len(ks)))
    assert not list(bag.glob('.*.reserve'))


def fill_until_full(bag: Path, typestore, **options) -> BagFullError:
    writer = BagWriter(bag, chunk_size=16384, reserve=64 * 1024, **options)
    with pytest.raises(BagFullError) as caught:
        write_steps(writer, typestore, range(10**6))
    return caught.value


def test_enospc_injected_at_the_file_layer_closes_at_the_last_chunk(tmp_path, typestore,
                                                                    monkeypatch):
    budget = {'left': 200_000}
    real_write = os.write

    def write(fd, data):
        if budget['left'] <= 0:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        n = real_write(fd, bytes(data[:budget['left']]))  # a partial write, then ENOSPC
        budget['left'] -= n
        return n

    monkeypatch.setattr(mcap_file.os, 'write', write)  # the MCAP file's writes only
    real_release = mcap_file.SpaceReserve.release

    def release(self):  # deleting the reserve gives its space back to the "disk"
        budget['left'] += self.size
        real_release(self)

    monkeypatch.setattr(mcap_file.SpaceReserve, 'release', release)
    bag = tmp_path / 'bag'
    exc = fill_until_full(bag, typestore)
    assert 'disk full' in str(exc) and str(bag) in str(exc) and 'B free' in str(exc)
    monkeypatch.undo()
    check_closed_at_last_chunk(bag, exc, typestore)


@contextlib.contextmanager
def small_tmpfs(tmp_path):
    """A 2 MiB tmpfs mounted below ``tmp_path`` (the test is skipped where this process may
    not mount one); unmounted on exit."""
    mount = tmp_path / f'tmpfs_{uuid.uuid4().hex[:6]}'
    mount.mkdir()
    if os.geteuid() != 0 or shutil.which('mount') is None or subprocess.run(
            ['mount', '-t', 'tmpfs', '-o', 'size=2m', 'tmpfs', str(mount)],
            capture_output=True).returncode != 0:
        pytest.skip('cannot mount a tmpfs here (needs root)')
    try:
        yield mount
    finally:
        subprocess.run(['umount', '-l', str(mount)], check=False)


@pytest.fixture
def tmpfs(tmp_path):
    """A 2 MiB tmpfs (skipped where this process may not mount one)."""
    with small_tmpfs(tmp_path) as mount:
        yield mount


def test_enospc_on_a_full_tmpfs_closes_at_the_last_chunk(tmpfs, typestore):
    bag = tmpfs / 'bag'
    exc = fill_until_full(bag, typestore)
    assert f'bag {bag}: disk full (No space left on device' in str(exc)
    check_closed_at_last_chunk(bag, exc, typestore)


def test_recover_output_rescues_a_killed_bag_from_a_full_disk(tmpfs, tmp_path, typestore):
    bag = tmpfs / 'bag'
    writer = BagWriter(bag, chunk_size=16384)
    write_steps(writer, typestore, range(2000))
    writer.abort()
    with open(tmpfs / 'filler', 'wb') as filler:  # the disk is full
        with pytest.raises(OSError):
            while True:
                filler.write(bytes(65536))
                filler.flush()
    assert bagmod.main(['recover', str(bag)]) == 2  # in place: no space to rewrite
    assert not list(bag.glob('*.recovering'))
    out = tmp_path / 'rescued'
    assert bagmod.main(['recover', str(bag), '--output', str(out)]) == 0
    info = read_bag_info(out)
    assert info.finalized and not info.problems and info.message_count > 0
    for ks in steps_per_topic(out).values():
        assert ks == list(range(len(ks)))


def test_a_disk_full_before_the_first_message_is_refused_at_once(tmpfs):
    with open(tmpfs / 'filler', 'wb') as filler:
        with pytest.raises(OSError):
            while True:
                filler.write(bytes(65536))
                filler.flush()
    with pytest.raises(BagFullError, match=r'disk full before the first message \(\d+ B free\)'):
        BagWriter(tmpfs / 'bag', reserve=256 * 1024)
    assert list((tmpfs / 'bag').iterdir()) == []  # the reserve's partial file is gone
