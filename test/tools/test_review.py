"""ftplanner review: the lock and its jumps read back from recorded runs, ours and foreign."""

import csv
import json
import subprocess
import sys

from conftest import CONFIG, ros_child_env, unique_domain_id
from fault_tolerant_planner.core.trajectory import simulate
from fault_tolerant_planner.tools import log_reader
from fault_tolerant_planner.tools.cli import main
import numpy as np
from PIL import Image
import pytest
from review_fixtures import (
    by_name, decoded, LOCK_BEFORE_TICK_S, RECEIVE_DELAY_NS, write_foreign_mcap, write_plain_bag,
    write_string_bag)

JOINTS = tuple(f'joint_{i}' for i in range(1, 8))


def review(argv: list[str], capsys) -> tuple[int, str, str]:
    """Run ``ftplanner review ARGV`` in this process: exit code, stdout, stderr."""
    code = main(['review', *argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def review_json(argv: list[str], capsys) -> dict:
    code, out, err = review([*argv, '--json'], capsys)
    assert code == 0, err
    return json.loads(out)


def raw_commanded_velocities(bag) -> np.ndarray:
    """Return the recorded commands' velocities, shape (commands, 7), rad/s."""
    return np.array([by_name(m, 'velocity', JOINTS) for _, m in decoded(bag, '/joint_commands')])


def raw_switch(velocity: np.ndarray) -> int:
    """Return the switch index of the raw command velocities: joint_2 zero from there on."""
    return int(np.flatnonzero(velocity[:, 1] != 0.0)[-1] + 1)


def raw_commanded_jump(bag) -> tuple[int, np.ndarray]:
    """Switch index and jump from the raw commands."""
    velocity = raw_commanded_velocities(bag)
    switch = raw_switch(velocity)
    return switch, velocity[switch] - velocity[switch - 1]


def _ns(time) -> int:
    return time.sec * 1_000_000_000 + time.nanosec


def task_time_origin_ns(bag) -> int:
    """Stamp of task time 0: the median of stamp - time_ref of planner/task_time."""
    return int(np.median([_ns(m.header.stamp) - _ns(m.time_ref)
                          for _, m in decoded(bag, '/planner/task_time')]))


def raw_task_time(bag, index: int) -> tuple[int, float]:
    """
    Return the planner's tick and task time (s) of the command at ``index`` of the bag.

    From planner/task_time, matched by stamp, read with mcap-ros2-support.
    """
    command = decoded(bag, '/joint_commands')[index][1]
    by_stamp = {_ns(m.header.stamp): _ns(m.time_ref) for _, m in
                decoded(bag, '/planner/task_time')}
    t_ns = by_stamp[_ns(command.header.stamp)]
    return round(t_ns / 50_000_000), t_ns * 1e-9


def simulated_jump(folder, switch_tick: int, lock_time_s: float, c0: bool, tmp_path,
                   summary) -> np.ndarray:
    """
    ``ftplanner simulate`` of the same lock: qd_{f+1} - qd_f at the switch from its CSV.

    The lock is in the tick during which the lock message came (its task time), the switch
    when the planner made it, with the planner's feedback gain (rad/s).
    """
    out = tmp_path / f'sim_{switch_tick}_{c0}.csv'
    extra = [] if c0 else ['--ck', str(folder / 'coefficient.yaml')]
    lock_tick = int(lock_time_s // 0.05)
    assert main(['simulate', *extra, '--lock', 'joint_2', '--at', str(lock_tick * 0.05),
                 '--switch-delay', str(switch_tick - lock_tick), '--feedback-gain',
                 str(summary['feedback_gain']), '--csv', str(out)]) == 0
    rows = np.array(list(csv.reader(out.open()))[1:], dtype=float)
    qd = rows[:, 8:15]
    return qd[switch_tick + 1] - qd[switch_tick]


@pytest.mark.parametrize('name', ['compensated', 'c0'])
@pytest.mark.graph
@pytest.mark.slow
def test_jump_agrees_with_raw_log_planner_and_simulate(name, demo_runs, capsys, tmp_path):
    folder, summary = demo_runs[name]
    figures = review_json([str(folder / 'bag')], capsys)
    jump = figures['jump']
    commanded = np.array(jump['commanded']['jump_rad_s'])
    # Independent recomputation from the raw commands, read with mcap-ros2-support.
    index, raw = raw_commanded_jump(folder / 'bag')
    switch, task_time = raw_task_time(folder / 'bag', index)
    assert figures['lock']['switch_tick'] == switch == summary['switch_tick']
    assert figures['lock']['switch_time_s'] == pytest.approx(task_time, abs=1e-9)
    assert figures['source']['ticks_from'] == 'planner/task_time'

    np.testing.assert_allclose(commanded, raw, rtol=0, atol=1e-15)
    # The planner's own: planner/velocity_jump and the norm in its diagnostics.
    _, own = decoded(folder / 'bag', '/planner/velocity_jump')[0]
    np.testing.assert_allclose(commanded, by_name(own, 'velocity', JOINTS), atol=1e-15)
    assert jump['commanded']['norm_rad_s'] == pytest.approx(summary['jump_norm_rad_s'],
                                                            rel=1e-12)
    assert jump['planner']['diagnostics_norm_rad_s'] == pytest.approx(
        np.linalg.norm(raw), rel=1e-12)
    dt = figures['jump']['dt_s']
    assert dt == pytest.approx(0.05, rel=0.02)
    np.testing.assert_allclose(jump['commanded']['accel_rad_s2'], raw / dt, rtol=1e-12)
    # The step-by-step model of the same lock: the norm within 20 %, every joint within 20 %
    # of the norm. The planner acts on joint states sampled up to a period of the arm late,
    # so each component moves by a share of the norm (10 % at most in six loaded runs, 4 %
    # for the norm): a bound relative to each component says nothing for the smaller ones
    # (joint_1 at 0.3 of the norm was 23 % off once).
    predicted = simulated_jump(folder, switch, figures['lock']['lock_message_time_s'],
                               name == 'c0', tmp_path, summary)
    assert jump['commanded']['norm_rad_s'] == pytest.approx(np.linalg.norm(predicted),
                                                            rel=0.2)
    large = np.abs(predicted) >= 0.25 * np.linalg.norm(predicted)
    assert large[1] and large.sum() >= 2
    assert np.all(np.sign(commanded[large]) == np.sign(predicted[large]))
    assert np.all(np.abs(commanded - predicted) <= 0.2 * np.linalg.norm(predicted))
    # The sim arm integrates the commands: the measured jump is the commanded one, and
    # the locked joint's measured velocity goes from its last value to zero.
    measured = np.array(jump['measured']['jump_rad_s'])
    assert np.linalg.norm(measured) == pytest.approx(np.linalg.norm(commanded), rel=0.2)
    t_before, t_after = jump['measured_window_s']
    assert t_before < figures['lock']['lock_message_time_s'] < t_after
    commands = [m for _, m in decoded(folder / 'bag', '/joint_commands')]
    sent = {by_name(m, 'velocity', JOINTS)[1] for m in commands[:index]}
    assert -measured[1] in sent and measured[1] != 0.0
    states = [m for _, m in decoded(folder / 'bag', '/joint_states')]
    stamps = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in states])
    t0 = task_time_origin_ns(folder / 'bag') * 1e-9
    held = [by_name(m, 'velocity', JOINTS)[1] for m, t in zip(states, stamps - t0)
            if t >= t_after]
    assert held and set(held) == {0.0}


@pytest.mark.graph
@pytest.mark.slow
def test_demo_folder_and_joint_states_alone(demo_runs, capsys):
    """``review runs/demo_X`` reads its bag/; without the commands, the states give the jump."""
    folder, summary = demo_runs['compensated']
    figures = review_json([str(folder)], capsys)
    in_bag = review_json([str(folder / 'bag')], capsys)
    for key in ('lock', 'jump', 'locks', 'deviation', 'commands', 'joint_states', 'limits'):
        assert figures[key] == in_bag[key], key
    assert any('read the bag folder' in n for n in figures['notes'])
    commanded = np.array(figures['jump']['commanded']['jump_rad_s'])
    alone = review_json([str(folder), '--commands', 'none'], capsys)
    assert alone['source']['commands_topic'] is None and len(alone['locks']) == 1
    assert alone['jump']['commanded'] is None
    assert alone['source']['ticks_from'] == 'planner/task_time'     # times are task times
    assert alone['lock']['lock_message_time_s'] == figures['lock']['lock_message_time_s']
    assert alone['jump']['measured_window_s'] == figures['jump']['measured_window_s']
    measured = np.array(alone['jump']['measured']['jump_rad_s'])
    np.testing.assert_array_equal(measured, figures['jump']['measured']['jump_rad_s'])
    norm = np.linalg.norm(commanded)
    assert np.linalg.norm(measured) == pytest.approx(norm, rel=0.2)
    # The states carry the velocity the arm applied, so the measured jump is the difference of
    # two commands it was sent: one before the switch (at the lock message) and one from the
    # switch on. It differs from the commanded jump by the commands' own change over the
    # ticks between (the switch delay, longer under load), so it is checked against those.
    velocity = raw_commanded_velocities(folder / 'bag')
    switch = raw_switch(velocity)
    pairs = [(i, j) for i in range(switch) for j in range(switch, len(velocity))
             if np.allclose(velocity[j] - velocity[i], measured, rtol=0, atol=1e-12)]
    assert pairs, 'the measured jump is no difference of two sent commands'
    before, after = pairs[0]
    lock_index = switch - summary['switch_delay_ticks']
    assert lock_index - 2 <= before < switch and switch <= after <= switch + 2, pairs
    assert summary['switch_tick'] == figures['lock']['switch_tick']


@pytest.mark.graph
@pytest.mark.slow
def test_lock_latency_and_angle(demo_runs, capsys):
    folder, _ = demo_runs['compensated']
    figures = review_json([str(folder / 'bag')], capsys)
    lock = figures['lock']
    (lock_ns, lock_msg), = decoded(folder / 'bag', '/fault/joint_lock')
    locked_ns, locked = decoded(folder / 'bag', '/planner/locked_joints')[-1]
    commands = decoded(folder / 'bag', '/joint_commands')
    index, _ = raw_commanded_jump(folder / 'bag')
    switch_log_ns = commands[index][0]
    assert lock['joint'] == lock_msg.data == 'joint_2'
    assert lock['lock_angle_rad'] == {'joint_2': locked.position[0]}
    assert lock['latency_lock_to_locked_joints_s'] == pytest.approx((locked_ns - lock_ns) * 1e-9)
    assert lock['latency_lock_to_switch_s'] == pytest.approx((switch_log_ns - lock_ns) * 1e-9)
    # Log times are the recorder's receive times, each topic on its own: the locked set may
    # come in before the lock message that caused it (-21 ms seen once under ros2 launch).
    assert -0.05 < lock['latency_lock_to_locked_joints_s'] < lock['latency_lock_to_switch_s']
    assert lock['latency_lock_to_switch_s'] < 0.5
    tick, task_time = raw_task_time(folder / 'bag', index)
    assert (lock['switch_tick'], lock['switch_time_s']) == (tick, pytest.approx(task_time))
    # Times of other events count from task time 0: median of stamp - task time.
    assert lock['lock_message_time_s'] == pytest.approx(
        (lock_ns - task_time_origin_ns(folder / 'bag')) * 1e-9, abs=1e-6)


@pytest.mark.graph
@pytest.mark.slow
def test_table_is_aligned_and_shows_the_figures(demo_runs, capsys):
    folder, summary = demo_runs['compensated']
    bag = str(folder / 'bag')
    figures = review_json([bag], capsys)
    code, text, err = review([bag], capsys)
    assert code == 0 and err == ''
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith('Velocity jump'))
    table = lines[start + 1:start + 3 + len(JOINTS) + 1]
    assert len({len(line) for line in table[2:]}) == 1       # right-aligned columns
    for joint, line in zip(JOINTS, table[2:]):
        cells = line.split()
        assert cells[0] == joint
        values = [float(v) for v in cells[1:]]
        expected = [figures['jump'][k][f][JOINTS.index(joint)]
                    for k in ('commanded', 'measured') for f in ('jump_rad_s', 'accel_rad_s2')]
        np.testing.assert_allclose(values[:4], expected, rtol=1e-4, atol=1e-20)
    norm_line = table[-1]
    assert norm_line.split()[:3] == ['norm', '(eq.', '14)']
    assert float(norm_line.split()[3]) == pytest.approx(summary['jump_norm_rad_s'], rel=1e-4)
    assert 'command tick ' + str(summary['switch_tick']) in text
    rates = next(line for line in lines if line.strip().startswith('/joint_commands'))
    assert rates.split()[1] == str(summary['commands'])
    assert float(rates.split()[3]) == pytest.approx(summary['mean_period_s'] * 1e3, abs=1e-3)
    assert 'none exceeded' in text and 'complete' in lines[0]
    # Deviations: the planner's topics agree with the demo's summary, FK with them (1 mm).
    assert figures['deviation']['planner_max_m'] == pytest.approx(
        summary['max_deviation_m'], abs=1e-3)
    np.testing.assert_allclose(figures['deviation']['fk_max_m'],
                               figures['deviation']['planner_max_m'], atol=1e-3)
    # Topics with or without the leading '/' are the same topics.
    assert review_json([bag, '--joint-states', 'joint_states', '--commands',
                        '/joint_commands'], capsys)['jump'] == figures['jump']


