"""Small logs for the review tests: a foreign mcap-ros2 file, a BagWriter bag, raw readers."""

from pathlib import Path

from fault_tolerant_planner.recording import BagWriter, get_message_definition
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from mcap_ros2.writer import Writer
import numpy as np

T0_NS = 1_700_000_000_000_000_000
STATE_OFFSETS_S = (0.005, 0.015, 0.025, 0.035, 0.045)   # joint states within a tick, s
RECEIVE_DELAY_NS = 1_000_000                              # log time - header stamp, ns
LOCK_BEFORE_TICK_S = 0.02                                 # lock message before the lock tick


def _header(t_ns: int, frame_id: str = '') -> dict:
    return {'stamp': {'sec': t_ns // 1_000_000_000, 'nanosec': t_ns % 1_000_000_000},
            'frame_id': frame_id}


def _joint_state(t_ns: int, names: list[str], order: list[int], position: np.ndarray,
                 velocity: np.ndarray) -> dict:
    return {'header': _header(t_ns), 'name': [names[i] for i in order],
            'position': [float(position[i]) for i in order],
            'velocity': [float(velocity[i]) for i in order], 'effort': []}


def write_foreign_mcap(path: Path, run, joint_names: tuple[str, ...], *, lock_joint: str,
                       namespace: str = '/arm') -> None:
    """
    Write an mcap-ros2-support file of a simulated run (see ``trajectory.simulate``).

    Commands at every tick s (t_s = s dt) carry qd_{s+1}, the velocity of (t_s, t_{s+1}];
    five joint states per tick (at ``STATE_OFFSETS_S``) carry the same velocity and the
    integrated position; the lock message comes ``LOCK_BEFORE_TICK_S`` before the lock
    tick. Joint names are listed in reverse order in every message; topics are under
    ``namespace``; zstd chunks, no metadata.yaml.
    """
    order = list(reversed(range(len(joint_names))))
    names = list(joint_names)
    records = []
    for s, t in enumerate(run.times):
        t_ns = T0_NS + int(round(t * 1e9))
        velocity = run.qd[s + 1]
        records.append((t_ns, 'joint_commands', 'state', _joint_state(
            t_ns, names, order, run.q[s] + velocity * run.dt, velocity)))
        point = dict(zip('xyz', map(float, run.desired[s])))
        records.append((t_ns, 'planner/desired_position', 'point',
                        {'header': _header(t_ns, 'base'), 'point': point}))
        for offset in STATE_OFFSETS_S:
            state_ns = t_ns + int(round(offset * 1e9))
            records.append((state_ns, 'joint_states', 'state', _joint_state(
                state_ns, names, order, run.q[s] + velocity * offset, velocity)))
    lock_ns = T0_NS + int(round((run.times[run.lock_step] - LOCK_BEFORE_TICK_S) * 1e9))
    records.append((lock_ns, 'fault/joint_lock', 'string', {'data': lock_joint}))
    records.sort(key=lambda r: r[0])
    with open(path, 'wb') as stream:
        writer = Writer(stream)
        schemas = {key: writer.register_msgdef(name, get_message_definition(name).text)
                   for key, name in (('state', 'sensor_msgs/msg/JointState'),
                                     ('point', 'geometry_msgs/msg/PointStamped'),
                                     ('string', 'std_msgs/msg/String'))}
        for t_ns, topic, kind, message in records:
            writer.write_message(f'{namespace}/{topic}', schemas[kind], message,
                                 log_time=t_ns + RECEIVE_DELAY_NS)
        writer.finish()


def write_plain_bag(folder: Path, *, ticks: int, period_s: float, dropped_tick: int,
                    offset_m: np.ndarray) -> dict:
    """
    Write a lock-free BagWriter bag of a two-joint arm (joints ``a``, ``b``), 20 Hz-like.

    Commands at every tick but ``dropped_tick``; one joint state per tick; the planner's
    desired points on a line and actual points at desired + offset_m * sin(tick);
    ``metadata.yaml`` deleted. Returns the command stamps (ns) and the actual - desired
    offsets (m) written.
    """
    from geometry_msgs.msg import PointStamped
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    def joint_state(t_ns, k):
        msg = JointState(name=['b', 'a'], position=[0.01 * k, -0.02 * k],
                         velocity=[0.2, -0.4])
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
        return msg

    def point(t_ns, xyz):
        msg = PointStamped()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
        msg.point.x, msg.point.y, msg.point.z = map(float, xyz)
        return msg

    stamps, offsets = [], []
    with BagWriter(folder) as writer:
        writer.add_topic('/joint_commands', 'sensor_msgs/msg/JointState')
        writer.add_topic('/joint_states', 'sensor_msgs/msg/JointState')
        writer.add_topic('/planner/desired_position', 'geometry_msgs/msg/PointStamped')
        writer.add_topic('/planner/actual_position', 'geometry_msgs/msg/PointStamped')
        for k in range(ticks):
            t_ns = T0_NS + int(round(k * period_s * 1e9))
            log_ns = t_ns + RECEIVE_DELAY_NS
            desired = np.array([0.1 * k, 0.0, 1.0])
            offset = offset_m * np.sin(0.3 * k)
            writer.write_message('/joint_states', serialize_message(joint_state(t_ns, k)),
                                 log_time_ns=log_ns)
            writer.write_message('/planner/desired_position',
                                 serialize_message(point(t_ns, desired)), log_time_ns=log_ns)
            writer.write_message('/planner/actual_position',
                                 serialize_message(point(t_ns, desired + offset)),
                                 log_time_ns=log_ns)
            offsets.append(offset)
            if k != dropped_tick:
                writer.write_message('/joint_commands',
                                     serialize_message(joint_state(t_ns, k)),
                                     log_time_ns=log_ns)
                stamps.append(t_ns)
    (folder / 'metadata.yaml').unlink()
    return {'command_stamps_ns': np.array(stamps), 'offsets_m': np.array(offsets)}


def write_string_bag(folder: Path) -> None:
    """Write a BagWriter bag with a std_msgs/String topic only."""
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    with BagWriter(folder) as writer:
        writer.add_topic('/chatter', 'std_msgs/msg/String')
        for i in range(5):
            writer.write_message('/chatter', serialize_message(String(data=f'hello {i}')),
                                 log_time_ns=T0_NS + i * 1_000_000)


def decoded(bag: Path, topic: str) -> list:
    """(log time ns, message) of a topic of a finished bag, read with mcap-ros2-support."""
    file = next(Path(bag).glob('*.mcap')) if Path(bag).is_dir() else Path(bag)
    with open(file, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        return [(m.log_time, ros) for _, _, m, ros in
                reader.iter_decoded_messages(topics=[topic], log_time_order=True)]


def by_name(message, field: str, joints: tuple[str, ...]) -> np.ndarray:
    """Return a JointState field in the order of ``joints``."""
    values = dict(zip(message.name, getattr(message, field)))
    return np.array([values[j] for j in joints])
