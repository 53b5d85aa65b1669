"""
A real ROS session: launch under a namespace, start, inject a lock, stall, Ctrl-C.

Each test emulates what the ROS 2 command-line client does (see :mod:`session_support`) and
asserts counts and states: exit codes, every command in the bag, no joint locked by a stall.
"""

import json
import signal
import time

from conftest import unique_domain_id
from diagnostic_msgs.msg import DiagnosticStatus
from fault_tolerant_planner import topics
from fault_tolerant_planner.nodes.qos import PROFILES
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from ros_fixtures import wait_until
from sensor_msgs.msg import JointState, TimeReference
from session_support import (
    bag_counts, EXECUTABLES, PARAMS_FILE, Session, stop_at_random_moments, topic_pub_once)
from std_srvs.srv import Trigger
import yaml

pytestmark = [pytest.mark.graph, pytest.mark.slow]


class Watcher:
    """A node of the test on the session's domain: status, task time, locked set, start."""

    def __init__(self, domain_id: int, namespace: str = '') -> None:
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node('watcher', namespace=namespace or None,
                                      context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.status, self.ticks, self.locked = [], [], []
        sub = self.node.create_subscription
        sub(DiagnosticStatus, topics.STATUS.name, self.status.append, PROFILES[topics.STATUS])
        sub(TimeReference, topics.TASK_TIME.name, self.ticks.append,
            PROFILES[topics.TASK_TIME])
        sub(JointState, topics.LOCKED_JOINTS.name, self.locked.append,
            PROFILES[topics.LOCKED_JOINTS])
        self.start_client = self.node.create_client(Trigger, topics.START_SERVICE)

    def state(self) -> str | None:
        """Return the planner's latest task state."""
        if not self.status:
            return None
        return {v.key: v.value for v in self.status[-1].values}['state']

    def task_time(self) -> float:
        """Return the latest task time of a tick, s (-1 before the task)."""
        moving = self.ticks
        return (moving[-1].time_ref.sec + moving[-1].time_ref.nanosec * 1e-9) if moving else -1

    def spin_until(self, predicate, timeout_s: float, what: str, session=None) -> None:
        def all_alive():
            assert session.alive() == set(session.processes), (
                f'{set(session.processes) - session.alive()} exited waiting for {what}')
        wait_until(predicate, timeout_s=timeout_s, what=what, executor=self.executor,
                   check=all_alive if session is not None else None)

    def start_task(self, session):
        """Call planner/start; while it waits for its subscribers to match, call again."""
        self.spin_until(self.start_client.service_is_ready, 60, 'planner/start', session)
        for _ in range(100):
            future = self.start_client.call_async(Trigger.Request())
            self.spin_until(future.done, 10, 'the start response', session)
            if not future.result().message.startswith('waiting for'):
                return future.result()
            time.sleep(0.2)
        return future.result()

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


@pytest.fixture
def watcher_factory():
    made = []

    def make(domain_id, namespace=''):
        made.append(Watcher(domain_id, namespace))
        return made[-1]
    yield make
    for watcher in made:
        watcher.close()


def test_a_launch_under_a_namespace_records_the_task_and_a_lock_published_once(
        tmp_path, watcher_factory):
    domain = unique_domain_id()
    session = Session(tmp_path, domain, namespace='/arm1')
    watcher = watcher_factory(domain, '/arm1')
    session.start()
    try:
        watcher.spin_until(lambda: watcher.state() == 'idle', 60, 'the idle planner', session)
        deadline = time.monotonic() + 1.0                # the task waits for the trigger
        watcher.spin_until(lambda: time.monotonic() > deadline, 5, 'a second', session)
        assert watcher.ticks == [] and watcher.state() == 'idle'
        response = watcher.start_task(session)
        assert response.success, response.message
        again = watcher.start_task(session)
        assert not again.success and 'already running' in again.message
        watcher.spin_until(lambda: watcher.task_time() >= 3.0, 60, 'task time 3 s', session)
        assert topic_pub_once('/arm1/fault/joint_lock', 'std_msgs/msg/String',
                              {'data': 'joint_2'}, session.env, wait_matching=3) == 0
        watcher.spin_until(lambda: watcher.state() == 'done', 60, 'the end of the task',
                           session)
    finally:
        codes = session.stop()
    logs = {n: session.log(n)[-1500:] for n in EXECUTABLES}
    assert codes == {name: 0 for name in EXECUTABLES}, logs
    planner_log = session.log('planner_node')
    assert 'c_k(t) from ck_scenario_4_3_joint_2.yaml' in planner_log        # nodes.yaml applied
    assert 'compensation is off' not in planner_log
    assert [list(m.name) for m in watcher.locked][-1] == ['joint_2']
    [bag] = session.bags()
    recorded = bag_counts(bag)
    published = {}
    for name in EXECUTABLES:
        for topic, count in json.loads(session.counts_file(name).read_text()).items():
            published[topic] = published.get(topic, 0) + count
    for topic in ('/arm1/joint_commands', '/arm1/planner/task_time', '/arm1/joint_states',
                  '/arm1/planner/locked_joints', '/arm1/planner/velocity_jump'):
        assert recorded[topic] == published[topic], topic       # from the first message on
    assert recorded['/arm1/fault/joint_lock'] == 1                # the --once publisher's
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())
    assert meta['rosbag2_bagfile_information']['message_count'] == sum(recorded.values())