@pytest.mark.graph
@pytest.mark.slow
def test_compare_has_table_3_shape(demo_runs, capsys):
    this, baseline = (str(demo_runs[k][0] / 'bag') for k in ('compensated', 'c0'))
    both = review_json([this, '--compare', baseline], capsys)
    one, other = (review_json([b], capsys) for b in (this, baseline))
    assert both['run']['jump'] == one['jump'] and both['baseline']['jump'] == other['jump']
    rows = both['comparison']['commanded']['joints']
    assert [r['joint'] for r in rows] == list(JOINTS)
    for k, row in enumerate(rows):
        a = abs(one['jump']['commanded']['jump_rad_s'][k])
        b = abs(other['jump']['commanded']['jump_rad_s'][k])
        assert row['this_rad_s'] == a and row['baseline_rad_s'] == b
        if b > 1e-12:
            assert row['reduction'] == pytest.approx(1 - a / b)
        else:
            assert row['reduction'] is None
    reduction = both['comparison']['commanded']['norm_reduction']
    assert reduction == pytest.approx(1 - one['jump']['commanded']['norm_rad_s']
                                      / other['jump']['commanded']['norm_rad_s'])
    assert reduction >= 0.6
    code, text, _ = review([this, '--compare', baseline], capsys)
    assert code == 0
    line = next(s for s in text.splitlines() if s.strip().startswith('joint_2'))
    assert line.split()[-1] == f'{rows[1]["reduction"]:.2%}'
    objective = next(s for s in text.splitlines() if s.strip().startswith('objective'))
    assert objective.split()[-1] == f'{reduction:.2%}'
    assert 'this: /joint_commands' in text and 'baseline: /joint_commands' in text


