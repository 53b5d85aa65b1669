"""
``ftplanner demo``: the closed loop with a lock injected on a topic, recorded to MCAP.

Starts the recorder, planner, fault-monitor and simulated-arm nodes as separate processes (each
in its own process group, through the same entry points as ``ros2 run``), waits until they see
each other, starts the task with the ``planner/start`` service, publishes the lock on
``fault/joint_lock`` when the task reaches the requested time (by the planner's
``planner/task_time``), waits for the end, stops every node with SIGINT, and summarises the
recording.
"""

from dataclasses import dataclass
import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from fault_tolerant_planner import topics
from fault_tolerant_planner.exit_codes import EXIT_NODE_FAILED, EXIT_OK
import numpy as np

HARDWARE_FAULT = 'hardware/fault'


@dataclass
class DemoOptions:
    """What the demo runs."""

    scenario: str
    lock: str | None
    at: float
    c0: bool
    out: Path
    coefficient_file: Path | None = None
    timeout_s: float = 120.0
    unreported: bool = False
    feedback_gain: float | None = None


def child_environment() -> dict:
    """Return this process's environment for a child Python of any venv (see README)."""
    env = dict(os.environ)
    env.pop('_ROS_WHEELS_BOOTSTRAP_COMPLETE', None)
    return env


def start_node(executable: str, parameters: dict, log_dir: Path, *,
               remaps: dict | None = None) -> subprocess.Popen:
    """Start the node ``executable`` in its own session; its log and counts go to ``log_dir``."""
    args = [sys.executable, '-m', 'fault_tolerant_planner.nodes.executables', executable,
            '--ros-args']
    parameters = {**parameters, 'counts_file': str(log_dir / f'{executable}.counts.json')}
    for key, value in parameters.items():
        args += ['-p', f'{key}:={value}']
    for source, target in (remaps or {}).items():
        args += ['-r', f'{source}:={target}']
    log = open(log_dir / f'{executable}.log', 'wb')
    return subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT,
                            env=child_environment(), start_new_session=True)


def stop(process: subprocess.Popen, timeout_s: float = 10.0) -> int:
    """SIGINT the process group, then SIGKILL it if it does not exit in time."""
    if process.poll() is None:
        os.killpg(process.pid, signal.SIGINT)
        try:
            process.wait(timeout_s)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()
    return process.returncode


def run_demo(options: DemoOptions) -> dict:
    """Run the closed loop once; return the summary figures (see :func:`format_summary`)."""
    from fault_tolerant_planner.core.scenario import load_scenario
    from fault_tolerant_planner.nodes.qos import PROFILES
    from fault_tolerant_planner.paths import config_file
    import rclpy
    from rclpy.node import Node
    from sensor_msgs.msg import TimeReference
    from std_msgs.msg import String
    from std_srvs.srv import Trigger

    scenario = load_scenario(config_file(options.scenario))
    if options.lock is not None:
        scenario.arm.joint_index(options.lock)
    out = options.out
    out.mkdir(parents=True, exist_ok=True)
    (out / 'logs').mkdir(exist_ok=True)
    ck = options.coefficient_file
    if not options.c0 and ck is None:
        ck = out / 'coefficient.yaml'
        _precompute(options.scenario, options.lock or scenario.lock_joint, ck)
    from fault_tolerant_planner.core.online_planner import DEFAULT_GAIN
    gain = DEFAULT_GAIN if options.feedback_gain is None else options.feedback_gain
    options.feedback_gain = gain
    planner_params = {'scenario': str(config_file(options.scenario)), 'feedback_gain': gain}
    if not options.c0:
        planner_params['coefficient_file'] = str(ck)
    bag = out / 'bag'
    processes = {}
    rclpy.init()
    node = Node('demo')
    ticks = []     # task times of the planner's ticks, s
    node.create_subscription(
        TimeReference, topics.TASK_TIME.name,
        lambda m: ticks.append((m.source, m.time_ref.sec + m.time_ref.nanosec * 1e-9)),
        PROFILES[topics.TASK_TIME])
    start = node.create_client(Trigger, topics.START_SERVICE)
    # Unreported: only the arm hears the fault; the monitor has to detect it.
    fault_topic = HARDWARE_FAULT if options.unreported else topics.JOINT_LOCK.name
    lock_pub = node.create_publisher(String, fault_topic, PROFILES[topics.JOINT_LOCK])

    def task_time_reached(t: float) -> bool:
        return any(mode != 'idle' and time_s >= t - 1e-9 for mode, time_s in ticks)
    try:
        processes['recorder_node'] = start_node('recorder_node', {'output': str(bag)},
                                                out / 'logs')
        processes['planner_node'] = start_node(
            'planner_node', {**planner_params, 'wait_for_subscribers': 3,
                             'wait_for_recorder': True}, out / 'logs')
        processes['fault_monitor_node'] = start_node(
            'fault_monitor_node', {'arm': str(scenario_arm_file(options.scenario))},
            out / 'logs')
        _wait(node, lambda: _recorder_ready(node, [t.name for t in topics.PLANNER_TOPICS] + [
            fault_topic, topics.LOCKED_JOINTS.name, topics.DIAGNOSTICS.name]),
              options.timeout_s, processes, 'the recorder to subscribe to the graph')
        processes['sim_arm_node'] = start_node(
            'sim_arm_node', {'scenario': str(config_file(options.scenario)),
                             'wait_for_subscribers': 3}, out / 'logs',
            remaps={'fault/joint_lock': HARDWARE_FAULT} if options.unreported else None)
        _wait(node, start.service_is_ready, options.timeout_s, processes,
              'the planner to offer ' + topics.START_SERVICE)
        _start_task(node, start, options.timeout_s, processes)
        if options.lock is not None:
            # Every subscriber of the fault topic (arm, monitor, recorder) must hear it.
            subscribers = 2 if options.unreported else 3
            _wait(node, lambda: lock_pub.get_subscription_count() >= subscribers,
                  options.timeout_s, processes, 'the subscribers of the fault topic')
            _wait(node, lambda: task_time_reached(options.at), options.timeout_s, processes,
                  f'task time {options.at} s')
            lock_pub.publish(String(data=options.lock))
        _wait(node, lambda: task_time_reached(scenario.duration + 0.5), options.timeout_s,
              processes, 'the end of the task')
    finally:
        codes = _stop_all(node, processes)
        node.destroy_node()
        rclpy.try_shutdown()
    result = _summarise(scenario, options, bag, ck, codes)
    published = published_counts(out / 'logs')
    if options.lock is not None:
        published[f'/{fault_topic}'] = published.get(f'/{fault_topic}', 0) + 1
    result['published_counts'] = published
    return result


