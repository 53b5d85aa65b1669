"""BagWriter: the rosbag2 MCAP layout, read back by mcap, mcap-ros2-support and rosbags."""

import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from fault_tolerant_planner.core.errors import PlannerError
from fault_tolerant_planner.recording import (
    BagWriter, DURATION_INFINITE_NS, get_message_definition, OfferedQos, RecordingError,
    serialize_qos_profiles)
from fault_tolerant_planner.recording.bag_writer import LIBRARY
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import pytest
from ros_fixtures import cdr_string, child_env, read_bag, read_truncated_bag, wait_until
from rosbags.highlevel import AnyReader
import yaml

T0_NS = 1_700_000_000_000_000_000
LATCHED = OfferedQos(
    history='unknown', depth=0, reliability='reliable', durability='transient_local',
    deadline_ns=DURATION_INFINITE_NS, lifespan_ns=DURATION_INFINITE_NS,
    liveliness='automatic', liveliness_lease_duration_ns=DURATION_INFINITE_NS)
# The type hash of std_msgs/msg/String, as rclpy reports it (rosbags checks it).
TYPE_HASH = 'RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18'


def _cdr_int32(value: int) -> bytes:
    return b'\x00\x01\x00\x00' + value.to_bytes(4, 'little', signed=True)


def _write_sample(bag: Path) -> BagWriter:
    with BagWriter(bag, chunk_size_bytes=64) as writer:
        writer.add_topic('/chatter', 'std_msgs/msg/String', offered_qos=[LATCHED],
                         type_description_hash=TYPE_HASH)
        writer.add_topic('/count', 'std_msgs/msg/Int32', offered_qos=[OfferedQos()] * 2)
        for i in range(10):
            writer.write_message('/chatter', cdr_string(f'hello {i}'),
                                 log_time_ns=T0_NS + i * 1000, publish_time_ns=T0_NS + i * 999)
        for i in range(5):
            writer.write_message('/count', _cdr_int32(-i), log_time_ns=T0_NS + 500 + i)
    return writer


def _metadata(bag: Path) -> dict:
    return yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']


