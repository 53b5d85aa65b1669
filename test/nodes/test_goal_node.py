"""Goals at run time on a real ROS graph: planner, simulated arm and fault monitor in-process."""

from conftest import CONFIG
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from fault_tolerant_planner import topics
from fault_tolerant_planner.core.kinematics import forward_kinematics
from fault_tolerant_planner.nodes.fault_monitor_node import FaultMonitorNode
from fault_tolerant_planner.nodes.planner_node import PlannerNode
from fault_tolerant_planner.nodes.qos import PROFILES
from fault_tolerant_planner.nodes.sim_arm_node import SimArmNode
from geometry_msgs.msg import PointStamped, PoseStamped
from graph_support import NAMES, overrides
from nav_msgs.msg import Path
import numpy as np
import pytest
from sensor_msgs.msg import JointState
from std_msgs.msg import String

pytestmark = pytest.mark.graph

SCENARIO = str(CONFIG / 'scenario_4_3.yaml')
NEAR = (7.9, 2.3, 4.0)          # about 0.43 m from the scenario's start: a 2.45 s task
OTHER = (8.2, 2.0, 4.0)         # 3.7 s from the start


def values_of(status: DiagnosticStatus) -> dict:
    return {v.key: v.value for v in status.values}


class GoalGraph:
    """Planner, arm (and monitor) on one graph, with the probe's publishers and listeners."""

    def __init__(self, graph, *, monitor: bool = False, **planner_options) -> None:
        self.graph = graph
        options = {'max_tip_speed': 0.3, 'max_tip_accel': 0.3, **planner_options}
        self.planner = graph.add(PlannerNode(context=graph.context, parameter_overrides=(
            overrides(scenario=SCENARIO, **options))))
        self.arm = graph.add(SimArmNode(context=graph.context, parameter_overrides=overrides(
            scenario=SCENARIO)))
        if monitor:
            graph.add(FaultMonitorNode(context=graph.context, parameter_overrides=overrides(
                arm=str(CONFIG / 'ssrms_arm.yaml'), detect_locks=False)))
        self.status = graph.listen(topics.STATUS.name, DiagnosticStatus,
                                   PROFILES[topics.STATUS])
        self.commands = graph.listen(topics.JOINT_COMMANDS.name, JointState,
                                     PROFILES[topics.JOINT_COMMANDS])
        self.states = graph.listen(topics.JOINT_STATES.name, JointState,
                                   PROFILES[topics.JOINT_STATES])
        self.jumps = graph.listen(topics.VELOCITY_JUMP.name, JointState,
                                  PROFILES[topics.VELOCITY_JUMP])
        probe = graph.probe
        self.goal_pub = probe.create_publisher(PointStamped, topics.GOAL.name,
                                               PROFILES[topics.GOAL])
        self.path_pub = probe.create_publisher(Path, topics.GOAL_PATH.name,
                                               PROFILES[topics.GOAL_PATH])
        self.lock_pub = probe.create_publisher(String, topics.JOINT_LOCK.name,
                                               PROFILES[topics.JOINT_LOCK])
        graph.spin_until(lambda: self.goal_pub.get_subscription_count() > 0 and self.states
                         and self.status, what='planner subscription, joint states, status')
        graph.spin_for(0.2)

    def send(self, point, frame='base') -> None:
        msg = PointStamped()
        msg.header.frame_id = frame
        msg.point.x, msg.point.y, msg.point.z = (float(v) for v in point)
        self.goal_pub.publish(msg)

    def send_path(self, points, frame='base') -> None:
        msg = Path()
        msg.header.frame_id = frame
        for point in points:
            pose = PoseStamped()
            pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = (
                float(v) for v in point)
            pose.pose.orientation.z = 1.0           # ignored
            msg.poses.append(pose)
        self.path_pub.publish(msg)

    def lock(self, joint: str) -> None:
        self.graph.spin_until(lambda: self.lock_pub.get_subscription_count() >= 2,
                              what='lock subscribers')
        self.lock_pub.publish(String(data=joint))

    def wait_state(self, *states, after: int = 0, timeout_s: float = 20.0) -> dict:
        """Spin until a status after the ``after``-th has one of ``states``; return its values."""
        def seen():
            return [s for s in self.status[after:] if values_of(s)['state'] in states]
        self.graph.spin_until(lambda: seen(), timeout_s=timeout_s, what=f'state {states}')
        return values_of(seen()[0])

    def tip(self) -> np.ndarray:
        q = np.array(self.states[-1].position)
        return forward_kinematics(self.planner.sequencer.model, q)