def test_without_a_c_of_t_file_the_planner_says_compensation_is_off(
        tmp_path, watcher_factory):
    params = yaml.safe_load(PARAMS_FILE.read_text())
    params['/**/planner']['ros__parameters']['coefficient_file'] = ''
    params_file = tmp_path / 'nodes.yaml'
    params_file.write_text(yaml.safe_dump(params))
    domain = unique_domain_id()
    session = Session(tmp_path, domain, params_file=params_file)
    watcher = watcher_factory(domain)
    session.start(['planner_node'])
    try:
        watcher.spin_until(lambda: watcher.status, 60, 'the planner status', session)
    finally:
        codes = session.stop()
    values = {v.key: v.value for v in watcher.status[-1].values}
    assert codes == {'planner_node': 0}
    assert watcher.status[-1].level == DiagnosticStatus.WARN
    assert 'compensation is off' in values['compensation']
    assert '[WARN]' in session.log('planner_node') and 'compensation is off' in session.log(
        'planner_node')


@pytest.mark.parametrize('stall_s', [0.4, 1.0])
def test_a_stalled_planner_locks_no_joint_and_the_task_resumes(tmp_path, watcher_factory,
                                                               stall_s):
    domain = unique_domain_id()
    session = Session(tmp_path, domain, extra={'planner_node': ['-p', 'autostart:=true']})
    watcher = watcher_factory(domain)
    session.start()
    try:
        watcher.spin_until(lambda: watcher.task_time() >= 2.0, 60, 'task time 2 s', session)
        session.signal('planner_node', signal.SIGSTOP)
        time.sleep(stall_s)
        session.signal('planner_node', signal.SIGCONT)
        watcher.spin_until(lambda: watcher.state() == 'done', 60, 'the end of the task',
                           session)
    finally:
        codes = session.stop()
    assert codes == {name: 0 for name in EXECUTABLES}
    assert [list(m.name) for m in watcher.locked] == [[]]          # nothing ever locked
    assert 'locked at' not in session.log('fault_monitor_node')


def test_a_lock_during_a_stall_is_still_detected(tmp_path, watcher_factory):
    # The arm alone hears the fault (its topic remapped): the monitor has to detect it.
    domain = unique_domain_id()
    session = Session(tmp_path, domain, extra={
        'planner_node': ['-p', 'autostart:=true'],
        'sim_arm_node': ['-r', 'fault/joint_lock:=hardware/fault']})
    watcher = watcher_factory(domain)
    session.start()
    try:
        watcher.spin_until(lambda: watcher.task_time() >= 2.0, 60, 'task time 2 s', session)
        session.signal('planner_node', signal.SIGSTOP)
        # Both subscribers of the fault topic, the arm and the recorder (as ``-w 2``): with
        # one, the message may reach the recorder alone.
        assert topic_pub_once('/hardware/fault', 'std_msgs/msg/String', {'data': 'joint_2'},
                              session.env, wait_matching=2) == 0
        time.sleep(0.6)
        session.signal('planner_node', signal.SIGCONT)
        watcher.spin_until(lambda: len(watcher.locked) > 1, 30, 'the detection', session)
    finally:
        codes = session.stop()
    assert codes == {name: 0 for name in EXECUTABLES}
    assert [list(m.name) for m in watcher.locked] == [[], ['joint_2']]


def test_every_node_stopped_at_a_random_moment_exits_cleanly(tmp_path):
    # Stops from 0.25 s on: before that the interpreter itself may not have started the
    # executable's first line on a loaded machine (see bench/bench_stop_signals.py).
    results = stop_at_random_moments(tmp_path, 10, seed=9, earliest_s=0.25)
    failed = [r for r in results if r['exit_code'] != 0 or not r['counts_written']
              or r['bag_complete'] is False]
    assert not failed, failed
    assert len(results) == 40             # ten stops of each node