def finish_run(result: dict, out: Path, text: str) -> int:
    """
    Write ``out/summary.json``, print ``text`` and return the run's exit code.

    :param result: the run's summary, with ``exit_codes`` (by executable name).
    :return: 0, or :data:`EXIT_NODE_FAILED` with one line on stderr naming each node that
        exited with an error and its log (the summary is written either way).
    """
    (out / 'summary.json').write_text(json.dumps(result, indent=2))
    print(text)
    failed = [f'{name} exited {code} (log: {out / "logs" / f"{name}.log"})'
              for name, code in result['exit_codes'].items() if code != 0]
    if not failed:
        return EXIT_OK
    print('ftplanner demo: ' + '; '.join(failed), file=sys.stderr)
    return EXIT_NODE_FAILED


def published_counts(log_dir: Path) -> dict[str, int]:
    """Return the messages the nodes published (their ``counts_file``), summed per topic."""
    totals: dict[str, int] = {}
    for counts in sorted(log_dir.glob('*.counts.json')):
        for topic, count in json.loads(counts.read_text()).items():
            totals[topic] = totals.get(topic, 0) + count
    return totals


def _stop_all(node, processes: dict) -> dict:
    """Stop the nodes, the recorder last, so it records everything they published."""
    import rclpy
    codes = {}
    others = [n for n in processes if n != 'recorder_node']
    for name in others:
        if processes[name].poll() is None:
            os.killpg(processes[name].pid, signal.SIGINT)
    deadline = time.monotonic() + 10.0
    while any(processes[n].poll() is None for n in others) and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.01)
    drain = time.monotonic() + 0.5
    while time.monotonic() < drain:
        rclpy.spin_once(node, timeout_sec=0.01)
    for name in others:
        codes[name] = stop(processes[name])
    if 'recorder_node' in processes:
        codes['recorder_node'] = stop(processes['recorder_node'])
    return codes


def scenario_arm_file(scenario_name: str) -> Path:
    """Return the arm file a scenario file refers to."""
    from fault_tolerant_planner.core.config_fields import load_yaml_mapping
    from fault_tolerant_planner.paths import config_file
    path = config_file(scenario_name)
    return path.parent / load_yaml_mapping(path)['arm']


def _precompute(scenario: str, joint: str, out: Path) -> None:
    """Write the verified c(t) file of ``joint`` for ``scenario`` to ``out`` (paper method)."""
    from fault_tolerant_planner.core.scenario import load_scenario
    from fault_tolerant_planner.paths import config_file
    from fault_tolerant_planner.tools.pipeline import precompute, Status
    result = precompute(load_scenario(config_file(scenario)), joint=joint, out=out)
    if result.status is not Status.OK:
        raise RuntimeError(f'precompute: {result.status.value}: {result.reason}')
    print(f'c(t) ({result.method}) for {result.joint} written to {result.written}: '
          f'{result.summary}', file=sys.stderr)


