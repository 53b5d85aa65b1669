"""Lock detection from joint states alone: detector unit cases and a noisy graph."""

import time

import numpy as np
import pytest
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from fault_tolerant_planner.core.lock_detector import LockDetector
from fault_tolerant_planner.nodes.fault_monitor_node import FaultMonitorNode
from fault_tolerant_planner.nodes.qos import EVENT, LATCHED, STREAM
from fault_tolerant_planner.nodes.sim_arm_node import SimArmNode

from conftest import CONFIG
from graph_support import joint_state_msg, NAMES, overrides


def test_detector_needs_consecutive_stuck_samples():
    detector = LockDetector(3, ticks=3, stuck_speed=1e-3, command_speed=2e-3)
    commanded = np.array([0.01, 0.01, 0.0005])
    moving, stuck = np.array([0.01, 0.01, 0.0]), np.array([0.01, 0.0, 0.0])
    assert detector.update(stuck, commanded) == []
    assert detector.update(stuck, commanded) == []
    assert detector.update(moving, commanded) == []          # the run is broken
    assert [detector.update(stuck, commanded) for _ in range(3)] == [[], [], [1]]
    assert detector.update(stuck, commanded) == []           # reported once
    # joint 3 is commanded too slowly to tell: never detected.
    assert detector.counts[2] == 0
    with pytest.raises(ValueError):
        LockDetector(3, stuck_speed=1e-3, command_speed=1e-3)


def test_no_false_detection_under_noise():
    rng = np.random.default_rng(4)
    detector = LockDetector(7, ticks=5, stuck_speed=1e-3, command_speed=2e-3)
    commanded = rng.uniform(-0.03, 0.03, (20000, 7))
    measured = commanded + rng.normal(0, 2e-4, commanded.shape)
    detections = [detector.update(m, c) for m, c in zip(measured, commanded)]
    assert not any(detections)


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
    published, before = time.monotonic(), len(states)
    graph.spin_until(lambda: len(locked) == 2, timeout_s=3, what='detection')
    delay_s, delay_ticks = time.monotonic() - published, len(states) - before
    assert list(locked[-1].name) == ['joint_4']
    # Five stuck states at 100 Hz, plus the transport of the fault and the locked set.
    assert 5 <= delay_ticks <= 12 and delay_s < 0.2
