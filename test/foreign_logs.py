"""
Logs of a robot that is not this package's, written by mcap-ros2-support and by rosbags.

:func:`two_lock_run` makes the records of a four-joint arm (joint names of its own, no arm
model of the package) driven at 20 Hz, whose joint states come at 100 Hz, with two locks: the
arm freezes a joint the moment its lock message arrives, and the controller switches one tick
(first lock) or two ticks (second lock) later, at the same time stepping the healthy joints by
a known amount. The commands can be recorded as ``sensor_msgs/JointState``,
``std_msgs/Float64MultiArray`` (a ros2_control forward command controller),
``trajectory_msgs/JointTrajectory`` or not at all. Every JointState and JointTrajectory lists
its joints in an order of its own. The records are dicts in mcap-ros2's form; the writers below
turn them into an MCAP file (mcap-ros2-support), a rosbag2 folder (rosbags, MCAP storage,
``metadata.yaml`` removed) or a bag of the package's own BagWriter.
"""

from dataclasses import dataclass, field
from pathlib import Path

from fault_tolerant_planner.recording import BagWriter, get_message_definition
import numpy as np

T0_NS = 1_750_000_000_000_000_000
JOINTS = ('shoulder_pan', 'shoulder_lift', 'elbow', 'wrist_1')
PERIOD_S = 0.05
STATE_OFFSETS_S = (0.002, 0.012, 0.022, 0.032, 0.042)
RECEIVE_DELAY_NS = 1_000_000
TICKS = 160
# (locked column, lock message time s, switch tick, step of the healthy joints rad/s)
LOCKS = ((1, 3.02, 61, np.array([0.012, 0.0, -0.009, 0.006])),
         (3, 5.52, 112, np.array([-0.008, 0.0, 0.011, 0.0])))
COMMAND_TOPICS = {'joint_state': ('joint_commands', 'sensor_msgs/msg/JointState'),
                  'array': ('forward_velocity_controller/commands',
                            'std_msgs/msg/Float64MultiArray'),
                  'trajectory': ('joint_trajectory_controller/joint_trajectory',
                                 'trajectory_msgs/msg/JointTrajectory')}
STRING = 'std_msgs/msg/String'
JOINT_STATE = 'sensor_msgs/msg/JointState'
TIME_REFERENCE = 'sensor_msgs/msg/TimeReference'


@dataclass
class Run:
    """
    The records of a run and what the review must find in them.

    :ivar records: (log time ns, topic, type name, message dict), in log-time order.
    :ivar commanded: per lock, the switch command minus the one before, rad/s.
    :ivar measured: per lock, the state velocity after the switch minus the last one before
        the lock message, rad/s.
    :ivar switch_ticks: per lock, the tick of the switch command.
    :ivar lock_times_s: per lock, the log time of the message from the first command, s.
    """

    records: list = field(default_factory=list)
    commanded: list = field(default_factory=list)
    measured: list = field(default_factory=list)
    switch_ticks: list = field(default_factory=list)
    lock_times_s: list = field(default_factory=list)


