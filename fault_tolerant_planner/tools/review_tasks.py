"""
The tasks of a log, from the planner's ``planner/status`` (a DiagnosticStatus per change).

A task begins where the status turns to ``planning`` or ``moving`` with a task (the scenario's
task or a goal) not seen before, and ends at the next ``done``, ``stopped`` or ``rejected``,
or where the next task begins (a goal that preempted it). Each row gives what the status
says: the task, the goal, the c(t) method, the expected reduction, the planning time and the
latency from the goal to the first moving command, the outcome and its reason. Times are s
on the report's clock (the status messages' log times, as the lock events'), by ``seconds``.
"""

from collections.abc import Callable

from fault_tolerant_planner.tools.log_reader import LoggedMessage

STARTS = ('planning', 'moving')
ENDS = ('done', 'stopped', 'rejected')


def _number(values: dict, key: str) -> float | None:
    try:
        return float(values[key])
    except (KeyError, ValueError):
        return None


def find_tasks(status: list[LoggedMessage], seconds: Callable[[int], float]) -> list[dict]:
    """
    Return one row per task in the status messages (log-time order).

    :param seconds: a log time (int ns) in s on the report's clock.
    """
    rows: list[dict] = []
    current = None
    for logged in status:
        values = {kv.key: kv.value for kv in logged.message.values}
        state = values.get('state', '')
        # A goal is its own task from planning on (the task name follows it when it moves).
        key = values.get('goal') or values.get('task', '')
        time_s = seconds(logged.log_time_ns)
        if state in STARTS and (current is None or current['key'] != key):
            if current is not None and current['outcome'] is None:
                current['outcome'], current['ended_s'] = 'preempted', time_s
            current = {'key': key, 'task': values.get('task', ''), 'goal': values.get('goal'),
                       'started_s': time_s,
                       'ended_s': None, 'outcome': None, 'reason': '', 'method': None,
                       'expected_reduction': None, 'planning_time_s': None,
                       'latency_s': None}
            rows.append(current)
        if state == 'rejected' and (current is None or current['outcome'] is not None):
            current = {'key': key, 'task': values.get('task', ''), 'goal': values.get('goal'),
                       'started_s': time_s, 'ended_s': None, 'outcome': None, 'reason': '',
                       'method': None, 'expected_reduction': None, 'planning_time_s': None,
                       'latency_s': None}
            rows.append(current)
        if current is None or current['key'] != key:
            continue     # e.g. 'stopping' for the goal that comes next
        current['task'] = values.get('task', current['task'])
        current['method'] = values.get('method', current['method'])
        for field, name in (('expected_reduction', 'expected_reduction'),
                            ('planning_time_s', 'planning_time_s'),
                            ('latency_s', 'goal_latency_s')):
            value = _number(values, name)
            if value is not None:
                current[field] = value
        if state in ENDS and current['outcome'] is None:
            current['outcome'], current['ended_s'] = state, time_s
            current['reason'] = values.get('reason', '')
    for row in rows:
        del row['key']
    return rows
