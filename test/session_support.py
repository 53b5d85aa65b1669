"""
A ROS session as users run it, emulated without ros2cli (which is not on PyPI).

- ``ros2 launch fault_tolerant_planner bringup.launch.py [namespace:=ns]`` = the four
  executables of the venv (what ``ros2 run`` starts), each in its own process group, with
  ``--ros-args --params-file config/nodes.yaml [-r __ns:=/ns]`` and nothing demo-only;
- ``ros2 topic pub --once -w N`` = a short-lived process: a publisher that waits for N matched
  subscriptions, publishes once, stays 0.1 s (``--keep-alive``'s default) and exits;
- Ctrl-C = SIGINT to the process group; a stall = SIGSTOP/SIGCONT of one node.

The environment of the children keeps ``_ROS_WHEELS_BOOTSTRAP_COMPLETE`` as ``ros2 run`` passes
it (the wheels' re-exec happens once, in the CLI process).
"""

from concurrent.futures import ThreadPoolExecutor
import json
import os
from pathlib import Path
import random
import signal
import subprocess
import sys
import textwrap
import time

from conftest import unique_domain_id
from fault_tolerant_planner.core.kinematics import forward_kinematics
from fault_tolerant_planner.core.scenario import load_scenario
from mcap.reader import make_reader
from ros_fixtures import REPO
import yaml

EXECUTABLES = ('recorder_node', 'fault_monitor_node', 'planner_node', 'sim_arm_node')
CONFIG = Path(REPO) / 'config'
PARAMS_FILE = CONFIG / 'nodes.yaml'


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
        """
        Prepare a session in ``folder`` (the working directory of every node).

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
        """Return what ``executable`` printed so far."""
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
        """Return the executables still running."""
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
        """Return the bag folders the recorder made in the working directory."""
        return sorted(self.folder.glob('rosbag2_*'))


PUB_ONCE = textwrap.dedent("""
    import importlib, json, sys, time
    import rclpy
    topic, type_name, wait = sys.argv[1], sys.argv[2], int(sys.argv[4])
    package, _, name = type_name.split('/')
    msg_type = getattr(importlib.import_module(package + '.msg'), name)

    def fill(msg, values):
        for key, value in values.items():
            if isinstance(value, dict):
                fill(getattr(msg, key), value)
            else:
                setattr(msg, key, value)
        return msg

    msg = fill(msg_type(), json.loads(sys.argv[3]))
    rclpy.init()
    node = rclpy.create_node('_ros2cli_pub_once')
    publisher = node.create_publisher(msg_type, topic, 10)
    deadline = time.monotonic() + 30
    while publisher.get_subscription_count() < wait and time.monotonic() < deadline:
        time.sleep(0.01)
    matched = publisher.get_subscription_count() >= wait
    publisher.publish(msg)
    rclpy.spin_once(node, timeout_sec=0.1)
    node.destroy_node()
    rclpy.shutdown()
    sys.exit(0 if matched else 1)
""")


def topic_pub_once(topic: str, type_name: str, fields: dict, env: dict, *,
                   wait_matching: int = 1) -> int:
    """
    ``ros2 topic pub --once -w N TOPIC TYPE "{fields}"``; return its exit code.

    A process with a publisher of the CLI's default QoS (reliable, volatile, depth 10) waits
    for ``wait_matching`` subscriptions, publishes once, stays 0.1 s (``--keep-alive``) and
    exits; 1 when fewer matched within 30 s.

    :param type_name: e.g. ``std_msgs/msg/String``.
    :param fields: the message's fields, nested as the YAML the CLI takes.
    """
    return subprocess.run([sys.executable, '-c', PUB_ONCE, topic, type_name,
                           json.dumps(fields), str(wait_matching)], env=env,
                          timeout=60).returncode


def bag_counts(bag) -> dict[str, int]:
    """Messages per topic in the summary of the bag's MCAP file."""
    with open(next(bag.glob('*.mcap')), 'rb') as stream:
        summary = make_reader(stream).get_summary()
    return {summary.channels[i].topic: n
            for i, n in summary.statistics.channel_message_counts.items()}


def _short_task_params(tmp_path):
    """nodes.yaml for a 2 s task (so 5 s covers before, during and after it), constant c."""
    scenario = yaml.safe_load((CONFIG / 'scenario_4_3.yaml').read_text())
    scenario['arm'] = str(CONFIG / scenario['arm'])
    paper = load_scenario(CONFIG / 'scenario_4_3.yaml')
    start = forward_kinematics(paper.arm, paper.start_configuration)
    scenario.update(duration=2.0, blend_time=0.5, lock={'joint': 'joint_2', 'time': 1.0},
                    target_position=[float(v) for v in start + [0.05, 0.0, 0.0]])
    (tmp_path / 'short.yaml').write_text(yaml.safe_dump(scenario))
    params = yaml.safe_load(PARAMS_FILE.read_text())
    params['/**/planner']['ros__parameters'].update(
        scenario=str(tmp_path / 'short.yaml'), coefficient_file='', autostart=True)
    params['/**/sim_arm']['ros__parameters']['scenario'] = str(tmp_path / 'short.yaml')
    (tmp_path / 'nodes.yaml').write_text(yaml.safe_dump(params))
    return tmp_path / 'nodes.yaml'


def stop_at_random_moments(folder, rounds: int, *, seed: int, earliest_s: float,
                           latest_s: float = 5.0, parallel: int = 2) -> list[dict]:
    """
    Launch the four nodes ``rounds`` times; stop each at its own random moment.

    Rounds run ``parallel`` at a time, each on its own ROS domain.

    :return: per stop: executable, signal, delay, exit code, counts written, bag complete.
    """
    rng = random.Random(seed)
    params_file = _short_task_params(folder)
    plans = [sorted((rng.uniform(earliest_s, latest_s), name,
                     rng.choice([signal.SIGINT, signal.SIGTERM])) for name in EXECUTABLES)
             for _ in range(rounds)]
    domains = [unique_domain_id() for _ in range(rounds)]
    with ThreadPoolExecutor(parallel) as pool:
        done = pool.map(lambda r: _stop_round(folder / f'round_{r}', domains[r], params_file,
                                              plans[r]), range(rounds))
        return [result for round_results in done for result in round_results]


def _stop_round(run, domain_id, params_file, plan) -> list[dict]:
    run.mkdir()
    session = Session(run, domain_id, params_file=params_file)
    started = time.monotonic()
    session.start()
    for delay, name, signum in plan:
        time.sleep(max(0.0, started + delay - time.monotonic()))
        session.signal(name, signum)
    results = []
    for delay, name, signum in plan:
        process = session.processes[name]
        try:
            process.wait(30)
        except subprocess.TimeoutExpired:     # a hung node is a failed stop
            session.signal(name, signal.SIGKILL)
            process.wait()
        results.append({'executable': name, 'signal': signum.name, 'delay_s': delay,
                        'exit_code': process.returncode,
                        'counts_written': session.counts_file(name).is_file(),
                        'bag_complete': (_bag_is_complete(session.bags())
                                         if name == 'recorder_node' else None),
                        'log': session.log(name)[-800:]})
    return results


def _bag_is_complete(bags) -> bool:
    if len(bags) != 1 or not (bags[0] / 'metadata.yaml').is_file():
        return False
    meta = yaml.safe_load((bags[0] / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    try:
        recorded = bag_counts(bags[0])     # needs the summary and footer
    except Exception:   # noqa: B902 (any read error means an incomplete bag)
        return False
    return meta['message_count'] == sum(recorded.values())