def _time(t_ns: int) -> dict:
    return {'sec': t_ns // 1_000_000_000, 'nanosec': t_ns % 1_000_000_000}


def _header(t_ns: int) -> dict:
    return {'stamp': _time(t_ns), 'frame_id': ''}


def commanded_velocity() -> np.ndarray:
    """Commanded velocities of every tick, shape (TICKS, 4), rad/s."""
    t = np.arange(TICKS) * PERIOD_S
    velocity = np.stack([0.02 * (j + 1) * np.cos(0.3 * t + j) for j in range(len(JOINTS))],
                        axis=1)
    for column, _, switch, step in LOCKS:
        velocity[switch:] += step
        velocity[switch:, column] = 0.0
    return velocity


def two_lock_run(commands: str = 'joint_state', namespace: str = '/robot1',
                 seed: int = 7, first_tick: int = 0, task_time: bool = False,
                 noise_std: float = 0.0) -> Run:
    """
    Make the records of the run (see the module).

    ``commands`` is a key of COMMAND_TOPICS or ``none``. Ticks before ``first_tick`` are not
    recorded (a recording that started late);
    ``task_time`` adds the planner's ``planner/task_time`` for every recorded command;
    ``noise_std`` (rad/s) adds Gaussian noise to the measured velocities (not to
    ``Run.measured``).
    """
    rng = np.random.default_rng(seed)
    velocity = commanded_velocity()
    position = np.zeros(len(JOINTS))
    run = Run()
    lock_ns = [T0_NS + int(round(t * 1e9)) for _, t, _, _ in LOCKS]

    def shuffled():
        return list(rng.permutation(len(JOINTS)))

    def add(log_ns, topic, type_name, message):
        if log_ns >= T0_NS + int(round(first_tick * PERIOD_S * 1e9)):
            run.records.append((log_ns, f'{namespace}/{topic}', type_name, message))

    for k in range(TICKS):
        t_ns = T0_NS + int(round(k * PERIOD_S * 1e9))
        v = velocity[k]
        order = shuffled()
        if commands == 'joint_state':
            add(t_ns + RECEIVE_DELAY_NS, COMMAND_TOPICS[commands][0], JOINT_STATE, {
                'header': _header(t_ns), 'name': [JOINTS[i] for i in order],
                'position': [float(position[i] + v[i] * PERIOD_S) for i in order],
                'velocity': [float(v[i]) for i in order], 'effort': []})
        elif commands == 'array':
            add(t_ns + RECEIVE_DELAY_NS, COMMAND_TOPICS[commands][0], COMMAND_TOPICS[commands][1],
                {'layout': {'dim': [], 'data_offset': 0}, 'data': [float(x) for x in v]})
        elif commands == 'trajectory':
            add(t_ns + RECEIVE_DELAY_NS, COMMAND_TOPICS[commands][0], COMMAND_TOPICS[commands][1],
                {'header': _header(t_ns), 'joint_names': [JOINTS[i] for i in order],
                 'points': [{'positions': [float(position[i] + v[i] * PERIOD_S) for i in order],
                             'velocities': [float(v[i]) for i in order],
                             'accelerations': [], 'effort': [],
                             'time_from_start': {'sec': 0, 'nanosec': 50_000_000}}]})
        if task_time:
            add(t_ns + RECEIVE_DELAY_NS, 'planner/task_time', TIME_REFERENCE, {
                'header': _header(t_ns), 'time_ref': _time(int(round(k * PERIOD_S * 1e9))),
                'source': 'nominal'})
        for offset in STATE_OFFSETS_S:
            state_ns = t_ns + int(round(offset * 1e9))
            measured = v.copy()
            for (column, _, _, _), locked_ns in zip(LOCKS, lock_ns):
                if state_ns + RECEIVE_DELAY_NS > locked_ns:
                    measured[column] = 0.0
            position = position + measured * 0.01
            if noise_std > 0:
                _note_measured(run, state_ns + RECEIVE_DELAY_NS, measured, lock_ns, k)
                measured = measured + rng.normal(0.0, noise_std, measured.shape)
            order = shuffled()
            add(state_ns + RECEIVE_DELAY_NS, 'joint_states', JOINT_STATE, {
                'header': _header(state_ns), 'name': [JOINTS[i] for i in order],
                'position': [float(position[i]) for i in order],
                'velocity': [float(measured[i]) for i in order], 'effort': []})
            if noise_std == 0:
                _note_measured(run, state_ns + RECEIVE_DELAY_NS, measured, lock_ns, k)
    for (column, t, switch, _), locked_ns in zip(LOCKS, lock_ns):
        add(locked_ns, 'fault/joint_lock', STRING, {'data': JOINTS[column]})
        run.commanded.append(velocity[switch] - velocity[switch - 1])
        run.switch_ticks.append(switch)
        run.lock_times_s.append(t - first_tick * PERIOD_S)
    run.records.sort(key=lambda r: r[0])
    return run


def _note_measured(run: Run, log_ns: int, measured: np.ndarray, lock_ns: list[int],
                   tick: int) -> None:
    """Keep the last state before each lock message and the first of its switch tick."""
    state = getattr(run, '_states', None)
    if state is None:
        state = run._states = {'before': [None] * len(LOCKS), 'after': [None] * len(LOCKS)}
    for i, ((_, _, switch, _), locked_ns) in enumerate(zip(LOCKS, lock_ns)):
        if log_ns <= locked_ns:
            state['before'][i] = measured
        if tick == switch and state['after'][i] is None:
            state['after'][i] = measured
            run.measured.append(measured - state['before'][i])


# --- Writers ------------------------------------------------------------------------------


def write_mcap_ros2(path: Path, run: Run, *, chunk_size: int = 16_384) -> Path:
    """Write the records as one MCAP file with mcap-ros2-support (zstd chunks)."""
    from mcap_ros2.writer import Writer
    with open(path, 'wb') as stream:
        writer = Writer(stream, chunk_size=chunk_size)
        schemas = {}
        for log_ns, topic, type_name, message in run.records:
            if type_name not in schemas:
                schemas[type_name] = writer.register_msgdef(
                    type_name, get_message_definition(type_name).text)
            writer.write_message(topic, schemas[type_name], message, log_time=log_ns,
                                 publish_time=log_ns)
        writer.finish()
    return path


def _typestore():
    from rosbags.typesys import get_typestore, Stores
    return get_typestore(Stores.ROS2_JAZZY)


def _rosbags_message(store, type_name: str, values: dict):
    """Build a rosbags message of ``type_name`` from a dict in mcap-ros2's form."""
    from rosbags.typesys.store import Nodetype
    _, fields = store.fielddefs[type_name]
    kwargs = {}
    for name, (kind, detail) in fields:
        value = values.get(name)
        if kind == Nodetype.NAME:
            kwargs[name] = _rosbags_message(store, detail, value or {})
        elif kind == Nodetype.BASE:
            kwargs[name] = value if value is not None else ('' if detail[0] == 'string' else 0)
        else:
            (inner_kind, inner), _ = detail
            items = value or []
            if inner_kind == Nodetype.NAME:
                kwargs[name] = [_rosbags_message(store, inner, v) for v in items]
            elif inner[0] == 'string':
                kwargs[name] = list(items)
            else:
                kwargs[name] = np.array(items, dtype=np.dtype(inner[0]))
    return store.types[type_name](**kwargs)


def cdr_bytes(store, type_name: str, values: dict) -> bytes:
    """CDR serialization of a message dict (rosbags' serializer)."""
    return bytes(store.serialize_cdr(_rosbags_message(store, type_name, values), type_name))


def write_rosbags(folder: Path, run: Run) -> Path:
    """Write the records as a rosbag2 folder with rosbags (MCAP storage), no metadata.yaml."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    store = _typestore()
    with Writer(folder, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connections = {}
        for log_ns, topic, type_name, message in run.records:
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, type_name, typestore=store)
            writer.write(connections[topic], log_ns, cdr_bytes(store, type_name, message))
    (folder / 'metadata.yaml').unlink()
    return folder


def write_bag_writer(folder: Path, run: Run) -> Path:
    """Write the records as a bag of the package's BagWriter."""
    store = _typestore()
    with BagWriter(folder) as writer:
        for log_ns, topic, type_name, message in run.records:
            writer.add_topic(topic, type_name)
            writer.write_message(topic, cdr_bytes(store, type_name, message), log_time_ns=log_ns)
    return folder
