"""
Messages per second the recorder sustains in one process, against plain MCAP writing.

Three figures for the same serialized 7-joint ``sensor_msgs/JointState`` messages on four
topics:

1. ``mcap Writer``: the bytes written by mcap's ``Writer`` alone (no ROS), the ceiling;
2. ``BagWriter``: the same through ``BagWriter.write_message`` (rosbag2 layout, locking,
   periodic flush);
3. ``RecorderNode``: a publisher node publishing as fast as it can in the main thread while a
   ``RecorderNode`` on the same private context records from its own executor thread; the
   rate is what landed in the bag per second of the run, with the losses (messages the
   recorder's queues dropped because it fell behind) and the CPU time of the process; once
   with the queues polled (``poll_queues``, the default) and once with one executor callback
   per message (rclpy's public API only), side by side.

Run: ``python bench/bench_recorder.py [--messages N] [--seconds S]`` (ROS environment as for
the tests: ``AMENT_PREFIX_PATH``, ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``).
"""

import argparse
import os
import sys
import tempfile
import threading
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, REPO)

TOPICS = [f'/bench_recorder_{os.getpid()}/joint_states_{k}' for k in range(4)]
T0_NS = 1_700_000_000_000_000_000


def _serialized_joint_states(count: int) -> list[bytes]:
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    message = JointState(name=[f'joint_{k}' for k in range(1, 8)], position=[0.1] * 7,
                         velocity=[0.0] * 7, effort=[0.0] * 7)
    data = []
    for index in range(count):
        message.header.stamp.sec, milliseconds = divmod(index, 1000)
        message.header.stamp.nanosec = milliseconds * 1_000_000
        data.append(serialize_message(message))
    return data


def bench_mcap_writer(data: list[bytes], folder: str) -> float:
    """Return the messages per second of mcap's ``Writer`` writing ``data``."""
    from mcap.writer import CompressionType, Writer

    with open(os.path.join(folder, 'plain.mcap'), 'wb') as stream:
        writer = Writer(stream, chunk_size=256 * 1024, compression=CompressionType.NONE)
        writer.start(profile='ros2', library='bench')
        schema = writer.register_schema('sensor_msgs/msg/JointState', 'ros2msg', b'')
        channels = [writer.register_channel(topic, 'cdr', schema) for topic in TOPICS]
        start = time.perf_counter()
        for index, payload in enumerate(data):
            time_ns = T0_NS + index
            writer.add_message(channels[index % 4], time_ns, payload, time_ns)
        writer.finish()
        return len(data) / (time.perf_counter() - start)


def bench_bag_writer(data: list[bytes], folder: str) -> float:
    """Return the messages per second of ``BagWriter.write_message`` writing ``data``."""
    from fault_tolerant_planner.recording import BagWriter

    with BagWriter(os.path.join(folder, 'bag')) as writer:
        for topic in TOPICS:
            writer.add_topic(topic, 'sensor_msgs/msg/JointState')
        start = time.perf_counter()
        for index, payload in enumerate(data):
            writer.write_message(TOPICS[index % 4], payload, log_time_ns=T0_NS + index)
        writer.finish()
        return len(data) / (time.perf_counter() - start)


def bench_recorder_node(seconds: float, folder: str, *, poll: bool = True) -> dict[str, float]:
    """Publish flat out for ``seconds`` and record in the same process; return the figures."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    from fault_tolerant_planner.nodes.recorder_node import RecorderNode, SUBSCRIPTION_DEPTH

    context = Context()
    rclpy.init(context=context)
    talker = Node('bench_recorder_talker', context=context)
    qos = QoSProfile(depth=SUBSCRIPTION_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
    publishers = [talker.create_publisher(JointState, topic, qos) for topic in TOPICS]
    recorder = RecorderNode(context=context, parameter_overrides=[
        Parameter('output', value=os.path.join(folder, f'recorded_{poll}')),
        Parameter('topics', value=TOPICS), Parameter('discovery_period_s', value=0.05),
        Parameter('poll_queues', value=poll)])
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(recorder)
    stop = threading.Event()

    def spin() -> None:
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.05)

    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()
    while not all(p.get_subscription_count() >= 1 for p in publishers):
        time.sleep(0.01)
    message = JointState(name=[f'joint_{k}' for k in range(1, 8)], position=[0.1] * 7,
                         velocity=[0.0] * 7, effort=[0.0] * 7)
    published = 0
    cpu_start, start = time.process_time(), time.perf_counter()
    while time.perf_counter() - start < seconds:
        for publisher in publishers:
            publisher.publish(message)
        published += len(publishers)
        if published % 400 == 0:
            time.sleep(0)  # let the recorder's thread take the GIL
    publish_s = time.perf_counter() - start
    recorded, changed = -1, time.perf_counter()
    while time.perf_counter() - changed < 0.3:  # until the recorder has nothing left to take
        count = sum(recorder.topic_message_counts().values())
        if count != recorded:
            recorded, changed = count, time.perf_counter()
        time.sleep(0.01)
    elapsed_s = changed - start
    cpu_s = time.process_time() - cpu_start
    stop.set()
    spinner.join()
    executor.shutdown()
    recorder.destroy_node()
    talker.destroy_node()
    rclpy.try_shutdown(context=context)
    return {'published_per_s': published / publish_s, 'recorded_per_s': recorded / elapsed_s,
            'published': published, 'recorded': recorded, 'lost': published - recorded,
            'cpu_percent': 100.0 * cpu_s / elapsed_s}


def main() -> None:
    """Run the three benchmarks and print their figures."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--messages', type=int, default=200_000,
                        help='messages written by the writer benchmarks (default 200000)')
    parser.add_argument('--seconds', type=float, default=5.0,
                        help='duration of the RecorderNode benchmark, s (default 5)')
    options = parser.parse_args()
    data = _serialized_joint_states(options.messages)
    print(f'{options.messages} JointState messages of {len(data[0])} bytes on 4 topics')
    with tempfile.TemporaryDirectory(prefix='bench_recorder_') as folder:
        plain = bench_mcap_writer(data, folder)
        print(f'mcap Writer (baseline, no ROS): {plain:10.0f} messages/s')
        bag = bench_bag_writer(data, folder)
        print(f'BagWriter.write_message:        {bag:10.0f} messages/s '
              f'({100.0 * bag / plain:.0f} % of the baseline)')
        for poll, label in ((True, 'polled queues'), (False, 'public callbacks')):
            node = bench_recorder_node(options.seconds, folder, poll=poll)
            print(f'RecorderNode, {label:<16}: {node["recorded_per_s"]:10.0f} messages/s '
                  f'recorded, {node["published_per_s"]:.0f}/s published, '
                  f'{node["lost"]} of {node["published"]} lost, '
                  f'process CPU {node["cpu_percent"]:.0f} %')


if __name__ == '__main__':
    main()
