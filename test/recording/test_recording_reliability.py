"""
The recording survives: unusable output paths, a full disk, and 4 topics at 1 kHz.

A full disk is a real one where this machine allows mounting a small tmpfs (root), else the
same failure injected into the MCAP file's writes (``FullDisk``); every test runs either way.
The load tests print their figures on the terminal and store them as junit testsuite
properties.
"""

import contextlib
import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from fault_tolerant_planner.exit_codes import EXIT_CONFIG, EXIT_RECORDING_FAILED
from fault_tolerant_planner.nodes.recorder_node import RecorderNode, SUBSCRIPTION_DEPTH
from fault_tolerant_planner.recording import bag_writer, BagWriter, RecordingError
from mcap.reader import make_reader
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from ros_fixtures import (
    cdr_string, child_env, FullDisk, load_sequence, mounted_tmpfs, private_context, publish_paced,
    read_truncated_bag, RECORDER_ON_FULL_DISK, REPO, SpinningExecutor, wait_until)
from rosbags.highlevel import AnyReader
from sensor_msgs.msg import JointState
from std_msgs.msg import String
import yaml

PREFIX = f'/rel_test_{os.getpid()}'
TEST_DIR = os.path.join(REPO, 'test')
T0_NS = 1_700_000_000_000_000_000
MAGIC = b'\x89MCAP0\r\n'
DISK_KIB = 256
RELIABLE = QoSProfile(depth=SUBSCRIPTION_DEPTH, reliability=ReliabilityPolicy.RELIABLE)


def _metadata(bag: Path) -> dict:
    return yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']


def _flushed_total(bag: Path) -> int:
    try:
        return _metadata(bag)['message_count']
    except (OSError, TypeError, KeyError, yaml.YAMLError):
        return -1


def _numbered(index: int) -> bytes:
    return cdr_string(f'{index:08d} ' + 'x' * 200)


def _number(data: bytes) -> int:
    return int(data[8:16])


def _check_kept_bag(bag: Path, kept: int, *, footer: bool) -> list:
    """Check that the bag holds exactly the first ``kept`` messages; return them."""
    mcap_path = bag / f'{bag.name}_0.mcap'
    messages = read_truncated_bag(str(mcap_path))
    assert len(messages) == kept
    assert _metadata(bag)['message_count'] == kept
    assert mcap_path.read_bytes().endswith(MAGIC) == footer
    if footer:  # a complete MCAP without summary section: readers scan it
        with open(mcap_path, 'rb') as stream:
            reader = make_reader(stream)
            assert reader.get_summary() is None
            assert sum(1 for _ in reader.iter_messages()) == kept
        with AnyReader([bag]) as reader:
            assert sum(1 for _ in reader.messages()) == kept
    return messages


def _recorder_command(bag: Path, *parameters: str, limit_bytes: int | None = None) -> list:
    if limit_bytes is None:
        start = ['-m', 'fault_tolerant_planner.nodes.recorder_node']
    else:
        start = ['-c', RECORDER_ON_FULL_DISK, str(limit_bytes)]
    command = [sys.executable, *start, '--ros-args', '-p', f'output:={bag}']
    for parameter in parameters:
        command += ['-p', parameter]
    return command


def _report(record_testsuite_property, capsys, name: str, figures: dict) -> None:
    """Print the figures on the terminal, captured or not, and store them in the junit XML."""
    text = json.dumps(figures, sort_keys=True)
    record_testsuite_property(name, text)
    with capsys.disabled():
        print(f'\n{name}: {text}', flush=True)


@pytest.fixture
def small_disk(tmp_path, monkeypatch):
    """Yield a folder on a 256 KiB tmpfs; where mounting is refused, writes fail past 256 KiB."""
    folder = tmp_path / 'disk'
    with mounted_tmpfs(str(folder), DISK_KIB) as mounted:
        if not mounted:
            monkeypatch.setattr(bag_writer, '_os_write', FullDisk(DISK_KIB * 1024))
        yield folder


# --- An unusable output folder: one line at start, exit code 2 -----------------------------