@pytest.mark.graph
@pytest.mark.slow
def test_plots_are_written_and_non_trivial(demo_runs, tmp_path, capsys):
    this, baseline = (str(demo_runs[k][0] / 'bag') for k in ('compensated', 'c0'))
    out = tmp_path / 'plots'
    code, _, err = review([this, '--compare', baseline, '--plots', str(out)], capsys)
    assert code == 0
    names = ['review_joint_velocities.png', 'review_joint_velocities_zoom.png',
             'review_deviation.png', 'review_coefficient.png', 'review_jumps.png']
    assert sorted(p.name for p in out.iterdir()) == sorted(names)
    for name in names:
        path = out / name
        assert f'wrote {path}' in err
        assert path.stat().st_size > 30_000, name
        with Image.open(path) as image:
            width, height = image.size
            pixels = np.asarray(image.convert('L'), dtype=float)
        assert width >= 900 and height >= 400, name
        assert pixels.std() > 10 and len(np.unique(pixels)) > 50, name


@pytest.fixture
def foreign(tmp_path, scenario_43):
    """Write an mcap-ros2-support file of a simulated lock of joint_2 at step 120."""
    path = scenario_43.path()
    run = simulate(scenario_43.arm, path, scenario_43.start_configuration, 0.0, locked=(1,),
                   lock_step=120)
    file = tmp_path / 'foreign.mcap'
    write_foreign_mcap(file, run, scenario_43.arm.joint_names, lock_joint='joint_2')
    return file, run


