"""The tasks of a log from the planner's status messages (no ROS graph)."""

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from fault_tolerant_planner.tools.log_reader import LoggedMessage
from fault_tolerant_planner.tools.review_tasks import find_tasks
import pytest

T0 = 1_000_000_000_000


def _seconds(ns: int) -> float:
    return (ns - T0) * 1e-9


def _status(t_s: float, **values) -> LoggedMessage:
    msg = DiagnosticStatus(name='planner', values=[
        KeyValue(key=k, value=str(v)) for k, v in values.items()])
    return LoggedMessage('/planner/status', T0 + round(t_s * 1e9), msg)


def test_a_task_then_a_goal_a_preempting_goal_and_a_rejection():
    status = [
        _status(0.0, state='idle', task='paper', reason='waiting'),
        _status(1.0, state='moving', task='paper', reason='started'),
        _status(13.0, state='done', task='paper', reason='ended at t = 12.000 s'),
        _status(14.0, state='planning', task='paper', goal='point (9, 1, 3)'),
        # The task takes the goal's name once it moves.
        _status(14.1, state='moving', task='point (9, 1, 3)', goal='point (9, 1, 3)',
                method='direct',
                expected_reduction=0.9, planning_time_s=0.055, goal_latency_s=0.08),
        _status(16.0, state='stopping', task='point (9, 1, 3)', goal='point (9, 0, 3)'),
        _status(16.5, state='moving', task='paper', goal='point (9, 0, 3)', method='none',
                planning_time_s=0.06),
        _status(30.0, state='done', task='paper', goal='point (9, 0, 3)', reason='reached'),
        _status(31.0, state='rejected', task='paper', goal='point (30, 0, 0)',
                reason='beyond the reach'),
    ]
    tasks = find_tasks(status, _seconds)
    assert [(t['goal'], t['outcome']) for t in tasks] == [
        (None, 'done'), ('point (9, 1, 3)', 'preempted'), ('point (9, 0, 3)', 'done'),
        ('point (30, 0, 0)', 'rejected')]
    first, goal, preempting, rejected = tasks
    assert (first['started_s'], first['ended_s']) == pytest.approx((1.0, 13.0))
    assert first['reason'] == 'ended at t = 12.000 s' and first['method'] is None
    assert goal['task'] == 'point (9, 1, 3)' and goal['started_s'] == pytest.approx(14.0)
    assert goal['method'] == 'direct' and goal['expected_reduction'] == pytest.approx(0.9)
    assert goal['planning_time_s'] == pytest.approx(0.055)
    assert goal['latency_s'] == pytest.approx(0.08)
    assert goal['ended_s'] == pytest.approx(16.5)
    assert preempting['method'] == 'none' and preempting['expected_reduction'] is None
    assert rejected['reason'] == 'beyond the reach' and rejected['method'] is None


def test_no_status_no_tasks():
    assert find_tasks([], _seconds) == []
    assert find_tasks([_status(0.0, state='idle', task='paper')], _seconds) == []