@pytest.mark.graph
@pytest.mark.parametrize('where', ['proc', 'read_only', 'full'])
def test_unusable_output_stops_the_recorder_at_start(tmp_path, where):
    """Under /proc, a read-only folder or on a full disk: one line naming output, exit 2."""
    disk = tmp_path / 'disk'
    limit_bytes = None
    reasons = {'proc': ('No such file or directory',), 'full': ('No space left on device',),
               'read_only': ('Read-only file system', 'Permission denied')}[where]
    with contextlib.ExitStack() as stack:
        if where == 'proc':
            output = Path(f'/proc/rel_test_{os.getpid()}/bag')
        else:
            output = disk / 'bag'
            mounted = stack.enter_context(
                mounted_tmpfs(str(disk), 64, read_only=where == 'read_only'))
            if where == 'read_only' and not mounted:
                if os.geteuid() == 0:
                    pytest.skip('root ignores folder permissions and may not mount here')
                disk.chmod(0o555)
                stack.callback(disk.chmod, 0o755)
            elif where == 'full' and mounted:
                with contextlib.suppress(OSError), open(disk / 'ballast', 'wb') as ballast:
                    while True:
                        ballast.write(b'\0' * 4096)
                        ballast.flush()
            elif where == 'full':
                limit_bytes = 0
        result = subprocess.run(_recorder_command(output, limit_bytes=limit_bytes),
                                env=child_env(), cwd=tmp_path, capture_output=True, text=True,
                                timeout=60)
        left = output.exists()
    assert result.returncode == EXIT_CONFIG, result.stderr
    lines = [line for line in result.stderr.splitlines() if 'cannot start' in line]
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith('[recorder] cannot start: parameter output: ')
    assert any(reason in lines[0] for reason in reasons), lines[0]
    assert 'Traceback' not in result.stderr and not left


# --- A full disk while recording: the writer ---------------------------------------------

def test_full_disk_keeps_every_message_before_the_last_chunk(small_disk):
    """ENOSPC stops the writer; the file keeps every whole chunk and gets a footer."""
    bag = small_disk / 'bag'
    writer = BagWriter(bag, chunk_size_bytes=16 * 1024, background_flush=False)
    writer.add_topic('/numbers', 'std_msgs/msg/String')
    attempted = 0
    with pytest.raises(RecordingError) as caught:
        while attempted < 10_000:
            writer.write_message('/numbers', _numbered(attempted), log_time_ns=T0_NS + attempted)
            attempted += 1
    message = str(caught.value)
    assert message.startswith('cannot write a message on /numbers to ')
    assert 'No space left on device; the bag keeps ' in message
    assert writer.finished and str(writer.failure) == message
    with pytest.raises(RecordingError, match='No space left on device'):
        writer.write_message('/numbers', _numbered(0), log_time_ns=T0_NS)
    writer.finish()  # nothing more to do, no error
    kept = writer.topic_message_counts()['/numbers']
    per_chunk = 16 * 1024 // len(_numbered(0)) + 1
    assert attempted - per_chunk <= kept < attempted and f'keeps {kept} messages' in message
    footer = message.endswith('ends with a footer')
    messages = _check_kept_bag(bag, kept, footer=footer)
    assert [_number(m.data) for m in messages] == list(range(kept))
    assert [m.log_time_ns for m in messages] == [T0_NS + i for i in range(kept)]
    assert sorted(os.listdir(bag)) == ['bag_0.mcap', 'metadata.yaml']


def test_failed_background_flush_leaves_the_valid_prefix(tmp_path, monkeypatch):
    """No room at all: the periodic flush fails; the file keeps its whole records only."""
    bag = tmp_path / 'prefix'
    writer = BagWriter(bag, flush_period_s=0.05)
    writer.add_topic('/numbers', 'std_msgs/msg/String')
    for index in range(10):
        writer.write_message('/numbers', _numbered(index), log_time_ns=T0_NS + index)
    writer.flush()
    size = os.path.getsize(writer.mcap_path)
    monkeypatch.setattr(bag_writer, '_os_write', FullDisk(size))
    for index in range(10, 15):
        writer.write_message('/numbers', _numbered(index), log_time_ns=T0_NS + index)
    wait_until(lambda: writer.failure is not None, timeout_s=5.0, what='the flush to fail')
    assert writer.last_error is writer.failure
    assert str(writer.failure).startswith(f'cannot flush {writer.mcap_path}: No space left')
    assert str(writer.failure).endswith(
        'keeps 10 messages, the file ends after its last whole record, without footer')
    with pytest.raises(RecordingError, match='cannot flush'):
        writer.write_message('/numbers', _numbered(15), log_time_ns=T0_NS + 15)
    writer.finish()
    assert os.path.getsize(writer.mcap_path) == size
    messages = _check_kept_bag(bag, 10, footer=False)
    assert [_number(m.data) for m in messages] == list(range(10))


