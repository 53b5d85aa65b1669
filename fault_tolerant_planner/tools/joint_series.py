"""
Joint topics of a log as arrays: measured states and commands of three message types.

Commands can be ``sensor_msgs/JointState`` (joints by name), ``trajectory_msgs/JointTrajectory``
(joints by name, its first point) or ``std_msgs/Float64MultiArray`` (ros2_control's
``forward_command_controller``: one value per joint, in an order given from outside). Every one
becomes a :class:`JointSeries` with the columns of one joint list.
"""

from dataclasses import dataclass

from fault_tolerant_planner.tools.log_reader import LoggedMessage, stamp_ns
import numpy as np

JOINT_STATE = 'sensor_msgs/msg/JointState'
JOINT_TRAJECTORY = 'trajectory_msgs/msg/JointTrajectory'
FLOAT64_ARRAY = 'std_msgs/msg/Float64MultiArray'
COMMAND_TYPES = (JOINT_STATE, JOINT_TRAJECTORY, FLOAT64_ARRAY)
INTERFACES = ('velocity', 'position')   # what a Float64MultiArray command carries
SAME_CLOCK_S = 1.0   # header stamps within this of the log times are on the log's clock


@dataclass(frozen=True)
class JointSeries:
    """
    A joint topic as arrays, columns in the order of ``names``.

    :ivar time_ns: header stamps or log times (see :func:`use_stamps`), shape (K,), int ns.
    :ivar log_time_ns: receive times, shape (K,), int ns.
    :ivar position: shape (K, n), rad (NaN where a message lacks the joint).
    :ivar velocity: shape (K, n), rad/s (NaN where a message has no velocities).
    :ivar stamps: stamps of the messages (the recorded header stamps, int ns, 0 without
        header), shape (K,), used to match messages of other topics to these.
    """

    topic: str
    names: tuple[str, ...]
    time_ns: np.ndarray
    log_time_ns: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    stamps: np.ndarray


def _stamp_or_zero(message: object) -> int:
    header = getattr(message, 'header', None)
    return stamp_ns(message) if header is not None else 0


def use_stamps(messages: list[LoggedMessage]) -> bool:
    """Header stamps if every message has one, set and on the clock of the log times."""
    if not messages or any(getattr(m.message, 'header', None) is None for m in messages):
        return False
    stamps = np.array([stamp_ns(m.message) for m in messages])
    logs = np.array([m.log_time_ns for m in messages])
    return bool(np.all(stamps > 0) and np.median(np.abs(logs - stamps)) * 1e-9 < SAME_CLOCK_S)


def _named_rows(names: list[str], positions, velocities, joints: tuple[str, ...],
                position: np.ndarray, velocity: np.ndarray, row: int) -> None:
    """Fill one row of ``position`` and ``velocity`` from values listed by joint name."""
    for col, joint in enumerate(joints):
        if joint not in names:
            continue
        k = names.index(joint)
        if len(positions) == len(names):
            position[row, col] = positions[k]
        if len(velocities) == len(names):
            velocity[row, col] = velocities[k]


def joint_series(messages: list[LoggedMessage], topic: str, type_name: str,
                 joints: tuple[str, ...], stamped: bool, *,
                 array_joints: tuple[str, ...] | None = None,
                 interface: str = 'velocity', order_from: str = '--joints') -> JointSeries:
    """
    Arrays of a joint topic with the columns of ``joints``.

    JointState and JointTrajectory rows are matched by name (a trajectory by its first
    point); a Float64MultiArray's values are those of ``array_joints`` in that order,
    ``interface`` says whether they are velocities (rad/s) or positions (rad), ``order_from``
    where that order came from (for the error message). Rows are
    sorted by time: header stamps if ``stamped`` and the type has a header, else log times.

    :raises ValueError: a Float64MultiArray without ``array_joints``, or of another length.
    """
    position = np.full((len(messages), len(joints)), np.nan)
    velocity = np.full_like(position, np.nan)
    for row, logged in enumerate(messages):
        msg = logged.message
        if type_name == JOINT_STATE:
            _named_rows(list(msg.name), msg.position, msg.velocity, joints, position,
                        velocity, row)
        elif type_name == JOINT_TRAJECTORY:
            if len(msg.points):
                point = msg.points[0]
                _named_rows(list(msg.joint_names), point.positions, point.velocities, joints,
                            position, velocity, row)
        elif type_name == FLOAT64_ARRAY:
            if array_joints is None or len(msg.data) != len(array_joints):
                have = 0 if array_joints is None else len(array_joints)
                raise ValueError(
                    f'{topic}: a Float64MultiArray of {len(msg.data)} values, but {have} '
                    f'joints in the order from {order_from}: give its joint order with '
                    '--joints J1,J2,...')
            target = velocity if interface == 'velocity' else position
            _named_rows(list(array_joints), msg.data, msg.data, joints, target, target, row)
        else:
            raise ValueError(f'{topic}: type {type_name} is not a joint topic type '
                             f'({", ".join(COMMAND_TYPES)})')
    log_times = np.array([m.log_time_ns for m in messages], dtype=np.int64)
    stamps = np.array([_stamp_or_zero(m.message) for m in messages], dtype=np.int64)
    times = stamps if stamped and type_name != FLOAT64_ARRAY else log_times
    order = np.argsort(times, kind='stable')
    return JointSeries(topic, joints, times[order], log_times[order], position[order],
                       velocity[order], stamps[order])


def has_velocities(series: JointSeries) -> bool:
    """Tell whether some velocity of the series is a number."""
    return bool(np.isfinite(series.velocity).any())


def differentiate(series: JointSeries) -> JointSeries:
    """Return the series with velocities from position differences (v_0 = v_1), rad/s."""
    dt = np.diff(series.time_ns) * 1e-9
    rates = np.diff(series.position, axis=0) / np.where(dt > 0, dt, np.nan)[:, None]
    velocity = np.vstack([rates[:1], rates]) if len(rates) else series.velocity
    return JointSeries(series.topic, series.names, series.time_ns, series.log_time_ns,
                       series.position, velocity, series.stamps)