def test_mcap_layout_matches_rosbag2(tmp_path):
    """Header, schemas, channels, messages and the rosbag2 record read back by mcap."""
    bag = tmp_path / 'sample'
    writer = _write_sample(bag)
    assert sorted(os.listdir(bag)) == ['metadata.yaml', 'sample_0.mcap']
    assert writer.mcap_path == str(bag / 'sample_0.mcap')
    with open(writer.mcap_path, 'rb') as stream:
        reader = make_reader(stream, validate_crcs=True, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        assert (header.profile, header.library) == ('ros2', LIBRARY)
        summary = reader.get_summary()
        assert summary.statistics.message_count == 15
        assert summary.statistics.chunk_count > 1
        schemas = {s.name: s for s in summary.schemas.values()}
        assert set(schemas) == {'std_msgs/msg/String', 'std_msgs/msg/Int32'}
        for name, schema in schemas.items():
            assert schema.encoding == 'ros2msg'
            assert schema.data.decode() == get_message_definition(name).text
        channels = {c.topic: c for c in summary.channels.values()}
        assert channels['/chatter'].message_encoding == 'cdr'
        assert channels['/chatter'].metadata == {
            'offered_qos_profiles': serialize_qos_profiles([LATCHED]),
            'topic_type_hash': TYPE_HASH}
        decoded = [(d.channel.topic, d.message.log_time, d.message.publish_time,
                    d.decoded_message.data) for d in reader.iter_decoded_messages()]
        records = {m.name: m for m in reader.iter_metadata()}
    assert decoded[:2] == [('/chatter', T0_NS, T0_NS, 'hello 0'),
                           ('/count', T0_NS + 500, T0_NS + 500, 0)]
    assert sorted(d[3] for d in decoded if d[0] == '/count') == [-4, -3, -2, -1, 0]
    stored = yaml.safe_load(records['rosbag2'].metadata['serialized_metadata'])
    assert stored == _metadata(bag)


def test_offered_qos_yaml_is_rosbag2_jazzy_format():
    """The channel QoS string is the one rosbag2 Jazzy serializes."""
    text = serialize_qos_profiles([LATCHED])
    assert text == (
        '- history: unknown\n  depth: 0\n  reliability: reliable\n'
        '  durability: transient_local\n  deadline:\n    sec: 9223372036\n    nsec: 854775807\n'
        '  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n  liveliness: automatic\n'
        '  liveliness_lease_duration:\n    sec: 9223372036\n    nsec: 854775807\n'
        '  avoid_ros_namespace_conventions: false')
    assert serialize_qos_profiles([]) == '[]'
    with pytest.raises(ValueError, match='durability'):
        OfferedQos(durability='latched')
    with pytest.raises(ValueError, match='deadline_ns'):
        OfferedQos(deadline_ns=0.5)


def test_metadata_yaml_version_9(tmp_path):
    """metadata.yaml has the version 9 keys, in rosbag2 order, with the counts."""
    bag = tmp_path / 'sample'
    _write_sample(bag)
    text = (bag / 'metadata.yaml').read_text()
    assert text.startswith('rosbag2_bagfile_information:\n  version: 9\n')
    assert '\n    - topic_metadata:\n' in text and '\n  custom_data: ~\n' in text
    meta = _metadata(bag)
    assert list(meta) == [
        'version', 'storage_identifier', 'duration', 'starting_time', 'message_count',
        'topics_with_message_count', 'compression_format', 'compression_mode',
        'relative_file_paths', 'files', 'custom_data', 'ros_distro']
    assert meta['storage_identifier'] == 'mcap' and meta['ros_distro']
    assert meta['message_count'] == 15
    assert meta['starting_time'] == {'nanoseconds_since_epoch': T0_NS}
    assert meta['duration'] == {'nanoseconds': 9000}
    assert (meta['compression_format'], meta['compression_mode']) == ('', '')
    assert meta['relative_file_paths'] == ['sample_0.mcap']
    assert meta['files'] == [{'path': 'sample_0.mcap',
                              'starting_time': {'nanoseconds_since_epoch': T0_NS},
                              'duration': {'nanoseconds': 9000}, 'message_count': 15}]
    topics = {t['topic_metadata']['name']: t for t in meta['topics_with_message_count']}
    assert {name: t['message_count'] for name, t in topics.items()} == {
        '/chatter': 10, '/count': 5}
    chatter = topics['/chatter']['topic_metadata']
    assert chatter == {
        'name': '/chatter', 'type': 'std_msgs/msg/String', 'serialization_format': 'cdr',
        'offered_qos_profiles': [LATCHED.to_yaml_dict()], 'type_description_hash': TYPE_HASH}
    assert len(topics['/count']['topic_metadata']['offered_qos_profiles']) == 2


def test_rosbags_anyreader_reads_the_folder(tmp_path):
    """The rosbags AnyReader opens the folder and decodes every message."""
    bag = tmp_path / 'sample'
    _write_sample(bag)
    with AnyReader([bag]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert counts == {'/chatter': 10, '/count': 5}
        chatter = next(c for c in reader.connections if c.topic == '/chatter')
        assert chatter.ext.offered_qos_profiles[0].durability.name == 'TRANSIENT_LOCAL'
        assert chatter.digest == TYPE_HASH
        texts = [reader.deserialize(raw, c.msgtype).data
                 for c, _, raw in reader.messages(connections=[chatter])]
    assert texts == [f'hello {i}' for i in range(10)]


def test_finish_is_idempotent_and_closes_the_writer(tmp_path):
    """A second finish() changes nothing; writing afterwards fails."""
    bag = tmp_path / 'once'
    writer = BagWriter(bag)
    writer.add_topic('/chatter', 'std_msgs/msg/String')
    writer.write_message('/chatter', cdr_string('x'), log_time_ns=T0_NS)
    writer.finish()
    size = os.path.getsize(writer.mcap_path)
    writer.finish()
    assert writer.finished and os.path.getsize(writer.mcap_path) == size
    assert len(read_bag(writer.mcap_path)) == 1
    with pytest.raises(RecordingError, match='finished'):
        writer.write_message('/chatter', cdr_string('y'), log_time_ns=T0_NS)


def test_empty_bag_is_valid(tmp_path):
    """A bag without messages is complete and readable."""
    bag = tmp_path / 'empty'
    with BagWriter(bag):
        pass
    assert read_bag(str(bag / 'empty_0.mcap')) == []
    assert _metadata(bag)['message_count'] == 0
    with AnyReader([bag]) as reader:
        assert reader.message_count == 0


def test_bad_paths_and_arguments_raise_recording_error(tmp_path):
    """Unusable folders and bad arguments raise RecordingError."""
    blocker = tmp_path / 'a_file'
    blocker.write_text('x')
    with pytest.raises(RecordingError, match='cannot create bag folder'):
        BagWriter(blocker / 'bag')
    with pytest.raises(RecordingError, match='not a folder'):
        BagWriter(blocker)
    full = tmp_path / 'full'
    full.mkdir()
    (full / 'other.txt').write_text('x')
    with pytest.raises(RecordingError, match='not empty'):
        BagWriter(full)
    empty = tmp_path / 'empty_dir'
    empty.mkdir()
    BagWriter(empty).finish()
    with pytest.raises(RecordingError, match='compression'):
        BagWriter(tmp_path / 'c', compression='bz2')
    with BagWriter(tmp_path / 'ok', compression='zstd') as writer:
        writer.add_topic('/a', 'std_msgs/msg/String')
        with pytest.raises(RecordingError, match='already recorded'):
            writer.add_topic('/a', 'std_msgs/msg/Int32')
        with pytest.raises(RecordingError, match='not added'):
            writer.write_message('/b', b'', log_time_ns=T0_NS)
        with pytest.raises(RecordingError, match='int nanoseconds'):
            writer.write_message('/a', cdr_string('x'), log_time_ns=1.5)
        writer.write_message('/a', cdr_string('z'), log_time_ns=T0_NS)
    assert [m.data for m in read_bag(writer.mcap_path)] == [cdr_string('z')]


def test_recording_error_is_a_planner_error():
    """The bag writer's RecordingError is a PlannerError, and still a RuntimeError."""
    assert issubclass(RecordingError, PlannerError)
    assert issubclass(RecordingError, RuntimeError)


def test_background_flush_reports_an_unexpected_error_and_goes_on(tmp_path, caplog):
    """An error other than a write failure is logged and kept in last_error; flushing goes on."""
    writer = BagWriter(tmp_path / 'bag', flush_period_s=0.02)
    calls = []

    def failing_flush():
        calls.append(None)
        if len(calls) == 1:
            raise ValueError('unexpected')
    writer.flush = failing_flush
    with caplog.at_level('ERROR', logger='fault_tolerant_planner.recording.bag_writer'):
        wait_until(lambda: len(calls) >= 2, timeout_s=5.0, what='a second background flush')
    del writer.flush
    writer.finish()
    assert isinstance(writer.last_error, ValueError)
    assert 'background flush' in caplog.text and 'unexpected' in caplog.text


def test_unknown_type_is_recorded_without_definition(tmp_path):
    """A type without .msg file gets an empty schema of encoding unknown."""
    with BagWriter(tmp_path / 'unknown') as writer:
        definition = writer.add_topic('/x', 'nonexistent_msgs/msg/Thing')
        writer.write_message('/x', b'\x00\x01\x00\x00', log_time_ns=T0_NS)
    assert definition.encoding == 'unknown' and definition.error
    [message] = read_bag(writer.mcap_path)
    assert (message.schema.name, message.schema.encoding) == ('nonexistent_msgs/msg/Thing',
                                                              'unknown')


def test_periodic_flush_refreshes_metadata_while_recording(tmp_path):
    """The timed flush writes the chunk and metadata.yaml while open."""
    bag = tmp_path / 'live'
    writer = BagWriter(bag, flush_period_s=0.05)
    assert _metadata(bag)['message_count'] == 0
    writer.add_topic('/chatter', 'std_msgs/msg/String')
    for i in range(3):
        writer.write_message('/chatter', cdr_string(str(i)), log_time_ns=T0_NS + i)
    wait_until(lambda: _metadata(bag)['message_count'] == 3, timeout_s=5.0,
               what='metadata.yaml to count the flushed messages')
    assert len(read_truncated_bag(writer.mcap_path)) == 3
    writer.finish()
    assert writer.last_error is None


CRASH_WRITER = """
import struct, sys, time
from fault_tolerant_planner.recording import BagWriter
def cdr_string(text):
    encoded = text.encode() + b'\\0'
    return b'\\x00\\x01\\x00\\x00' + struct.pack('<I', len(encoded)) + encoded
writer = BagWriter(sys.argv[1], flush_period_s=0.5)
writer.add_topic('/tick', 'std_msgs/msg/String')
print('rclpy' in sys.modules, flush=True)
index = 0
while True:
    now_ns = time.time_ns()
    writer.write_message('/tick', cdr_string(f'{index} {now_ns}'), log_time_ns=now_ns)
    index += 1
    time.sleep(0.002)
"""


def test_sigkilled_recording_keeps_all_but_the_last_second(tmp_path):
    """A SIGKILLed writer leaves a readable file missing < 1 s of data."""
    bag = tmp_path / 'killed'
    process = subprocess.Popen([sys.executable, '-c', CRASH_WRITER, str(bag)],
                               env=child_env(), cwd=tmp_path, stdout=subprocess.PIPE,
                               text=True)
    try:
        assert process.stdout.readline().strip() == 'False', 'BagWriter imported rclpy'
        mcap_path = bag / 'killed_0.mcap'
        wait_until(lambda: _metadata(bag)['message_count'] > 0, timeout_s=10.0,
                   what='a first flush')
        time.sleep(1.2)
    finally:
        kill_ns = time.time_ns()
        process.send_signal(signal.SIGKILL)
        process.wait(timeout=10)
    with open(mcap_path, 'rb') as stream:
        assert make_reader(stream).get_header().profile == 'ros2'
    messages = read_truncated_bag(str(mcap_path))
    decoder = DecoderFactory().decoder_for('cdr', messages[0].schema)
    texts = [decoder(m.data).data for m in messages]
    assert [int(t.split()[0]) for t in texts] == list(range(len(messages)))
    assert all(int(t.split()[1]) == m.log_time_ns for t, m in zip(texts, messages))
    assert kill_ns - messages[-1].log_time_ns < 1_000_000_000
    assert 0 < _metadata(bag)['message_count'] <= len(messages)