def test_failed_finish_ends_the_file_after_its_last_chunk(tmp_path, monkeypatch):
    """Room for the footer but not for the last chunk and summary: finish() raises."""
    bag = tmp_path / 'finish'
    writer = BagWriter(bag, background_flush=False)
    writer.add_topic('/numbers', 'std_msgs/msg/String')
    for index in range(20):
        writer.write_message('/numbers', _numbered(index), log_time_ns=T0_NS + index)
    writer.flush()
    monkeypatch.setattr(bag_writer, '_os_write', FullDisk(os.path.getsize(writer.mcap_path) + 64))
    for index in range(20, 30):
        writer.write_message('/numbers', _numbered(index), log_time_ns=T0_NS + index)
    with pytest.raises(RecordingError, match='^cannot finish .*: No space left on device; '
                       'the bag keeps 20 messages, the file ends with a footer$'):
        writer.finish()
    writer.finish()  # idempotent
    messages = _check_kept_bag(bag, 20, footer=True)
    assert [_number(m.data) for m in messages] == list(range(20))


# --- A full disk while recording: the node -------------------------------------------------

@pytest.mark.graph
def test_recorder_node_stops_recording_on_a_full_disk(tmp_path, monkeypatch):
    """The node logs and reports the failure once, drops its subscriptions, keeps running."""
    topic = f'{PREFIX}/full_node'
    bag = tmp_path / 'node_full'
    disk = FullDisk(1 << 40)
    monkeypatch.setattr(bag_writer, '_os_write', disk)
    statuses = []
    with private_context() as context:
        talker = Node('rel_test_full_talker', context=context)
        publisher = talker.create_publisher(String, topic, RELIABLE)
        listener = Node('rel_test_full_listener', context=context)
        diagnostics = listener.create_subscription(
            DiagnosticArray, '/diagnostics', lambda array: statuses.extend(array.status), 10)
        recorder = RecorderNode(context=context, parameter_overrides=[
            Parameter('output', value=str(bag)), Parameter('topics', value=[topic]),
            Parameter('discovery_period_s', value=0.05),
            Parameter('chunk_flush_period_s', value=0.05)])
        executor = SpinningExecutor(context, [recorder, listener])
        try:
            wait_until(lambda: publisher.get_subscription_count() >= 1
                       and diagnostics.get_publisher_count() >= 1, timeout_s=20.0,
                       what='the recorder to subscribe and its diagnostics to match')
            for index in range(100):
                publisher.publish(String(data=f'{index:08d}'))
            wait_until(lambda: _flushed_total(bag) == 100, timeout_s=10.0,
                       what='100 messages flushed')
            disk.limit_bytes = os.path.getsize(bag / 'node_full_0.mcap') + 200
            index = 100
            while recorder.failure is None and index < 100_000:
                publisher.publish(String(data=f'{index:08d}'))
                index += 1
                if index % 50 == 0:
                    time.sleep(0.01)
            wait_until(lambda: any(s.name == 'recorder' for s in statuses), timeout_s=10.0,
                       what='the ERROR status on /diagnostics')
            wait_until(lambda: publisher.get_subscription_count() == 0, timeout_s=10.0,
                       what='the recorder to drop its subscription')
            assert executor.spinning
        finally:
            executor.shutdown()
            recorder.destroy_node()
            listener.destroy_node()
            talker.destroy_node()
    assert 'No space left on device' in str(recorder.failure)
    [status] = [s for s in statuses if s.name == 'recorder']
    assert status.level == DiagnosticStatus.ERROR
    assert status.message == f'recording stopped: {recorder.failure}'
    kept = recorder.topic_message_counts()[topic]
    assert {v.key: v.value for v in status.values} == {
        'bag': str(bag), 'messages_kept': str(kept)}
    assert 100 <= kept < index
    messages = _check_kept_bag(bag, kept, footer=True)
    assert [_number(m.data) for m in messages] == list(range(kept))


