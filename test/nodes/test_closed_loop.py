"""The main job end to end: four node processes, a lock injected on a topic, MCAP recorded."""

from fault_tolerant_planner.core.coefficient_file import load_coefficient_file
from fault_tolerant_planner.core.delayed_lock import simulate_loop
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import numpy as np
import pytest
from rosbags.highlevel import AnyReader
import yaml

# Every test reads the demo runs (conftest.demo_runs: two closed-loop runs of the ROS graph).
pytestmark = [pytest.mark.graph, pytest.mark.slow]


def test_commands_at_20_hz_and_clean_exit(demo_runs):
    _, summary = demo_runs['compensated']
    assert summary['mean_period_s'] == pytest.approx(0.05, rel=0.01)
    assert summary['commands'] >= 240
    assert set(summary['exit_codes'].values()) == {0}


def test_lock_switch_jump_and_deviation(demo_runs, scenario_43):
    folder, summary = demo_runs['compensated']
    _, c0 = demo_runs['c0']
    assert summary['locked_joint_zero_after_switch']
    # The lock is published after the command of t = 6.0 s; the planner switches next tick
    # (or, on a loaded machine, one later).
    assert summary['lock_tick'] == 120 and 1 <= summary['switch_delay_ticks'] <= 2
    assert max(summary['max_deviation_m']) <= 0.01
    # Independent prediction: the step-by-step model with the lock at the lock tick, the
    # switch when the planner made it, and the planner's feedback gain.
    path = scenario_43.path()
    c = load_coefficient_file(folder / 'coefficient.yaml', scenario=scenario_43).function(
        path.times)
    predicted = simulate_loop(scenario_43.arm, path, scenario_43.start_configuration, c,
                              locked=(1,), lock_step=summary['lock_tick'],
                              delay_steps=summary['switch_delay_ticks'],
                              gain=summary['feedback_gain'])
    assert summary['jump_norm_rad_s'] == pytest.approx(np.linalg.norm(predicted.jump),
                                                       rel=0.2)
    assert c0['jump_norm_rad_s'] >= 3 * summary['jump_norm_rad_s']


def test_every_published_message_is_in_the_bag(demo_runs):
    # Each node writes what it published at exit; the demo adds its one lock message.
    for name in ('compensated', 'c0'):
        _, summary = demo_runs[name]
        published = summary['published_counts']
        # At least the task's ticks 0..240 of the 12 s task (holds before and after it are
        # published and recorded too).
        assert 241 <= summary['commands'] <= published['/joint_commands']
        assert summary['message_counts'] == published
        assert published['/fault/joint_lock'] == 1 and published['/joint_states'] > 1000


def test_bag_opens_with_rosbags_and_mcap_ros2(demo_runs):
    folder, summary = demo_runs['compensated']
    bag = folder / 'bag'
    with AnyReader([bag]) as reader:
        counts = {}
        for connection, _, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
            if connection.topic == '/fault/joint_lock':
                assert msg.data == 'joint_2'
    assert counts == summary['message_counts']
    with open(next(bag.glob('*.mcap')), 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == 'ros2'
        decoded = sum(1 for _ in reader.iter_decoded_messages())
    assert decoded == sum(summary['message_counts'].values())
    metadata = yaml.safe_load((bag / 'metadata.yaml').read_text())
    info = metadata['rosbag2_bagfile_information']
    assert info['storage_identifier'] == 'mcap'
    assert info['message_count'] == decoded


def test_locked_set_in_the_log(demo_runs):
    folder, _ = demo_runs['compensated']
    with open(next((folder / 'bag').glob('*.mcap')), 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        locked = [m for _, _, _, m in reader.iter_decoded_messages(
            topics=['/planner/locked_joints'])]
    assert [list(m.name) for m in locked] == [[], ['joint_2']]
    assert np.isfinite(locked[-1].position[0])