@pytest.fixture
def scenario_threshold(scenario_43):
    return scenario_43.position_threshold


def test_goal_is_planned_reached_and_reported(graph, scenario_threshold):
    goals = GoalGraph(graph)
    assert values_of(goals.status[-1])['state'] == 'idle' and goals.commands == []
    goals.send(NEAR)
    planning = goals.wait_state('planning', 'moving')
    assert 'point (7.9, 2.3, 4) m' in planning['goal']
    moving = goals.wait_state('moving')
    assert moving['method'] == 'direct' and float(moving['expected_reduction']) > 0.5
    assert float(moving['planning_time_s']) < 0.2
    assert moving['covered_locks'] == '[joint_2]'
    done = goals.wait_state('done', timeout_s=20.0)
    graph.spin_for(0.3)
    error = np.abs(goals.tip() - np.array(NEAR))
    assert np.all(error <= scenario_threshold), error
    assert float(done['goal_latency_s']) < 0.5
    assert done['goal'] == moving['goal'] and done['method'] == 'direct'
    # The same on diagnostics (once a second).
    arrays = graph.listen(topics.DIAGNOSTICS.name, DiagnosticArray,
                          PROFILES[topics.DIAGNOSTICS])
    # The arm reports on diagnostics too: the planner's status is the one named planner.

    def planner_reports():
        return [a.status[0] for a in arrays if a.status[0].name == 'planner']
    graph.spin_until(planner_reports, what="the planner's diagnostics")
    diagnosed = values_of(planner_reports()[-1])
    assert diagnosed['state'] == 'done' and diagnosed['goal'] == done['goal']
    assert diagnosed['method'] == 'direct'
    assert diagnosed['expected_reduction'] == done['expected_reduction']


@pytest.mark.slow
def test_waypoints_are_visited_in_order_orientation_ignored(graph, scenario_threshold):
    goals = GoalGraph(graph)
    tips = []
    goals.send_path([NEAR, OTHER])
    goals.wait_state('moving')
    while values_of(goals.status[-1])['state'] == 'moving':
        graph.spin_for(0.1)
        tips.append(goals.tip())
    assert values_of(goals.status[-1])['state'] == 'done'
    tips = np.array(tips)
    first = int(np.argmin(np.linalg.norm(tips - np.array(NEAR), axis=1)))
    assert np.linalg.norm(tips[first] - np.array(NEAR)) < 0.02      # passed the waypoint
    assert first < len(tips) - 5
    graph.spin_for(0.3)
    assert np.all(np.abs(goals.tip() - np.array(OTHER)) <= scenario_threshold)


@pytest.mark.parametrize('point, frame, options, words', [
    (NEAR, 'world', {}, ["frame 'world'", "planner's frame 'base'"]),
    ((30.0, 1.0, 3.0), 'base', {}, ['beyond', 'reach']),
    ((12.5, 1.0, 1.0), 'base', {}, ['singular on the way']),
    ((9.0, 1.0, 3.0), 'base', {'max_tip_speed': 3.0, 'max_tip_accel': 3.0},
     ['with c = 0 the task already breaks a limit', 'speed']),
])
def test_goal_is_rejected_with_its_reason_and_the_arm_stays_at_rest(
        graph, point, frame, options, words):
    goals = GoalGraph(graph, **options)
    start = np.array(goals.states[-1].position)
    goals.send(point, frame)
    rejected = goals.wait_state('rejected')
    assert all(w in rejected['reason'] for w in words), rejected['reason']
    graph.spin_for(0.3)
    assert all(np.all(np.array(c.velocity) == 0.0) for c in goals.commands)
    np.testing.assert_allclose(goals.states[-1].position, start, atol=1e-12)
    assert values_of(goals.status[-1])['state'] == 'rejected'


def test_goal_during_a_task_preempts_it_within_the_acceleration_limits(
        graph, scenario_threshold):
    goals = GoalGraph(graph)
    arm = goals.planner.sequencer.model
    goals.send(OTHER)
    goals.wait_state('moving')
    graph.spin_for(1.5)
    count = len(goals.status)
    first = len(goals.commands)
    goals.send(NEAR)
    stopping = goals.wait_state('stopping', after=count)
    assert 'coming to rest' in stopping['reason']
    moving = goals.wait_state('moving', after=count)
    assert 'point (7.9, 2.3, 4) m' in moving['goal']
    goals.wait_state('done', after=count)
    velocities = np.array([c.velocity for c in goals.commands[first - 1:]])
    steps = np.abs(np.diff(velocities, axis=0))
    assert np.all(steps <= arm.acceleration_limit * 0.05 * (1 + 1e-9))
    at_rest = [i for i, v in enumerate(velocities) if np.all(v == 0.0)]
    assert at_rest and at_rest[0] > 1          # it came to rest, not at once
    graph.spin_for(0.3)
    assert np.all(np.abs(goals.tip() - np.array(NEAR)) <= scenario_threshold)