def _start_task(node, client, timeout_s: float, processes: dict) -> None:
    """Call ``planner/start`` until it accepts (it waits for its subscribers to match)."""
    from std_srvs.srv import Trigger
    deadline = time.monotonic() + timeout_s
    while True:
        future = client.call_async(Trigger.Request())
        _wait(node, future.done, timeout_s, processes, topics.START_SERVICE)
        if future.result().success:
            return
        if time.monotonic() > deadline:
            raise TimeoutError(f'{topics.START_SERVICE}: {future.result().message}')
        _wait(node, lambda wake=time.monotonic() + 0.2: time.monotonic() > wake, timeout_s,
              processes, topics.START_SERVICE)


def _recorder_ready(node, topics) -> bool:
    for topic in topics:
        names = [info.node_name for info in node.get_subscriptions_info_by_topic(topic)]
        if 'recorder' not in names:
            return False
    return True


def _wait(node, condition, timeout_s, processes, what) -> None:
    import rclpy
    deadline = time.monotonic() + timeout_s
    while not condition():
        dead = [n for n, p in processes.items() if p.poll() is not None]
        if dead:
            raise RuntimeError(f'{", ".join(dead)} exited while waiting for {what}')
        if time.monotonic() > deadline:
            raise TimeoutError(f'timed out waiting for {what}')
        rclpy.spin_once(node, timeout_sec=0.01)


def _summarise(scenario, options, bag, ck, codes) -> dict:
    from fault_tolerant_planner.core.coefficient_file import load_coefficient_file
    from fault_tolerant_planner.core.delayed_lock import simulate_loop
    from fault_tolerant_planner.tools.log_reader import read_messages
    from fault_tolerant_planner.tools.run_summary import summarize
    messages = read_messages(bag)
    summary = summarize(messages, scenario.arm.joint_names, options.lock,
                        nominal_period_s=scenario.control_interval)
    result = {'bag': str(bag), 'exit_codes': codes, 'commands': summary.command_count,
              'feedback_gain': options.feedback_gain,
              'mean_period_s': summary.mean_period_s,
              'p99_period_error_s': summary.p99_period_error_s,
              'max_deviation_m': summary.max_deviation.tolist(),
              'message_counts': _counts(messages)}
    if options.lock is not None and summary.switch_tick is not None:
        path = scenario.path()
        c = (np.zeros(path.n_steps + 1) if options.c0
             else load_coefficient_file(ck).function(path.times))
        # The arm froze while executing the command of the lock tick; the planner switched
        # at switch_tick: the same late switch, in the step-by-step model.
        lock_tick = int(round(options.at / scenario.control_interval))
        predicted = simulate_loop(
            scenario.arm, path, scenario.start_configuration, c, gain=options.feedback_gain,
            locked=(scenario.arm.joint_index(options.lock),), lock_step=lock_tick,
            delay_steps=summary.switch_tick - lock_tick)
        result.update({
            'lock_tick': lock_tick, 'unreported': options.unreported,
            'switch_delay_ticks': summary.switch_tick - lock_tick,
            'switch_tick': summary.switch_tick,
            'switch_time_s': summary.switch_tick * scenario.control_interval,
            'jump_rad_s': summary.jump.tolist(), 'jump_norm_rad_s': summary.jump_norm,
            'predicted_jump_norm_rad_s': float(np.linalg.norm(predicted.jump)),
            'locked_joint_zero_after_switch': summary.locked_joint_zero_after_switch})
    return result


def _counts(messages) -> dict:
    counts = {}
    for m in messages:
        counts[m.topic] = counts.get(m.topic, 0) + 1
    return counts


def format_summary(result: dict) -> str:
    """Short human-readable summary of :func:`run_demo`'s result."""
    lines = [f'bag: {result["bag"]}',
             f'commands: {result["commands"]}, mean period '
             f'{result["mean_period_s"] * 1e3:.2f} ms (p99 error '
             f'{result["p99_period_error_s"] * 1e3:.2f} ms)',
             'max end-effector deviation (x, y, z): '
             + ', '.join(f'{d * 1e3:.2f}' for d in result['max_deviation_m']) + ' mm']
    if 'jump_norm_rad_s' in result:
        lines.append(f'switch at tick {result["switch_tick"]} (t = '
                     f'{result["switch_time_s"]:.2f} s): jump {result["jump_norm_rad_s"]:.4e}'
                     f' rad/s, predicted by simulate {result["predicted_jump_norm_rad_s"]:.4e}'
                     ' rad/s')
    return '\n'.join(lines)
