"""The task file and ``--tasks`` demo: goals and locks sent to the nodes as processes."""

import json
import subprocess
import sys

from conftest import CONFIG, ros_child_env, unique_domain_id
from fault_tolerant_planner.core.errors import ConfigError
from fault_tolerant_planner.tools.task_file import load_task_file
import numpy as np
import pytest
import yaml


def test_shipped_two_lock_sequence_has_three_goals_and_two_locks():
    tasks = load_task_file(CONFIG / 'tasks_two_locks.yaml')
    goals = tasks.goals
    locks = [e for e in tasks.events if e.kind == 'lock']
    assert len(goals) == 3 and [e.value for e in locks] == ['joint_2', 'joint_6']
    # joint_2 locks during the second goal, joint_6 during the third (goals last < 8 s).
    assert goals[1].at < locks[0].at < goals[2].at < locks[1].at
    assert [e.at for e in tasks.events] == sorted(e.at for e in tasks.events)
    np.testing.assert_allclose(goals[0].value, [9.0, 1.0, 3.0])


@pytest.mark.parametrize('entry, field', [
    ({'at': 1.0}, 'tasks[0]'),
    ({'at': -1.0, 'goal': [1, 2, 3]}, 'tasks[0].at'),
    ({'at': 1.0, 'goal': [1, 2]}, 'tasks[0].goal'),
    ({'at': 1.0, 'path': [[1, 2, 3], [1, 2]]}, 'tasks[0].path'),
    ({'at': 1.0, 'goal': [1, 2, 3], 'lock': 'joint_2'}, 'tasks[0]'),
    ({'at': 1.0, 'lock': ''}, 'tasks[0].lock'),
])
def test_a_bad_entry_is_refused_naming_its_field(tmp_path, entry, field):
    path = tmp_path / 'tasks.yaml'
    path.write_text(yaml.safe_dump({'tasks': [entry]}))
    with pytest.raises(ConfigError) as error:
        load_task_file(path)
    assert error.value.field == field


@pytest.mark.slow
@pytest.mark.graph
def test_task_demo_plans_a_goal_and_measures_its_lock_as_simulated(tmp_path):
    tasks = tmp_path / 'tasks.yaml'
    tasks.write_text(yaml.safe_dump({
        'scenario': 'scenario_4_3.yaml',
        'planner': {'lock_candidates': ['joint_2'], 'max_tip_speed': 0.3,
                    'max_tip_accel': 0.15},
        # The scenario's task takes 12 s of task time, which pauses while joint states are
        # late: the goal comes 2 s after, so that it does not preempt that task under load
        # (it did once at 12.5 s), and the lock 3 s into the goal's motion.
        'tasks': [{'at': 14.0, 'goal': [9.0, 1.0, 3.0]}, {'at': 17.0, 'lock': 'joint_2'}]}))
    out = tmp_path / 'run'
    done = subprocess.run(
        [sys.executable, '-m', 'fault_tolerant_planner', 'demo', '--tasks', str(tasks),
         '--out', str(out), '--json'], capture_output=True, text=True, timeout=240,
        env=ros_child_env(unique_domain_id()))
    assert done.returncode == 0, done.stderr[-2000:]
    result = json.loads(done.stdout)
    assert result == json.loads((out / 'summary.json').read_text())
    assert set(result['exit_codes'].values()) == {0}
    goal, = result['goals']
    assert goal['states'][-2:] == ['moving', 'done'] and goal['method'] == 'direct'
    assert goal['expected_reduction'] > 0.1 and 0 < goal['latency_s'] < 1.0
    assert goal['covered_locks'] == '[joint_2]'
    lock, = result['locks']
    assert lock['joint'] == 'joint_2' and lock['task'] == goal['goal']
    # The measured jump as the core's simulation of the same task predicts it, and much
    # smaller than with c = 0 (the planned c(t) was verified to reduce it). The model's error
    # is a share of the uncompensated jump, not of the small compensated one: the arm freezes
    # within a tick and the planner acts on states up to an arm period late, each worth some
    # of the locked joint's motion (measured: 0.11 of the c = 0 jump with a 4-tick switch
    # delay under load, where the compensated jump was 0.0034 rad/s against 0.0018 simulated).
    c0_jump = lock['c0_jump_norm_rad_s']
    assert lock['simulated_jump_norm_rad_s'] < c0_jump
    assert abs(lock['jump_norm_rad_s'] - lock['simulated_jump_norm_rad_s']) <= 0.15 * c0_jump
    assert lock['jump_norm_rad_s'] < 0.5 * c0_jump
    assert (out / 'bag').is_dir()
    # ftplanner review reads the same run back: the scenario's task, then the goal with its
    # plan as the planner reported it, one row each.
    review = subprocess.run(
        [sys.executable, '-m', 'fault_tolerant_planner', 'review', str(out), '--json'],
        capture_output=True, text=True, timeout=120, env=ros_child_env(unique_domain_id()))
    assert review.returncode == 0, review.stderr[-2000:]
    tasks = json.loads(review.stdout)['tasks']
    assert [t['outcome'] for t in tasks] == ['done', 'done']
    assert tasks[0]['goal'] is None and tasks[1]['goal'] == goal['goal']
    assert tasks[1]['method'] == 'direct'
    assert tasks[1]['expected_reduction'] == pytest.approx(goal['expected_reduction'])
    assert tasks[0]['ended_s'] <= tasks[1]['started_s']