def test_foreign_file_matches_the_simulated_run(foreign, capsys, monkeypatch):
    file, run = foreign
    figures = review_json([str(file), '--namespace', 'arm'], capsys)
    assert figures['source']['truncated'] is False
    assert figures['joints'] == list(JOINTS)       # names reversed in the messages
    assert figures['lock']['switch_tick'] == run.lock_step
    assert figures['lock']['lock_message_time_s'] == pytest.approx(
        run.times[run.lock_step] - LOCK_BEFORE_TICK_S + RECEIVE_DELAY_NS * 1e-9)
    for key in ('commanded', 'measured'):
        np.testing.assert_allclose(figures['jump'][key]['jump_rad_s'], run.jump, atol=1e-12)
    assert figures['commands']['nominal_period_s'] == pytest.approx(run.dt)
    assert figures['commands']['missed_ticks'] == 0
    assert figures['deviation']['planner_max_m'] is None
    np.testing.assert_allclose(figures['deviation']['fk_max_m'], run.max_deviation,
                               atol=2e-4)

    # Decoding from the file's own schemas gives the same figures.
    def not_installed(name):
        raise ValueError(f'type {name} is not installed')
    monkeypatch.setattr(log_reader, 'import_message_type', not_installed)
    assert review_json([str(file), '--namespace', 'arm'], capsys) == figures


