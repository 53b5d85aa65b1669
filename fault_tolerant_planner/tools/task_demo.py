"""
``ftplanner demo --tasks FILE``: goals and locks sent to the running nodes, all recorded.

The nodes run as processes as in :mod:`demo` (recorder, planner, fault monitor, simulated
arm); the scenario's task is started with ``planner/start``, then each entry of the task file
(:mod:`task_file`) is published at its time: a goal on ``planner/goal``, waypoints on
``planner/path``, a lock on ``fault/joint_lock``. The summary is read from the recording: per
goal the state it reached, the planning time, the latency from the goal's arrival to the
first command of its task, the c(t) method and its expected reduction; per lock the measured
jump (``planner/velocity_jump``) and the task it hit.
"""

import argparse
import contextlib
import json
from pathlib import Path
import sys
import time

from fault_tolerant_planner import topics
from fault_tolerant_planner.core.errors import PlannerError
from fault_tolerant_planner.core.task_sequence import GoalRequest
from fault_tolerant_planner.tools.demo import (
    _precompute, _recorder_ready, _start_task, _stop_all, _wait, finish_run,
    published_counts, scenario_arm_file, start_node)
from fault_tolerant_planner.tools.task_file import load_task_file, TaskFile
import numpy as np

END_STATES = ('done', 'rejected', 'stopped')
"""States in which the planner is finished with a goal."""


