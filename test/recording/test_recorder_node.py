"""RecorderNode on a real ROS graph: every published message lands in the bag, exactly once."""

import datetime
import os
from pathlib import Path
import signal
import subprocess
import sys

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from fault_tolerant_planner.nodes.recorder_node import (
    adapted_qos, default_output_path, is_hidden_topic, offered_qos_from_profile, ParameterError,
    RecorderNode)
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from ros_fixtures import child_env, private_context, SpinningExecutor, wait_until
from rosbags.highlevel import AnyReader
from sensor_msgs.msg import JointState
from std_msgs.msg import Header, String
import yaml

N = 25
PREFIX = f'/rec_test_{os.getpid()}'
JOINT, TEXT, DIAG = (f'{PREFIX}/joint_states', f'{PREFIX}/text', f'{PREFIX}/diagnostics')
TYPES = {JOINT: JointState, TEXT: String, DIAG: DiagnosticArray}
# Recorder nodes in this process or as child processes (all but the QoS rules test).
pytestmark = pytest.mark.graph


def _joint(i: int) -> JointState:
    return JointState(header=Header(stamp=Time(sec=i, nanosec=7 * i), frame_id='base'),
                      name=[f'j{k}' for k in range(7)], position=[0.1 * i + k for k in range(7)],
                      velocity=[float(i)] * 7, effort=[])


def _diagnostics(i: int) -> DiagnosticArray:
    return DiagnosticArray(status=[DiagnosticStatus(
        level=DiagnosticStatus.WARN if i % 2 else DiagnosticStatus.OK, name=f'joint {i % 7}',
        message='locked' if i % 2 else 'ok', hardware_id='arm',
        values=[KeyValue(key='index', value=str(i))])])


def _bag_messages(mcap_path: str):
    """Return {topic: [raw data]} in file order, and the channels by topic."""
    with open(mcap_path, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None, 'the bag has no summary'
        by_topic = {}
        for decoded in reader.iter_decoded_messages(log_time_order=False):
            by_topic.setdefault(decoded.channel.topic, []).append(decoded.message.data)
            assert decoded.decoded_message is not None
            assert decoded.message.publish_time <= decoded.message.log_time
    return by_topic, {c.topic: c for c in summary.channels.values()}, summary


def _offered(channel) -> list:
    return yaml.safe_load(channel.metadata['offered_qos_profiles'])


@pytest.mark.parametrize('poll', [True, False])
def test_records_three_topics_in_process(tmp_path, poll):
    """
    Three topics of three types are recorded completely, once, with their QoS.

    Both ways of taking messages: polled queues and one executor callback per message.
    """
    bag = tmp_path / 'graph'
    sent = {topic: [] for topic in TYPES}
    with private_context() as context:
        talker = Node('rec_test_talker', context=context)
        publishers = {
            JOINT: talker.create_publisher(JointState, JOINT, QoSProfile(depth=N)),
            TEXT: talker.create_publisher(String, TEXT, QoSProfile(
                depth=N + 1, durability=DurabilityPolicy.TRANSIENT_LOCAL)),
            DIAG: talker.create_publisher(DiagnosticArray, DIAG, QoSProfile(depth=N)),
        }
        latched = String(data='published before the recorder started')
        publishers[TEXT].publish(latched)
        sent[TEXT].append(latched)
        recorder = RecorderNode(context=context, parameter_overrides=[
            Parameter('output', value=str(bag)), Parameter('discovery_period_s', value=0.05),
            Parameter('poll_queues', value=poll)])
        executor = SpinningExecutor(context, [talker, recorder])
        try:
            wait_until(lambda: all(p.get_subscription_count() >= 1 for p in publishers.values()),
                       timeout_s=20.0, what='the recorder to subscribe to the three topics')
            wait_until(lambda: recorder.topic_message_counts().get(TEXT) == 1, timeout_s=10.0,
                       what='the transient_local message published before the recorder')
            for i in range(N):
                for topic, message in ((JOINT, _joint(i)), (TEXT, String(data=f'text {i}')),
                                       (DIAG, _diagnostics(i))):
                    publishers[topic].publish(message)
                    sent[topic].append(message)
            expected = {topic: len(messages) for topic, messages in sent.items()}
            wait_until(lambda: {t: recorder.topic_message_counts().get(t) for t in TYPES}
                       == expected, timeout_s=20.0, what=f'{expected} recorded messages')
        finally:
            executor.shutdown()
            recorder.destroy_node()
            talker.destroy_node()
    recorder.stop()  # idempotent
    assert set(TYPES) <= set(recorder.recorded_topics)
    assert '/rosout' not in recorder.recorded_topics
    assert '/parameter_events' not in recorder.recorded_topics

    by_topic, channels, summary = _bag_messages(str(bag / 'graph_0.mcap'))
    for topic, message_type in TYPES.items():
        received = [deserialize_message(data, message_type) for data in by_topic[topic]]
        assert received == sent[topic], topic
        assert summary.statistics.channel_message_counts[channels[topic].id] == len(sent[topic])
        assert summary.schemas[channels[topic].schema_id].name == (
            message_type.__module__.split('.')[0] + '/msg/' + message_type.__name__)
    assert '/rosout' not in channels
    assert [q['durability'] for q in _offered(channels[TEXT])] == ['transient_local']
    assert [q['durability'] for q in _offered(channels[JOINT])] == ['volatile']
    assert {q['reliability'] for t in TYPES for q in _offered(channels[t])} == {'reliable'}
    assert channels[JOINT].metadata['topic_type_hash'].startswith('RIHS01_')

    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in meta['topics_with_message_count']}
    assert {t: counts[t] for t in TYPES} == {t: len(m) for t, m in sent.items()}
    with AnyReader([bag]) as reader:
        connections = [c for c in reader.connections if c.topic in TYPES]
        texts = [reader.deserialize(raw, c.msgtype) for c, _, raw in
                 reader.messages(connections=connections)]
        durability = {c.topic: c.ext.offered_qos_profiles[0].durability.name
                      for c in connections}
    assert len(texts) == sum(len(m) for m in sent.values())
    assert durability[TEXT] == 'TRANSIENT_LOCAL' and durability[DIAG] == 'VOLATILE'


