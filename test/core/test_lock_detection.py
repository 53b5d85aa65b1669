"""Lock detection from joint states alone: detector unit cases and a noisy graph."""

from conftest import CONFIG
from fault_tolerant_planner.core.lock_detector import LockDetector
from fault_tolerant_planner.nodes.fault_monitor_node import FaultMonitorNode
from fault_tolerant_planner.nodes.qos import EVENT, LATCHED, STREAM
from fault_tolerant_planner.nodes.sim_arm_node import SimArmNode
from graph_support import joint_state_msg, NAMES, overrides
import numpy as np
import pytest
from sensor_msgs.msg import JointState
from std_msgs.msg import String

PERIOD_S = 0.01   # joint states at 100 Hz in the unit cases


def _feed(detector, measured, commanded, t0, count, *, command_every=5):
    """Joint states every 10 ms from t0, a command every ``command_every`` of them."""
    found = []
    for i in range(count):
        t = t0 + i * PERIOD_S
        if command_every and i % command_every == 0:
            detector.command(commanded, received_s=t, stamp_s=t)
        found += detector.update(measured, received_s=t + 0.002, stamp_s=t + 0.001)
    return found


def test_detector_needs_consecutive_stuck_samples():
    detector = LockDetector(3, ticks=3, stuck_speed=1e-3, command_speed=2e-3, settle_s=0.0)
    commanded = np.array([0.01, 0.01, 0.0005])
    moving, stuck = np.array([0.01, 0.01, 0.0]), np.array([0.01, 0.0, 0.0])
    detector.command(commanded, received_s=0.0)

    def update(measured, state=iter(range(1, 100))):
        return detector.update(measured, received_s=next(state) * PERIOD_S)
    assert update(stuck) == []
    assert update(stuck) == []
    assert update(moving) == []          # the run is broken
    assert [update(stuck) for _ in range(3)] == [[], [], [1]]
    assert update(stuck) == []           # reported once
    # joint 3 is commanded too slowly to tell: never detected.
    assert detector.counts[2] == 0
    with pytest.raises(ValueError):
        LockDetector(3, stuck_speed=1e-3, command_speed=1e-3)


def test_no_false_detection_under_noise():
    rng = np.random.default_rng(4)
    detector = LockDetector(7, ticks=5, stuck_speed=1e-3, command_speed=2e-3)
    commanded = rng.uniform(-0.03, 0.03, (20000, 7))
    measured = commanded + rng.normal(0, 2e-4, commanded.shape)
    detections = []
    for i, (m, c) in enumerate(zip(measured, commanded)):
        detector.command(c, received_s=i * PERIOD_S)
        detections += detector.update(m, received_s=i * PERIOD_S + 0.001)
    # Only the settling after the first command (0.1 s of states) is ignored.
    assert detections == [] and detector.ignored == 10


ARM_TIMEOUT_S = 0.2   # the arm holds still this long after its last command


@pytest.mark.parametrize('stall_s', [0.3, 0.4, 1.0])
def test_a_stalled_command_stream_is_no_evidence(stall_s):
    # Commands stop for stall_s: the arm goes on with the last one for its timeout, then holds
    # still, and is still for a while after the stream resumes: no joint is locked.
    detector = LockDetector(7, ticks=5)
    commanded, still = np.full(7, 0.02), np.zeros(7)
    assert _feed(detector, commanded, commanded, 0.0, 100) == []
    moving = int(ARM_TIMEOUT_S / PERIOD_S) - 5       # the last command came at 0.95 s
    assert _feed(detector, commanded, commanded, 1.0, moving, command_every=0) == []
    assert _feed(detector, still, commanded, 1.0 + moving * PERIOD_S,
                 int(stall_s / PERIOD_S) - moving, command_every=0) == []
    resumed = 1.0 + stall_s
    # The arm starts moving again 50 ms after the first new command.
    assert _feed(detector, still, commanded, resumed, 5) == []
    assert _feed(detector, commanded, commanded, resumed + 0.05, 100) == []
    assert detector.ignored > 0


def test_a_lock_during_a_stall_is_detected_after_it():
    detector = LockDetector(7, ticks=5, settle_s=0.1)
    commanded = np.full(7, 0.02)
    locked = commanded.copy()
    locked[2] = 0.0
    _feed(detector, commanded, commanded, 0.0, 100)
    moving = int(ARM_TIMEOUT_S / PERIOD_S) - 5
    assert _feed(detector, commanded, commanded, 1.0, moving, command_every=0) == []
    assert _feed(detector, np.zeros(7), commanded, 1.0 + moving * PERIOD_S, 40 - moving,
                 command_every=0) == []
    found = []
    for i in range(40):        # stream back at 1.4 s; joint 3 stays still
        found.append(_feed(detector, locked, commanded, 1.4 + i * PERIOD_S, 1,
                           command_every=1 if i % 5 == 0 else 0))
    first = next(i for i, f in enumerate(found) if f)
    assert found[first] == [2]
    # Settling (0.1 s = 10 states) and then five stuck states.
    assert first == 10 + 5 - 1


def test_states_older_or_much_newer_than_the_command_are_ignored():
    detector = LockDetector(2, ticks=1, settle_s=0.0, command_fresh_s=0.15)
    commanded, still = np.array([0.02, 0.02]), np.zeros(2)
    detector.command(commanded, received_s=1.0, stamp_s=1.0)
    assert detector.update(still, received_s=1.01, stamp_s=0.99) == []   # measured before
    assert detector.update(still, received_s=1.02, stamp_s=1.3) == []    # too far after
    assert detector.update(still, received_s=1.03, stamp_s=1.02) == [0, 1]


@pytest.mark.graph
def test_monitor_detects_an_unreported_lock(graph):
    # The arm's fault topic is remapped: only the arm hears the lock.
    graph.add(SimArmNode(context=graph.context, cli_args=[
        '--ros-args', '-r', 'fault/joint_lock:=hardware/fault'], parameter_overrides=overrides(
            scenario=str(CONFIG / 'scenario_4_3.yaml'), velocity_noise_std=2e-4)))
    graph.add(FaultMonitorNode(context=graph.context, parameter_overrides=overrides(
        detection_ticks=5)))
    locked = graph.listen('planner/locked_joints', JointState, LATCHED)
    states = graph.listen('joint_states', JointState, STREAM)
    commands = graph.probe.create_publisher(JointState, 'joint_commands', STREAM)
    fault = graph.probe.create_publisher(String, 'hardware/fault', EVENT)
    velocity = np.array([0.01, -0.02, 0.015, 0.01, -0.01, 0.02, 0.01])
    graph.probe.create_timer(0.05, lambda: commands.publish(
        joint_state_msg(NAMES, np.zeros(7), velocity)))
    graph.spin_until(lambda: len(states) > 10 and locked, what='the loop')
    graph.spin_for(2.0)                                      # healthy, noisy: no detection
    assert [list(m.name) for m in locked] == [[]]
    graph.spin_until(lambda: fault.get_subscription_count() > 0, what='arm fault topic')
    fault.publish(String(data='joint_4'))
    before = len(states)
    graph.spin_until(lambda: len(locked) == 2, timeout_s=3, what='detection')
    delay_ticks = len(states) - before
    assert list(locked[-1].name) == ['joint_4']
    # Five stuck states at 100 Hz, plus the transport of the fault and the locked set, all
    # in this one process's executor: 6 to 9 alone, 16 once in a full suite run (the bound
    # says detection is by stuck samples, not by a timeout of a second or more).
    assert 5 <= delay_ticks <= 25