def run_task_demo(task_file: TaskFile, out: Path) -> dict:
    """Run the nodes through ``task_file``; return the summary (see :func:`format_tasks`)."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticStatus
    from geometry_msgs.msg import PointStamped, PoseStamped
    from nav_msgs.msg import Path as PathMsg
    from rclpy.node import Node
    from std_msgs.msg import String
    from std_srvs.srv import Trigger

    from fault_tolerant_planner.core.online_planner import DEFAULT_GAIN
    from fault_tolerant_planner.core.scenario import load_scenario
    from fault_tolerant_planner.nodes.qos import PROFILES
    from fault_tolerant_planner.paths import config_file

    scenario = load_scenario(config_file(task_file.scenario))
    for event in task_file.events:
        if event.kind == 'lock':
            scenario.arm.joint_index(event.value)
    out.mkdir(parents=True, exist_ok=True)
    (out / 'logs').mkdir(exist_ok=True)
    ck = out / 'coefficient.yaml'
    with contextlib.redirect_stdout(sys.stderr):      # stdout: the summary alone
        _precompute(task_file.scenario, scenario.lock_joint, ck)
    planner_params = {'scenario': str(config_file(task_file.scenario)),
                      'coefficient_file': str(ck), 'feedback_gain': DEFAULT_GAIN,
                      'wait_for_subscribers': 3, 'wait_for_recorder': True}
    for key, value in task_file.planner.items():
        planner_params[key] = ('[' + ', '.join(f"'{v}'" for v in value) + ']'
                               if isinstance(value, list) else value)
    bag = out / 'bag'
    processes: dict = {}
    states: list[str] = []
    sent: list[dict] = []
    rclpy.init()
    node = Node('demo_tasks')
    node.create_subscription(
        DiagnosticStatus, topics.STATUS.name,
        lambda m: states.append({v.key: v.value for v in m.values}.get('state', '')),
        PROFILES[topics.STATUS])
    start = node.create_client(Trigger, topics.START_SERVICE)
    goal_pub = node.create_publisher(PointStamped, topics.GOAL.name, PROFILES[topics.GOAL])
    path_pub = node.create_publisher(PathMsg, topics.GOAL_PATH.name,
                                     PROFILES[topics.GOAL_PATH])
    lock_pub = node.create_publisher(String, topics.JOINT_LOCK.name,
                                     PROFILES[topics.JOINT_LOCK])
    timeout = task_file.timeout_s
    try:
        processes['recorder_node'] = start_node('recorder_node', {'output': str(bag)},
                                                out / 'logs')
        processes['planner_node'] = start_node('planner_node', planner_params, out / 'logs')
        processes['fault_monitor_node'] = start_node(
            'fault_monitor_node', {'arm': str(scenario_arm_file(task_file.scenario))},
            out / 'logs')
        _wait(node, lambda: _recorder_ready(node, [t.name for t in topics.PLANNER_TOPICS] + [
            topics.JOINT_LOCK.name, topics.GOAL.name, topics.GOAL_PATH.name]), timeout,
            processes, 'the recorder to subscribe to the graph')
        processes['sim_arm_node'] = start_node(
            'sim_arm_node', {'scenario': str(config_file(task_file.scenario)),
                             'wait_for_subscribers': 3}, out / 'logs')
        _wait(node, lambda: (start.service_is_ready() and goal_pub.get_subscription_count()
                             >= 2 and path_pub.get_subscription_count() >= 2
                             and lock_pub.get_subscription_count() >= 3), timeout,
              processes, 'the planner, the recorder, the arm and the monitor')
        _start_task(node, start, timeout, processes)
        started = time.monotonic()
        for event in task_file.events:
            _wait(node, lambda at=event.at: time.monotonic() - started >= at, timeout,
                  processes, f'{event.label()} at {event.at} s')
            seen = len(states)
            if event.kind == 'lock':
                lock_pub.publish(String(data=event.value))
            elif event.kind == 'goal':
                goal_pub.publish(_point(PointStamped(), event.value))
            else:
                msg = PathMsg()
                msg.header.frame_id = 'base'
                msg.poses = [_pose(PoseStamped(), p) for p in event.value]
                path_pub.publish(msg)
            sent.append({'at_s': time.monotonic() - started, 'event': event.label(),
                         'status_index': seen})
        last = max(e['status_index'] for e, t in zip(sent, task_file.events)
                   if t.kind != 'lock')
        _wait(node, lambda: any(s in END_STATES for s in states[last + 1:]), timeout,
              processes, 'the end of the last goal')
    finally:
        codes = _stop_all(node, processes)
        node.destroy_node()
        rclpy.try_shutdown()
    result = summarise_tasks(bag, task_file)
    result.update({'bag': str(bag), 'exit_codes': codes, 'sent': sent,
                   'published_counts': published_counts(out / 'logs')})
    return result


def _point(msg, point):
    msg.header.frame_id = 'base'
    msg.point.x, msg.point.y, msg.point.z = (float(v) for v in point)
    return msg


def _pose(msg, point):
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in point)
    return msg


def summarise_tasks(bag: Path, task_file: TaskFile) -> dict:
    """
    Return per goal and per lock what the recording shows.

    Goals: the statuses of each goal (by its label) in order; the first ``moving`` one
    carries the plan. Locks: each ``planner/velocity_jump`` message, with the task it hit and
    the lock reported last before it; for a goal's task also the jumps of the same task in the
    core's simulation with its c(t) and with c = 0 (:mod:`task_jumps`).
    """
    from fault_tolerant_planner.core.online_planner import DEFAULT_GAIN
    from fault_tolerant_planner.core.scenario import load_scenario
    from fault_tolerant_planner.paths import config_file
    from fault_tolerant_planner.tools.log_reader import read_messages, stamp_ns
    from fault_tolerant_planner.tools.task_jumps import names_of, simulated_jumps
    scenario = load_scenario(config_file(task_file.scenario))
    recorded = (topics.STATUS, topics.VELOCITY_JUMP, topics.JOINT_LOCK, topics.TASK_TIME,
                topics.JOINT_STATES)
    names = {t: '/' + t.name for t in recorded}
    messages = read_messages(bag, topics=list(names.values()))
    statuses = [(m.log_time_ns, {v.key: v.value for v in m.message.values})
                for m in messages if m.topic == names[topics.STATUS]]
    goals, first_moving = [], {}
    for event in task_file.goals:
        label = GoalRequest(np.atleast_2d(event.value),
                            'point' if event.kind == 'goal' else 'path').label()
        mine = [(t, v) for t, v in statuses if v.get('goal') == label]
        entry = {'goal': label, 'sent_at_s': event.at,
                 'states': list(dict.fromkeys(v['state'] for _, v in mine))}
        moving = [(t, v) for t, v in mine if v['state'] == 'moving' and 'method' in v]
        if moving:
            first_moving[label] = (moving[0][0], moving[0][1], event)
            plan = moving[0][1]
            entry.update({'method': plan['method'],
                          'expected_reduction': float(plan['expected_reduction']),
                          'planning_time_s': float(plan['planning_time_s']),
                          'latency_s': float(plan.get('goal_latency_s', 'nan')),
                          'covered_locks': plan.get('covered_locks', ''),
                          'planned_locked': plan.get('planned_locked', ''),
                          'duration_s': float(plan.get('goal_duration_s', 'nan')),
                          'plan_reason': plan.get('plan_reason', '')})
        rejected = [v for _, v in mine if v['state'] == 'rejected']
        if rejected:
            entry['reason'] = rejected[0]['reason']
        goals.append(entry)
    reports = [m for m in messages if m.topic == names[topics.JOINT_LOCK]]
    locks = []
    for m in messages:
        if m.topic != names[topics.VELOCITY_JUMP]:
            continue
        before = [v for t, v in statuses if t <= m.log_time_ns]
        reported = [r for r in reports if r.log_time_ns <= m.log_time_ns]
        jump = np.array(m.message.velocity)
        lock = {'task': before[-1].get('task', '') if before else '',
                'joint': reported[-1].message.data if reported else '',
                'locked_before': before[-1].get('locked_joints', '') if before else '',
                'jump_norm_rad_s': float(np.linalg.norm(jump)), 'jump_rad_s': jump.tolist()}
        if lock['task'] in first_moving and reported:
            moving_ns, plan, event = first_moving[lock['task']]
            lock.update(simulated_jumps(
                messages, scenario.arm, points=np.atleast_2d(event.value),
                moving_ns=moving_ns, locked=names_of(plan.get('planned_locked', '')),
                joint=lock['joint'], lock_ns=reported[-1].log_time_ns,
                jump_stamp_ns=stamp_ns(m.message), planner=task_file.planner,
                default_candidate=scenario.lock_joint,
                threshold=scenario.position_threshold, dt=scenario.control_interval,
                gain=float(task_file.planner.get('feedback_gain', DEFAULT_GAIN))))
        locks.append(lock)
    return {'goals': goals, 'locks': locks}


def format_tasks(result: dict) -> str:
    """Return the summary of :func:`run_task_demo` in lines."""
    lines = [f'bag: {result["bag"]}']
    for i, goal in enumerate(result['goals'], 1):
        if 'method' in goal:
            lines.append(
                f'goal {i} {goal["goal"]}: {" -> ".join(goal["states"])}; planned in '
                f'{goal["planning_time_s"] * 1e3:.0f} ms, first command '
                f'{goal["latency_s"] * 1e3:.0f} ms after the goal; c(t) {goal["method"]}, '
                f'expected reduction {goal["expected_reduction"]:.1%} for a lock of '
                f'{goal["covered_locks"]}'
                + (f' ({goal["plan_reason"]})' if goal['plan_reason'] else ''))
        else:
            lines.append(f'goal {i} {goal["goal"]}: {" -> ".join(goal["states"]) or "no status"}'
                         + (f'; {goal["reason"]}' if 'reason' in goal else ''))
    for lock in result['locks']:
        line = (f'lock of {lock["joint"]} during {lock["task"]} (locked before: '
                f'{lock["locked_before"]}): measured jump {lock["jump_norm_rad_s"]:.4e} rad/s')
        if 'c0_jump_norm_rad_s' in lock:
            line += (f'; simulated {lock["simulated_jump_norm_rad_s"]:.4e} rad/s with its '
                     f'c(t) ({lock["method"]}), {lock["c0_jump_norm_rad_s"]:.4e} rad/s with '
                     f'c = 0 (lock tick {lock["lock_tick"]}, switch tick '
                     f'{lock["switch_tick"]})')
        lines.append(line)
    return '\n'.join(lines)


def main(argv: list[str] | None = None) -> int:
    """
    Run ``--tasks FILE`` and return the exit code.

    0 done; 2 with one line for a bad file or a run that could not go on; 6 (summary
    written) when a node exited with an error.
    """
    parser = argparse.ArgumentParser(prog='ftplanner demo', description=__doc__.split('\n')[1])
    parser.add_argument('--tasks', required=True, metavar='FILE', help='task file (YAML)')
    parser.add_argument('--out', help='output folder (default runs/tasks_<UTC time>)')
    parser.add_argument('--json', action='store_true', help='print the summary as JSON')
    args = parser.parse_args(argv)
    from datetime import datetime, timezone
    out = Path(args.out) if args.out else Path('runs') / (
        'tasks_' + datetime.now(timezone.utc).strftime('%Y%m%dT%H%M%SZ'))
    try:
        task_file = load_task_file(args.tasks)
        result = run_task_demo(task_file, out)
    except (PlannerError, RuntimeError, TimeoutError) as exc:
        print(f'ftplanner demo: {exc}', file=sys.stderr)
        return 2
    return finish_run(result, out, json.dumps(result, indent=2) if args.json
                      else format_tasks(result))


if __name__ == '__main__':
    raise SystemExit(main())
