r"""
How long the middleware holds messages back while other processes join the graph.

Launches the four nodes as ``ros2 launch`` does (``test/session_support.py``), runs the 12 s
task and, meanwhile, starts ``--joins`` short-lived processes that join the graph the way a
``ros2`` command does (a node, a topic list, a publisher, gone after a moment). From the bag
it prints the largest gap between consecutive messages of ``joint_commands`` (20 Hz) and
``joint_states`` (100 Hz), as the recorder received them, beside the same figures of a run
without joins. The timeouts of ``config/nodes.yaml`` (0.5 s) are chosen above the largest
gap measured here. Run:

    AMENT_PREFIX_PATH=.venv ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \\
        .venv/bin/python bench/bench_middleware_gaps.py [--joins 20]
"""

import argparse
from pathlib import Path
import subprocess
import sys
import tempfile
import textwrap
import time

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / 'test'))

from conftest import unique_domain_id  # noqa: E402,I100 (after the path)
from fault_tolerant_planner.tools.log_reader import read_messages  # noqa: E402
from session_support import Session  # noqa: E402

CLI_LIKE = textwrap.dedent("""
    import time
    import rclpy
    from std_msgs.msg import String
    rclpy.init()
    node = rclpy.create_node('_ros2cli_like')
    publisher = node.create_publisher(String, 'cli_probe', 10)
    time.sleep(0.3)
    node.get_topic_names_and_types()
    publisher.publish(String(data='x'))
    node.destroy_node()
    rclpy.shutdown()
""")


def run(folder: Path, joins: int) -> dict[str, float]:
    """One launch; ``joins`` CLI-like processes during the task; largest gaps, s."""
    session = Session(folder, unique_domain_id(), extra={
        'planner_node': ['-p', 'autostart:=true']})
    session.start()
    try:
        time.sleep(4.0)             # discovery, then the task starts
        for _ in range(joins):
            subprocess.run([sys.executable, '-c', CLI_LIKE], env=session.env, timeout=60)
            time.sleep(0.1)
        time.sleep(max(0.0, 16.0 - 4.0 - joins * 0.6))
    finally:
        codes = session.stop()
    assert set(codes.values()) == {0}, codes
    [bag] = session.bags()
    times: dict[str, list[int]] = {}
    for message in read_messages(bag):
        times.setdefault(message.topic, []).append(message.log_time_ns)
    gaps = {}
    for topic in ('/joint_commands', '/joint_states'):
        stamps = np.sort(np.array(times[topic])) * 1e-9
        gaps[topic] = float(np.diff(stamps).max())
    return gaps


def main(argv: list[str] | None = None) -> int:
    """Measure with and without joins and print the figures side by side."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--joins', type=int, default=12, help='CLI-like processes')
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as a, tempfile.TemporaryDirectory() as b:
        quiet = run(Path(a), 0)
        joined = run(Path(b), args.joins)
    print(f'largest gap between received messages, s (baseline: no joins | {args.joins} '
          'CLI-like processes joining during the task)')
    for topic, nominal in (('/joint_commands', 0.05), ('/joint_states', 0.01)):
        print(f'  {topic:<16} nominal {nominal:.2f}   {quiet[topic]:.3f} | '
              f'{joined[topic]:.3f}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
