"""
ftplanner review of logs that another robot or tool wrote: no graph, no demo run needed.

The logs (see ``foreign_logs``) are written by mcap-ros2-support's writer, by rosbags' writer
and by the package's BagWriter, with the joints listed in a new order in every message,
namespaced topics, no metadata.yaml, two locks, commands of three types or none, cut files.
"""

import json

from fault_tolerant_planner.tools.cli import main
from fault_tolerant_planner.tools.log_reader import read_messages
from fault_tolerant_planner.tools.run_summary import summarize
from foreign_logs import (
    JOINTS, LOCKS, PERIOD_S, RECEIVE_DELAY_NS, two_lock_run, write_bag_writer, write_mcap_ros2,
    write_rosbags)
import numpy as np
import pytest

WRITERS = {'mcap-ros2': lambda path, run: write_mcap_ros2(path.with_suffix('.mcap'), run),
           'rosbags': write_rosbags}
ORDER = ['--joints', ','.join(JOINTS)]


def review_json(argv: list[str], capsys) -> dict:
    code = main(['review', *argv, '--json'])
    out = capsys.readouterr()
    assert code == 0, out.err
    return json.loads(out.out)


def review_text(argv: list[str], capsys) -> str:
    code = main(['review', *argv])
    out = capsys.readouterr()
    assert code == 0, out.err
    return out.out


def by_joint(values: list, joints: list[str]) -> np.ndarray:
    """Values listed in the report's joint order, in the order of JOINTS."""
    return np.array([values[joints.index(j)] for j in JOINTS], dtype=float)


@pytest.mark.parametrize('writer', sorted(WRITERS))
@pytest.mark.parametrize('commands', ['joint_state', 'array', 'trajectory'])
def test_commands_of_every_type_and_two_locks(writer, commands, tmp_path, capsys):
    run = two_lock_run(commands)
    log = WRITERS[writer](tmp_path / 'log', run)
    assert not (tmp_path / 'log' / 'metadata.yaml').exists()
    figures = review_json([str(log), *ORDER], capsys)
    source = figures['source']
    assert source['joint_states_topic'] == '/robot1/joint_states'
    assert source['commands_topic'].startswith('/robot1/')
    assert source['namespace'] == '/robot1' and source['truncated'] is False
    assert figures['joints'] == list(JOINTS)
    assert len(figures['locks']) == 2 and figures['lock'] == figures['locks'][0]['lock']
    for row, (column, t, switch, _), commanded, measured in zip(
            figures['locks'], LOCKS, run.commanded, run.measured):
        assert row['lock']['locked_joints'] == [JOINTS[column]]
        assert row['lock']['switch_tick'] == switch
        assert row['lock']['switch_time_s'] == pytest.approx(switch * PERIOD_S)
        # Float64MultiArray has no stamp: time 0 is its first log time, 1 ms late.
        late = RECEIVE_DELAY_NS * 1e-9 if commands == 'array' else 0.0
        assert row['lock']['lock_message_time_s'] == pytest.approx(t - late, abs=1e-9)
        assert row['lock']['locked_zero_after_switch'] is True
        np.testing.assert_allclose(row['jump']['commanded']['jump_rad_s'], commanded,
                                   atol=1e-12)
        np.testing.assert_allclose(row['jump']['measured']['jump_rad_s'], measured,
                                   atol=1e-12)
    text = review_text([str(log), *ORDER], capsys)
    assert 'Locks (2 in the log)' in text and 'Lock 2 of 2' in text
    assert 'joint states read from /robot1/joint_states' in text
    if commands != 'joint_state':
        assert f'commands read from {source["commands_topic"]}' in text