def test_limits_of_another_arm_file(foreign, tmp_path, capsys):
    file, run = foreign
    arm = (CONFIG / 'ssrms_arm.yaml').read_text().replace('velocity_limit: 0.1 ',
                                                          'velocity_limit: 0.03 ')
    (tmp_path / 'slow_arm.yaml').write_text(arm)
    figures = review_json([str(file), '--namespace', 'arm', '--arm',
                           str(tmp_path / 'slow_arm.yaml')], capsys)
    speed = np.abs(run.qd).max(axis=0)
    np.testing.assert_allclose(figures['limits']['max_commanded_speed_rad_s'], speed,
                               atol=1e-12)
    exceeded = {line.split(':')[0] for line in figures['limits']['exceeded']
                if 'commanded speed' in line}
    assert exceeded == {JOINTS[k] for k in np.flatnonzero(speed > 0.03)} != set()
    assert review_json([str(file), '--namespace', 'arm'], capsys)['limits']['exceeded'] == []


def test_foreign_file_outside_the_namespace_has_no_lock(foreign, capsys):
    file, run = foreign
    figures = review_json([str(file), '--namespace', '/', '--joint-states',
                           '/arm/joint_states', '--commands', 'arm/joint_commands'], capsys)
    assert figures['lock'] is None and figures['jump'] is None
    assert figures['commands']['count'] == len(run.times)
    assert figures['joint_states']['nominal_period_s'] == pytest.approx(0.01)
    code, text, _ = review([str(file), '--namespace', '/', '--joint-states',
                            '/arm/joint_states'], capsys)
    assert code == 0 and 'Lock: none' in text and 'commands none' in text


def test_foreign_file_without_options(foreign, capsys):
    """The only JointState topic of measurements is read, and its namespace is the log's."""
    file, _ = foreign
    figures = review_json([str(file)], capsys)
    explicit = review_json([str(file), '--namespace', 'arm'], capsys)
    assert figures['source']['joint_states_topic'] == '/arm/joint_states'
    assert figures['source']['namespace'] == '/arm'
    for key in ('lock', 'jump', 'deviation', 'commands', 'limits'):
        assert figures[key] == explicit[key], key
    code, text, _ = review([str(file)], capsys)
    assert code == 0
    assert ('no /joint_states in the log: joint states read from /arm/joint_states' in text)


def test_bag_without_metadata_yaml(tmp_path, capsys):
    bag = tmp_path / 'plain'
    written = write_plain_bag(bag, ticks=60, period_s=0.05, dropped_tick=30,
                              offset_m=np.array([0.002, -0.003, 0.0005]))
    assert not (bag / 'metadata.yaml').exists()
    figures = review_json([str(bag)], capsys)
    periods = np.diff(written['command_stamps_ns']) * 1e-9
    rate = figures['commands']
    assert rate['count'] == 59 and rate['missed_ticks'] == 1
    assert rate['mean_period_s'] == pytest.approx(periods.mean(), rel=1e-9)
    assert rate['max_period_s'] == pytest.approx(0.1, rel=1e-6)
    assert figures['lock'] is None and figures['limits'] is None
    assert figures['joints'] == ['b', 'a']
    np.testing.assert_allclose(figures['deviation']['planner_max_m'],
                               np.abs(written['offsets_m']).max(axis=0), rtol=1e-9)
    assert figures['deviation']['fk_max_m'] is None
    code, text, _ = review([str(bag)], capsys)
    assert code == 0 and 'Lock: none' in text and 'not checked' in text