@pytest.mark.graph
def test_recorder_process_exits_74_on_a_full_disk(tmp_path):
    """A recorder process on a full disk: one error line, exit code 74, the bag kept."""
    topic = f'{PREFIX}/full_process'
    disk = tmp_path / 'disk'
    bag = disk / 'bag'
    statuses = []
    with mounted_tmpfs(str(disk), DISK_KIB) as mounted:
        command = _recorder_command(bag, f'topics:=[{topic}]', 'discovery_period_s:=0.05',
                                    limit_bytes=None if mounted else DISK_KIB * 1024)
        process = subprocess.Popen(command, env=child_env(), cwd=tmp_path, text=True,
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        try:
            with private_context() as context:
                talker = Node('rel_test_full_process_talker', context=context)
                publisher = talker.create_publisher(JointState, topic, RELIABLE)
                listener = Node('rel_test_full_process_listener', context=context)
                diagnostics = listener.create_subscription(
                    DiagnosticArray, '/diagnostics', lambda array: statuses.extend(array.status),
                    10)
                executor = SpinningExecutor(context, [listener])
                try:
                    wait_until(lambda: process.poll() is None
                               and publisher.get_subscription_count() >= 1
                               and diagnostics.get_publisher_count() >= 1,
                               timeout_s=30.0, what='the recorder process to subscribe')
                    message = JointState(name=[f'joint_{k}' for k in range(1, 8)],
                                         position=[0.0] * 7, velocity=[0.0] * 7)
                    sent = 0
                    deadline = time.monotonic() + 60.0
                    while process.poll() is None and time.monotonic() < deadline:
                        message.header.stamp.sec = sent
                        publisher.publish(message)
                        sent += 1
                        time.sleep(0.0005)
                    wait_until(lambda: any(s.name == 'recorder' for s in statuses),
                               timeout_s=5.0, what='the ERROR status on /diagnostics')
                finally:
                    executor.shutdown()
                    listener.destroy_node()
                    talker.destroy_node()
            stdout, stderr = process.communicate(timeout=30)
        finally:
            if process.poll() is None:
                process.kill()
                process.communicate()
        assert process.returncode == EXIT_RECORDING_FAILED, stderr
        assert 'Traceback' not in stderr
        lines = [line for line in stderr.splitlines() if 'recording stopped' in line]
        assert len(lines) == 1 and '[ERROR]' in lines[0], stderr
        assert f'{bag / "bag_0.mcap"}: No space left on device' in lines[0]
        footer = lines[0].endswith('ends with a footer')
        messages = _check_kept_bag(bag, int(lines[0].split(' keeps ')[1].split()[0]),
                                   footer=footer)
    assert 0 < len(messages) < sent
    assert [load_sequence(m.data) // 1000 for m in messages] == list(range(len(messages)))
    [status] = [s for s in statuses if s.name == 'recorder']
    assert status.level == DiagnosticStatus.ERROR and 'No space left on device' in status.message


# --- Load ----------------------------------------------------------------------------------

LOAD_TOPICS = 4
LOAD_RATE_HZ = 1000.0


def _delivered(mcap_path: str, topics: list) -> tuple[dict, dict]:
    """Return the messages per topic (from the summary) and their sequence numbers."""
    with open(mcap_path, 'rb') as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None, 'the bag has no summary'
    ids = {c.topic: c.id for c in summary.channels.values()}
    counts = {t: summary.statistics.channel_message_counts.get(ids.get(t), 0) for t in topics}
    sequences = {topic: [] for topic in topics}
    for message in read_truncated_bag(mcap_path):
        sequences[message.topic].append(load_sequence(message.data))
    return counts, sequences


@pytest.mark.graph
@pytest.mark.slow
def test_four_topics_at_1khz_for_60_s_in_one_process_lose_nothing(
        tmp_path, record_testsuite_property, capsys):
    """240,000 JointState messages from one process are all in the bag, in order."""
    topics = [f'{PREFIX}/load_{k}' for k in range(LOAD_TOPICS)]
    count = int(LOAD_RATE_HZ * 60)
    bag = tmp_path / 'load'
    with private_context() as context:
        talker = Node('rel_test_load_talker', context=context)
        publishers = [talker.create_publisher(JointState, topic, RELIABLE) for topic in topics]
        recorder = RecorderNode(context=context, parameter_overrides=[
            Parameter('output', value=str(bag)), Parameter('topics', value=topics),
            Parameter('discovery_period_s', value=0.05)])
        executor = SpinningExecutor(context, [recorder])  # spun by its own thread
        try:
            wait_until(lambda: all(p.get_subscription_count() >= 1 for p in publishers),
                       timeout_s=20.0, what='the recorder to subscribe to the four topics')
            cpu_start_s = time.process_time()
            pace = publish_paced(publishers, count, LOAD_RATE_HZ)
            with contextlib.suppress(AssertionError):  # the counts are checked below
                wait_until(lambda: sum(recorder.topic_message_counts().values())
                           >= count * LOAD_TOPICS, timeout_s=20.0, what='every message')
            cpu_s = time.process_time() - cpu_start_s
        finally:
            executor.shutdown()
            recorder.destroy_node()
            talker.destroy_node()
    counts, sequences = _delivered(str(bag / 'load_0.mcap'), topics)
    _report(record_testsuite_property, capsys, 'in_process_load', {
        'published_per_topic': count, 'delivered': {t.rsplit('/', 1)[1]: counts[t]
                                                    for t in topics},
        'publish_rate_hz': round(pace.rate_hz, 2), 'elapsed_s': round(pace.elapsed_s, 2),
        'max_publish_lag_ms': round(pace.max_lag_s * 1e3, 2),
        'process_cpu_s': round(cpu_s, 1)})
    assert pace.rate_hz == pytest.approx(LOAD_RATE_HZ, rel=0.02)
    for topic in topics:
        assert counts[topic] == count, topic
        assert sequences[topic] == list(range(count)), topic


LOAD_PUBLISHER = """
import json, sys
sys.path.insert(0, sys.argv[1])
import rclpy
from rclpy.duration import Duration
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from ros_fixtures import publish_paced, wait_until
topics, count, rate_hz = json.loads(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4])
rclpy.init()
node = rclpy.create_node('rel_test_load_publisher')
qos = QoSProfile(depth=int(sys.argv[5]), reliability=ReliabilityPolicy.RELIABLE)
publishers = [node.create_publisher(JointState, topic, qos) for topic in topics]
wait_until(lambda: all(p.get_subscription_count() >= 1 for p in publishers), timeout_s=60.0,
           what='the recorder to subscribe')
pace = publish_paced(publishers, count, rate_hz)
acked = all([p.wait_for_all_acked(Duration(seconds=10)) for p in publishers])
print(json.dumps({'published_per_topic': count, 'rate_hz': pace.rate_hz,
                  'elapsed_s': pace.elapsed_s, 'max_lag_s': pace.max_lag_s, 'acked': acked}))
node.destroy_node()
rclpy.shutdown()
"""


@pytest.mark.graph
@pytest.mark.slow
def test_four_topics_at_1khz_across_processes_are_counted(
        tmp_path, record_testsuite_property, capsys):
    """Publisher and recorder processes: delivered vs published is reported, >= 95 %."""
    topics = [f'{PREFIX}/cross_load_{k}' for k in range(LOAD_TOPICS)]
    count = int(LOAD_RATE_HZ * 20)
    bag = tmp_path / 'cross'
    recorder = subprocess.Popen(
        _recorder_command(bag, f'topics:=[{",".join(topics)}]', 'discovery_period_s:=0.05'),
        env=child_env(), cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True)
    try:
        publisher = subprocess.run(
            [sys.executable, '-c', LOAD_PUBLISHER, TEST_DIR, json.dumps(topics), str(count),
             str(LOAD_RATE_HZ), str(SUBSCRIPTION_DEPTH)],
            env=child_env(), cwd=tmp_path, capture_output=True, text=True, timeout=180)
        assert publisher.returncode == 0, publisher.stderr
        published = json.loads(publisher.stdout.strip().splitlines()[-1])
        total, last = -1, (time.monotonic(), -1)
        while time.monotonic() - last[0] < 3.0 and total < count * LOAD_TOPICS:
            assert recorder.poll() is None, recorder.communicate()
            total = _flushed_total(bag)
            if total != last[1]:
                last = (time.monotonic(), total)
            time.sleep(0.1)
        recorder.send_signal(signal.SIGINT)
        _, stderr = recorder.communicate(timeout=30)
    finally:
        if recorder.poll() is None:
            recorder.kill()
            recorder.communicate()
    assert recorder.returncode == 0, stderr
    counts, sequences = _delivered(str(bag / 'cross_0.mcap'), topics)
    delivered = sum(counts.values())
    _report(record_testsuite_property, capsys, 'cross_process_load', {
        'published_per_topic': count, 'delivered': {t.rsplit('/', 1)[1]: counts[t]
                                                    for t in topics},
        'delivered_percent': round(100.0 * delivered / (count * LOAD_TOPICS), 3),
        'publish_rate_hz': round(published['rate_hz'], 2),
        'max_publish_lag_ms': round(published['max_lag_s'] * 1e3, 2),
        'all_acked': published['acked']})
    for topic in topics:
        assert counts[topic] == len(sequences[topic]) <= count, topic
        assert sequences[topic] == sorted(set(sequences[topic])), f'{topic}: order, duplicates'
        assert all(0 <= s < count for s in sequences[topic]), topic
    assert delivered >= 0.95 * count * LOAD_TOPICS