@pytest.mark.parametrize('writer', sorted(WRITERS))
def test_joint_states_alone_give_the_measured_jump(writer, tmp_path, capsys):
    """No commands: each lock's jump from the states, equal to the run with commands."""
    run = two_lock_run('none')
    log = WRITERS[writer](tmp_path / 'log', run)
    figures = review_json([str(log)], capsys)
    assert figures['source']['commands_topic'] is None
    assert figures['commands'] is None
    joints = figures['joints']
    assert sorted(joints) == sorted(JOINTS)         # the first message's order
    for row, measured, commanded in zip(figures['locks'], run.measured, run.commanded):
        jump = row['jump']
        assert jump['commanded'] is None and row['lock']['switch_tick'] is None
        assert jump['dt_source'] == 'measured window'
        values = by_joint(jump['measured']['jump_rad_s'], joints)
        np.testing.assert_allclose(values, measured, atol=1e-12)
        # The same as the commanded jump up to the drift of the planned motion.
        assert np.linalg.norm(values) == pytest.approx(np.linalg.norm(commanded), rel=0.05)
    with_commands = review_json([str(WRITERS[writer](tmp_path / 'cmd', two_lock_run()))],
                                capsys)
    for row, alone in zip(with_commands['locks'], figures['locks']):
        np.testing.assert_array_equal(
            by_joint(row['jump']['measured']['jump_rad_s'], with_commands['joints']),
            by_joint(alone['jump']['measured']['jump_rad_s'], joints))
    text = review_text([str(log)], capsys)
    assert 'commands none' in text and 'measured from the joint states alone' in text


def test_noisy_joint_states(tmp_path, capsys):
    """Velocity noise of 2e-4 rad/s (the simulated arm's option): the jumps within 5 %."""
    run = two_lock_run('none', noise_std=2e-4)
    figures = review_json([str(write_mcap_ros2(tmp_path / 'noisy.mcap', run))], capsys)
    assert len(figures['locks']) == 2
    for row, measured in zip(figures['locks'], run.measured):
        values = by_joint(row['jump']['measured']['jump_rad_s'], figures['joints'])
        assert np.linalg.norm(values - measured) <= 0.05 * np.linalg.norm(measured)


def test_float64_array_needs_the_joint_order(tmp_path, capsys):
    log = write_mcap_ros2(tmp_path / 'array.mcap', two_lock_run('array'))
    code = main(['review', str(log)])
    err = capsys.readouterr().err
    assert code == 2 and len(err.splitlines()) == 1
    assert 'Float64MultiArray of 4 values' in err and '--joints' in err
    # Positions in the array: velocities are their differences, the jumps one tick later.
    figures = review_json([str(log), *ORDER, '--command-interface', 'position'], capsys)
    assert any('carries positions' in n for n in figures['notes'])


def test_cut_files_keep_what_precedes_the_cut(tmp_path, capsys):
    run = two_lock_run('joint_state')
    data = write_mcap_ros2(tmp_path / 'whole.mcap', run, chunk_size=4096).read_bytes()
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(data[:int(len(data) * 0.55)])
    figures = review_json([str(cut)], capsys)
    assert figures['source']['truncated'] is True
    assert len(figures['locks']) == 1               # the second lock came after the cut
    np.testing.assert_allclose(
        by_joint(figures['jump']['commanded']['jump_rad_s'], figures['joints']),
        run.commanded[0], atol=1e-12)
    assert 'TRUNCATED' in review_text([str(cut)], capsys).splitlines()[0]


def test_cut_rosbags_file_is_a_one_line_error(tmp_path, capsys):
    """Cut a rosbags file: it writes every message in one chunk at the end, so none is left."""
    rosbag = write_rosbags(tmp_path / 'rosbag', two_lock_run('joint_state'))
    data = next(rosbag.glob('*.mcap')).read_bytes()
    (tmp_path / 'cut.mcap').write_bytes(data[:int(len(data) * 0.55)])
    code = main(['review', str(tmp_path / 'cut.mcap')])
    err = capsys.readouterr().err
    assert code == 2 and len(err.splitlines()) == 1 and 'truncated' in err