@pytest.mark.slow
def test_lock_during_a_task_then_goals_on_the_reduced_arm_and_a_second_lock(
        graph, scenario_threshold):
    goals = GoalGraph(graph, monitor=True, lock_candidates=['joint_2', 'joint_6'])
    goals.send(OTHER)
    goals.wait_state('moving')
    graph.spin_for(1.0)
    goals.lock('joint_2')
    graph.spin_until(lambda: goals.jumps, what='the jump of the first lock')
    first_jump = np.array(goals.jumps[-1].velocity)
    assert first_jump[1] != 0.0 and np.linalg.norm(first_jump) > 0
    count = len(goals.status)
    goals.wait_state('done', after=count)
    frozen = goals.states[-1].position[1]
    # The next goal: planned on the reduced arm, its c(t) for a lock of joint_6.
    count = len(goals.status)
    goals.send(NEAR)
    moving = goals.wait_state('moving', after=count)
    assert moving['planned_locked'] == '[joint_2]' and moving['covered_locks'] == '[joint_6]'
    start = len(goals.commands)
    graph.spin_for(0.8)
    goals.lock('joint_6')
    graph.spin_until(lambda: len(goals.jumps) >= 2, what='the jump of the second lock')
    second_jump = np.array(goals.jumps[-1].velocity)
    assert second_jump[1] == 0.0 and np.linalg.norm(second_jump) > 0
    goals.wait_state('done', after=count)
    after = goals.commands[start:]
    assert all(c.velocity[1] == 0.0 for c in after)
    assert values_of(goals.status[-1])['locked_joints'] == '[joint_2, joint_6]'
    assert goals.states[-1].position[1] == pytest.approx(frozen, abs=1e-12)
    graph.spin_for(0.3)
    assert np.all(np.abs(goals.tip() - np.array(NEAR)) <= scenario_threshold)


def test_fewer_than_three_healthy_joints_refuse_goals(graph):
    goals = GoalGraph(graph, monitor=True)
    for joint in ('joint_1', 'joint_2', 'joint_3', 'joint_4', 'joint_5'):
        goals.lock(joint)
    graph.spin_until(lambda: len(goals.planner.sequencer.locked) == 5, what='five locks')
    goals.send(NEAR)
    rejected = goals.wait_state('rejected')
    assert '2 healthy joints' in rejected['reason'] and 'joint_6, joint_7' in rejected['reason']
    assert all(np.all(np.array(c.velocity) == 0.0) for c in goals.commands)


def test_control_loop_keeps_its_period_while_a_goal_is_planned(graph):
    # 'any': every joint's lock sweeps, on a slow (long) path: a plan of about 0.3 s.
    goals = GoalGraph(graph, lock_candidates='any', max_tip_speed=0.15, max_tip_accel=0.15)
    goals.send(NEAR)
    goals.wait_state('moving')
    goals.wait_state('done')
    count = len(goals.status)
    first = len(goals.commands)
    goals.send((9.0, 1.0, 3.0))
    moving = goals.wait_state('moving', after=count)
    graph.spin_for(0.2)
    planning_s = float(moving['planning_time_s'])
    stamps = np.array([c.header.stamp.sec + c.header.stamp.nanosec * 1e-9
                       for c in goals.commands[first - 20:]])
    gaps = np.diff(stamps)
    # Ticks while held for the plan: as many as its duration has periods. A loop the plan
    # blocked would show one gap as long as the plan (over 0.2 s); the machine's load may
    # make one tick late (measured: 0.166 s once, with eight other ROS processes running),
    # never more than one, and none by 0.2 s.
    held = [c for c in goals.commands[first:] if np.all(np.array(c.velocity) == 0.0)]
    assert planning_s > 0.2
    assert len(held) >= int(planning_s / 0.05) - 1
    assert np.sum(gaps > 1.5 * 0.05) <= 1, gaps
    assert gaps.max() < 0.2
    assert list(goals.commands[-1].name) == NAMES
