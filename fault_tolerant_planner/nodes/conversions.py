"""Message <-> ndarray conversions, in one place; joints are matched by name, never by index."""

import math

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from fault_tolerant_planner.core.errors import PlannerError
from geometry_msgs.msg import PointStamped
import numpy as np
from sensor_msgs.msg import JointState, TimeReference


class MessageError(PlannerError, ValueError):
    """A message cannot be used; the text says why."""


def joint_positions(msg: JointState, joint_names: tuple[str, ...], *,
                    need_velocity: bool = False) -> tuple[np.ndarray, np.ndarray | None]:
    """
    Positions (rad) and, if present, velocities (rad/s) of ``joint_names`` from ``msg``.

    :return: arrays of shape (n,) in the order of ``joint_names``; velocities None if absent.
    :raises MessageError: missing, unknown or duplicate names, wrong lengths, non-finite values.
    """
    names = list(msg.name)
    if len(set(names)) != len(names):
        raise MessageError(f'duplicate joint names {names}')
    if len(msg.position) != len(names):
        raise MessageError(f'{len(names)} names but {len(msg.position)} positions')
    if len(msg.velocity) not in (0, len(names)):
        raise MessageError(f'{len(names)} names but {len(msg.velocity)} velocities')
    if need_velocity and len(msg.velocity) == 0:
        raise MessageError('no velocities')
    unknown = sorted(set(names) - set(joint_names))
    if unknown:
        raise MessageError(f'unknown joints {unknown}')
    missing = [j for j in joint_names if j not in names]
    if missing:
        raise MessageError(f'missing joints {missing}')
    index = [names.index(j) for j in joint_names]
    position = np.array([msg.position[i] for i in index], dtype=float)
    velocity = (np.array([msg.velocity[i] for i in index], dtype=float)
                if len(msg.velocity) else None)
    finite_velocity = velocity is None or bool(np.all(np.isfinite(velocity)))
    if not np.all(np.isfinite(position)) or not finite_velocity:
        raise MessageError('non-finite position or velocity')
    return position, velocity


def joint_state(joint_names: tuple[str, ...], position: np.ndarray, velocity: np.ndarray,
                stamp: Time) -> JointState:
    """Build a JointState with the given positions (rad) and velocities (rad/s)."""
    msg = JointState()
    msg.header.stamp = stamp
    msg.name = list(joint_names)
    msg.position = [float(v) for v in position]
    msg.velocity = [float(v) for v in velocity]
    return msg


def point_stamped(point: np.ndarray, stamp: Time, frame_id: str) -> PointStamped:
    """Build a PointStamped of a position in m."""
    msg = PointStamped()
    msg.header.stamp, msg.header.frame_id = stamp, frame_id
    msg.point.x, msg.point.y, msg.point.z = (float(v) for v in point)
    return msg


def task_time(stamp: Time, time_s: float, mode: str) -> TimeReference:
    """Build the task time of a tick (s from the start), stamped like the tick's command."""
    msg = TimeReference()
    msg.header.stamp = stamp
    nanoseconds = round(max(time_s, 0.0) * 1e9)
    msg.time_ref.sec, msg.time_ref.nanosec = divmod(nanoseconds, 10**9)
    msg.source = str(mode)
    return msg


def status(name: str, hardware_id: str, level: bytes, message: str,
           values: dict) -> DiagnosticStatus:
    """Build a DiagnosticStatus; values become text (floats exactly, arrays as lists)."""
    msg = DiagnosticStatus(level=level, name=name, message=message, hardware_id=hardware_id)
    msg.values = [KeyValue(key=str(k), value=_text(v)) for k, v in values.items()]
    return msg


def diagnostics(stamp: Time, name: str, hardware_id: str, level: bytes, message: str,
                values: dict) -> DiagnosticArray:
    """Build a one-status DiagnosticArray; level is DiagnosticStatus.OK/WARN/ERROR/STALE."""
    status_msg = status(name, hardware_id, level, message, values)
    array = DiagnosticArray()
    array.header.stamp = stamp
    array.status = [status_msg]
    return array


def _text(value: object) -> str:
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else str(value)
    if isinstance(value, (list, tuple, np.ndarray)):
        return '[' + ', '.join(_text(float(v)) if isinstance(v, (float, np.floating)) else
                               str(v) for v in value) + ']'
    return str(value)
