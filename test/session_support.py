"""A ROS session as users run it, emulated without ros2cli (which is not on PyPI).

- ``ros2 launch fault_tolerant_planner bringup.launch.py [namespace:=ns]`` = the four
  executables of the venv (what ``ros2 run`` starts), each in its own process group, with
  ``--ros-args --params-file config/nodes.yaml [-r __ns:=/ns]`` and nothing demo-only;
- ``ros2 topic pub --once -w N`` = a short-lived process: a publisher that waits for N matched
  subscriptions, publishes once, stays 0.1 s (``--keep-alive``'s default) and exits;
- Ctrl-C = SIGINT to the process group; a stall = SIGSTOP/SIGCONT of one node.

The environment of the children keeps ``_ROS_WHEELS_BOOTSTRAP_COMPLETE`` as ``ros2 run`` passes
it (the wheels' re-exec happens once, in the CLI process).
"""

import os
from pathlib import Path
import signal
import subprocess
import sys
import textwrap

from ros_fixtures import REPO

EXECUTABLES = ('recorder_node', 'fault_monitor_node', 'planner_node', 'sim_arm_node')
PARAMS_FILE = Path(REPO) / 'config' / 'nodes.yaml'


def session_env(domain_id: int) -> dict:
    """Environment of a node started by ``ros2 run``/``ros2 launch`` on this machine."""
    env = dict(os.environ)
    env.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    env.update(ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', ROS_DOMAIN_ID=str(domain_id),
               PYTHONUNBUFFERED='1')
    return env


class Session:
    """The four nodes as ``ros2 launch`` starts them; logs and counts under ``folder``."""

    def __init__(self, folder: Path, domain_id: int, *, namespace: str = '',
                 params_file: Path = PARAMS_FILE, extra: dict | None = None) -> None:
        """Prepare a session in ``folder`` (the working directory of every node).

        :param extra: per executable, further ``--ros-args`` arguments (``-p``, ``-r``).
        """
        self.folder, self.env = Path(folder), session_env(domain_id)
        self.namespace, self.params_file = namespace, params_file
        self.extra = extra or {}
        self.processes: dict[str, subprocess.Popen] = {}

    def counts_file(self, executable: str) -> Path:
        """Where ``executable`` writes its published counts at exit."""
        return self.folder / f'{executable}.counts.json'

    def log(self, executable: str) -> str:
        """What ``executable`` printed so far."""
        return (self.folder / f'{executable}.log').read_text(errors='replace')

    def start(self, executables=EXECUTABLES) -> None:
        """Start ``executables`` (venv ``bin/``), each in its own process group."""
        for executable in executables:
            args = [str(Path(sys.executable).parent / executable), '--ros-args',
                    '--params-file', str(self.params_file),
                    '-p', f'counts_file:={self.counts_file(executable)}']
            if self.namespace:
                args += ['-r', f'__ns:={self.namespace}']
            args += self.extra.get(executable, [])
            log = open(self.folder / f'{executable}.log', 'wb')
            self.processes[executable] = subprocess.Popen(
                args, cwd=self.folder, env=self.env, stdout=log, stderr=subprocess.STDOUT,
                start_new_session=True)

    def signal(self, executable: str, signum: int) -> None:
        """Send ``signum`` to the process group of ``executable``."""
        os.killpg(self.processes[executable].pid, signum)

    def alive(self) -> set[str]:
        """The executables still running."""
        return {name for name, p in self.processes.items() if p.poll() is None}

    def stop(self, order=('fault_monitor_node', 'planner_node', 'sim_arm_node',
                          'recorder_node'), timeout_s: float = 20.0) -> dict[str, int]:
        """Ctrl-C every node (the recorder last, as launch's shutdown does); exit codes."""
        for name in order:
            if name in self.processes and self.processes[name].poll() is None:
                self.signal(name, signal.SIGINT)
                try:
                    self.processes[name].wait(timeout_s)
                except subprocess.TimeoutExpired:
                    self.signal(name, signal.SIGKILL)
                    self.processes[name].wait()
        return {name: p.returncode for name, p in self.processes.items()}

    def bags(self) -> list[Path]:
        """The bag folders the recorder made in the working directory."""
        return sorted(self.folder.glob('rosbag2_*'))


PUB_ONCE = textwrap.dedent('''
    import sys, time
    import rclpy
    from std_msgs.msg import String
    topic, data, wait = sys.argv[1], sys.argv[2], int(sys.argv[3])
    rclpy.init()
    node = rclpy.create_node('_ros2cli_pub_once')
    publisher = node.create_publisher(String, topic, 10)
    deadline = time.monotonic() + 30
    while publisher.get_subscription_count() < wait and time.monotonic() < deadline:
        time.sleep(0.01)
    matched = publisher.get_subscription_count() >= wait
    publisher.publish(String(data=data))
    rclpy.spin_once(node, timeout_sec=0.1)
    node.destroy_node()
    rclpy.shutdown()
    sys.exit(0 if matched else 1)
''')


def topic_pub_once(topic: str, data: str, env: dict, *, wait_matching: int = 1) -> int:
    """``ros2 topic pub --once -w N topic std_msgs/msg/String "{data: ...}"``; exit code."""
    return subprocess.run([sys.executable, '-c', PUB_ONCE, topic, data, str(wait_matching)],
                          env=env, timeout=60).returncode
