"""
Entry points of the node executables (``ros2 run fault_tolerant_planner planner_node``).

Each blocks SIGINT and SIGTERM before anything heavy is imported; :func:`~fault_tolerant_
planner.nodes.node_support.run_node` delivers them again once the node can handle them, so a
Ctrl-C while Python is still importing numpy or rclpy stops the node cleanly (exit 0) instead
of printing a ``KeyboardInterrupt`` traceback. This module imports only the standard library.
"""

import importlib
import signal
import sys


def _run(module: str) -> int:
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    return importlib.import_module(f'fault_tolerant_planner.nodes.{module}').main(sys.argv)


def planner_node() -> int:
    """Run the planner (:mod:`~fault_tolerant_planner.nodes.planner_node`)."""
    return _run('planner_node')


def fault_monitor_node() -> int:
    """Run the fault monitor (:mod:`~fault_tolerant_planner.nodes.fault_monitor_node`)."""
    return _run('fault_monitor_node')


def sim_arm_node() -> int:
    """Run the simulated arm (:mod:`~fault_tolerant_planner.nodes.sim_arm_node`)."""
    return _run('sim_arm_node')


def recorder_node() -> int:
    """Run the recorder (:mod:`~fault_tolerant_planner.nodes.recorder_node`)."""
    return _run('recorder_node')


EXECUTABLES = {'planner_node': planner_node, 'fault_monitor_node': fault_monitor_node,
               'sim_arm_node': sim_arm_node, 'recorder_node': recorder_node}
"""Each executable by its name (``python -m fault_tolerant_planner.nodes.executables NAME``)."""

if __name__ == '__main__':
    raise SystemExit(EXECUTABLES[sys.argv[1]]())