@pytest.mark.graph
@pytest.mark.slow
def test_truncated_recording_is_read_up_to_the_cut(demo_runs, tmp_path, capsys):
    folder, summary = demo_runs['compensated']
    data = next((folder / 'bag').glob('*.mcap')).read_bytes()
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(data[:int(len(data) * 0.8)])
    figures = review_json([str(cut)], capsys)
    assert figures['source']['truncated'] is True
    assert 0 < figures['commands']['count'] < summary['commands']
    np.testing.assert_allclose(figures['jump']['commanded']['jump_rad_s'],
                               summary['jump_rad_s'], atol=1e-15)
    code, text, _ = review([str(cut)], capsys)
    assert code == 0 and 'TRUNCATED' in text.splitlines()[0]
    assert 'cut.mcap: cut at byte' in text


def _bad_inputs(tmp_path, foreign_file, demo_bag):
    text = tmp_path / 'notes.mcap'
    text.write_text('these are not the bytes of an MCAP file\n')
    strings = tmp_path / 'strings'
    write_string_bag(strings)
    header_only = tmp_path / 'header_only.mcap'
    header_only.write_bytes(next(demo_bag.glob('*.mcap')).read_bytes()[:300])
    empty = tmp_path / 'empty'
    empty.mkdir()
    return {
        'not an MCAP file': ([str(text)], 'is not an MCAP file'),
        'truncated, nothing readable': ([str(header_only)], 'truncated'),
        'no JointState topic': ([str(strings)], 'no sensor_msgs/msg/JointState topic'),
        'unknown topic': ([str(foreign_file), '--joint-states', 'nope'],
                          'topic /nope is not in the log'),
        'unknown commands topic': ([str(demo_bag), '--commands', '/arm/cmd'],
                                   'topic /arm/cmd is not in the log'),
        'wrong type': ([str(demo_bag), '--joint-states', 'fault/joint_lock'],
                       'is std_msgs/msg/String, not sensor_msgs/msg/JointState'),
        'default topic absent, several others': ([str(demo_bag), '--namespace', 'arm'],
                                                 '/joint_commands, /joint_states'),
        'no such path': ([str(tmp_path / 'missing')], 'no such file or folder'),
        'folder without mcap': ([str(empty)], 'no .mcap file'),
    }


CASES = ['not an MCAP file', 'truncated, nothing readable', 'no JointState topic',
         'unknown topic', 'unknown commands topic', 'wrong type',
         'default topic absent, several others', 'no such path', 'folder without mcap']


@pytest.mark.parametrize('case', CASES)
@pytest.mark.graph
@pytest.mark.slow
def test_bad_input_exits_2_with_one_line(case, tmp_path, foreign, demo_runs, capsys):
    argv, message = _bad_inputs(tmp_path, foreign[0], demo_runs['compensated'][0] / 'bag')[case]
    code, out, err = review(argv, capsys)
    assert code == 2 and out == ''
    assert err.startswith('ftplanner review: error: ') and len(err.splitlines()) == 1
    assert message in err


def test_exit_code_of_the_command(tmp_path):
    text = tmp_path / 'notes.mcap'
    text.write_text('not mcap\n')
    done = subprocess.run([sys.executable, '-m', 'fault_tolerant_planner', 'review',
                           str(text)], capture_output=True, text=True,
                          env=ros_child_env(unique_domain_id()), timeout=60)
    assert done.returncode == 2 and done.stdout == ''
    assert len(done.stderr.strip().splitlines()) == 1 and 'not an MCAP file' in done.stderr


def test_a_negative_latency_is_explained():
    from fault_tolerant_planner.tools.review_report import _lock_lines
    lock = {'lock_angle_rad': {'joint_2': 0.5}, 'locked_joints_time_s': 6.01,
            'lock_message_joint': 'joint_2', 'lock_message_time_s': 6.03, 'switch_tick': 121,
            'switch_time_s': 6.05, 'latency_lock_to_locked_joints_s': -0.021,
            'latency_lock_to_switch_s': 0.02}
    assert 'negative: the recorder received the lock message after' in _lock_lines(lock)
    lock['latency_lock_to_locked_joints_s'] = 0.004
    assert 'negative' not in _lock_lines(lock)