@pytest.mark.parametrize('overrides, name', [
    ([Parameter('topics', value=['/ok', ' '])], 'topics'),
    ([Parameter('discovery_period_s', value=20.0)], 'discovery_period_s'),
    ([Parameter('chunk_flush_period_s', value='fast')], 'chunk_flush_period_s'),
])
def test_bad_parameters_raise_parameter_error(tmp_path, overrides, name):
    """Malformed parameters raise ParameterError naming the parameter."""
    with private_context() as context:
        with pytest.raises(ParameterError) as caught:
            RecorderNode(context=context, parameter_overrides=[
                Parameter('output', value=str(tmp_path / 'bag'))] + overrides)
    assert caught.value.parameter == name and name in str(caught.value)


def _recorder_command(bag: Path, *parameters: str) -> list:
    return [sys.executable, '-m', 'fault_tolerant_planner.nodes.recorder_node', '--ros-args',
            '-p', f'output:={bag}', '-p', 'discovery_period_s:=0.05', *parameters]


def _flushed_count(bag: Path, topic: str) -> int:
    try:
        meta = yaml.safe_load((bag / 'metadata.yaml').read_text())
    except OSError:
        return -1
    return next((t['message_count'] for t in meta['rosbag2_bagfile_information'][
        'topics_with_message_count'] if t['topic_metadata']['name'] == topic), -1)


@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM])
def test_recorder_process_finishes_the_bag_on_signal(tmp_path, signum):
    """SIGINT and SIGTERM finish the bag of a recorder process."""
    topic = f'{PREFIX}/{signum.name.lower()}'
    bag = tmp_path / 'run'
    selection = ['-p', f'topics:=[{topic}]'] if signum == signal.SIGINT else []
    process = subprocess.Popen(_recorder_command(bag, *selection), env=child_env(),
                               cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True)

    def running_and(condition):
        assert process.poll() is None, f'recorder exited: {process.communicate()}'
        return condition()

    try:
        with private_context() as context:
            talker = Node('rec_test_process_talker', context=context)
            publisher = talker.create_publisher(String, topic, QoSProfile(depth=N))
            wait_until(lambda: running_and(lambda: publisher.get_subscription_count() >= 1),
                       timeout_s=30.0, what='the recorder process to subscribe')
            for i in range(N):
                publisher.publish(String(data=f'message {i}'))
            wait_until(lambda: running_and(lambda: _flushed_count(bag, topic) == N),
                       timeout_s=20.0, what=f'{N} messages flushed', period_s=0.05)
            talker.destroy_node()
        process.send_signal(signum)
        stdout, stderr = process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    assert process.returncode == 0, stderr
    assert f'recording to bag folder {bag}' in stderr and 'Traceback' not in stderr
    by_topic, channels, summary = _bag_messages(str(bag / 'run_0.mcap'))
    assert [deserialize_message(d, String).data for d in by_topic[topic]] == [
        f'message {i}' for i in range(N)]
    assert summary.statistics.channel_message_counts[channels[topic].id] == N
    assert _flushed_count(bag, topic) == N
    if signum == signal.SIGINT:
        assert set(channels) == {topic}


@pytest.mark.parametrize('parameters, name', [
    (["topics:=['/ok', '']"], 'topics'),
    (['discovery_period_s:=50.0'], 'discovery_period_s'),
    (['output:={blocker}/bag'], 'output'),
])
def test_recorder_process_rejects_bad_parameter_with_exit_code_2(tmp_path, parameters, name):
    """A bad parameter stops the process: one line, exit code 2."""
    blocker = tmp_path / 'a_file'
    blocker.write_text('not a folder')
    command = [sys.executable, '-m', 'fault_tolerant_planner.nodes.recorder_node', '--ros-args']
    for parameter in parameters:
        command += ['-p', parameter.format(blocker=blocker)]
    result = subprocess.run(command, env=child_env(), cwd=tmp_path, capture_output=True,
                            text=True, timeout=60)
    assert result.returncode == 2, result.stderr
    lines = [line for line in result.stderr.splitlines() if 'cannot start' in line]
    assert len(lines) == 1 and lines[0].startswith(f'[recorder] cannot start: parameter {name}: ')
    assert 'Traceback' not in result.stderr


def test_qos_adaptation_and_topic_rules():
    """The QoS is adapted as rosbag2 adapts it; hidden topics and default path follow rules."""
    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    lossy = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
    both = adapted_qos([latched, latched])
    assert (both.reliability, both.durability) == (
        ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL)
    mixed = adapted_qos([latched, lossy])
    assert (mixed.reliability, mixed.durability) == (
        ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE)
    offered = offered_qos_from_profile(latched)
    assert (offered.history, offered.depth, offered.durability) == (
        'keep_last', 1, 'transient_local')
    assert is_hidden_topic('/a/_action/status') and not is_hidden_topic('/a/b_c')
    stamp = datetime.datetime(2025, 1, 2, 3, 4, 5, tzinfo=datetime.timezone.utc)
    assert default_output_path(stamp) == 'rosbag2_2025_01_02-03_04_05'