def test_several_state_topics_are_not_guessed(tmp_path, capsys):
    run = two_lock_run('none')
    run.records += [(log_ns, topic.replace('/robot1/', '/robot2/'), kind, message)
                    for log_ns, topic, kind, message in run.records]
    run.records.sort(key=lambda r: r[0])
    log = write_mcap_ros2(tmp_path / 'two.mcap', run)
    code = main(['review', str(log)])
    err = capsys.readouterr().err
    assert code == 2 and '/robot1/joint_states, /robot2/joint_states' in err
    figures = review_json([str(log), '--joint-states', '/robot2/joint_states'], capsys)
    assert figures['source']['namespace'] == '/robot2' and len(figures['locks']) == 2


def test_explicit_namespace_limits_the_lookup(tmp_path, capsys):
    log = write_mcap_ros2(tmp_path / 'log.mcap', two_lock_run('joint_state'))
    figures = review_json([str(log), '--namespace', '/', '--joint-states',
                           '/robot1/joint_states', '--commands', 'robot1/joint_commands'],
                          capsys)
    assert figures['lock'] is None and figures['locks'] == []
    assert figures['commands']['count'] == 160


@pytest.mark.parametrize('task_time', [True, False])
def test_ticks_from_the_planners_task_time(task_time, tmp_path, capsys):
    """A recording that missed the first 20 ticks still numbers them as the planner did."""
    run = two_lock_run('joint_state', namespace='', first_tick=20, task_time=task_time)
    bag = write_bag_writer(tmp_path / 'late', run)
    figures = review_json([str(bag)], capsys)
    shift = 0 if task_time else 20
    for row, (_, t, switch, _) in zip(figures['locks'], LOCKS):
        assert row['lock']['switch_tick'] == switch - shift
        assert row['lock']['switch_time_s'] == pytest.approx((switch - shift) * PERIOD_S,
                                                             abs=1e-12)
        assert row['lock']['lock_message_time_s'] == pytest.approx(t - shift * PERIOD_S)
    assert figures['source']['ticks_from'] == ('planner/task_time' if task_time
                                               else 'first recorded command')
    fallback = [n for n in figures['notes'] if 'no planner/task_time' in n]
    assert bool(fallback) != task_time
    # The demo's summary reads the same figures.
    summary = summarize(read_messages(bag), JOINTS, JOINTS[1], nominal_period_s=PERIOD_S)
    assert summary.command_count == 140
    assert summary.switch_tick == LOCKS[0][2] - shift
    np.testing.assert_allclose(summary.jump, run.commanded[0], atol=1e-12)
    assert summary.locked_joint_zero_after_switch is True
    assert summary.mean_period_s == pytest.approx(PERIOD_S)
    assert summary.p99_period_error_s == pytest.approx(0.0, abs=1e-9)
    assert np.all(np.isnan(summary.max_deviation))
    other = summarize(read_messages(bag), JOINTS, JOINTS[3], nominal_period_s=PERIOD_S)
    assert other.switch_tick == LOCKS[1][2] - shift
    assert summarize(read_messages(bag), JOINTS, None,
                     nominal_period_s=PERIOD_S).switch_tick is None


def test_lock_message_in_a_parent_namespace(tmp_path, capsys):
    """A driver's /arm/joint_states and a lock published at the root: found in the parent."""
    run = two_lock_run('none', namespace='/lab/arm')
    run.records = [(t, topic.replace('/lab/arm/fault/', '/fault/'), kind, message)
                   for t, topic, kind, message in run.records]
    log = write_rosbags(tmp_path / 'log', run)
    figures = review_json([str(log)], capsys)
    assert figures['source']['namespace'] == '/lab/arm'
    assert [r['lock']['locked_joints'] for r in figures['locks']] == [[JOINTS[1]], [JOINTS[3]]]
    assert review_json([str(log), '--namespace', '/lab/arm'], capsys)['locks'] == []
