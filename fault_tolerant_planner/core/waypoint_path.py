"""
Task paths from a goal: one target or waypoints, straight segments, the paper's profile each.

Each segment is covered with the trapezoidal profile of :mod:`path` (parabolic blends, the arm
at rest at both ends of the segment), so a path through waypoints stops at each of them; the
orientation of the tip is not part of the task (position only, r = 3). Timing per segment,
from its length L and the tip limits v (speed, m/s) and a (acceleration, m/s^2):

    L >= v^2 / a:   t_a = v / a,            T = L / v + v / a     (trapezoid)
    L <  v^2 / a:   t_a = sqrt(L / a),      T = 2 t_a            (triangle, peak speed < v)

then T is rounded up to a whole number of control intervals, keeping t_a (so the speed and
the acceleration only drop). With a given total duration the time-optimal segment times are
scaled to it (each keeps its t_a / T) and rounded to whole intervals summing to it.

A single segment is the plain :class:`path.TaskPath` of :func:`path.straight_line_path`; several
make a :class:`WaypointPath`, a TaskPath whose :meth:`WaypointPath.at` follows the segments.
"""

from dataclasses import dataclass

from fault_tolerant_planner.core.errors import ConfigError
from fault_tolerant_planner.core.path import straight_line_path, TaskPath, trapezoidal_profile
import numpy as np


@dataclass(frozen=True)
class WaypointPath(TaskPath):
    """
    A task path of straight segments, each with its own trapezoidal profile.

    ``start`` is the first point, ``target`` the last; ``blend`` is the first segment's.

    :ivar points: the corner points, shape (M + 1, 3), m (start, waypoints).
    :ivar segment_times: the time each segment starts and the end, shape (M + 1,), s.
    :ivar segment_blends: t_a of each segment, shape (M,), s.
    """

    points: np.ndarray = None
    segment_times: np.ndarray = None
    segment_blends: np.ndarray = None

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """
        Return the desired position (m) and velocity (m/s) at any time t (s), shape (3,) each.

        Before 0 the path is at its start, after T at its target, at rest.
        """
        if t <= 0.0:
            return self.points[0].copy(), np.zeros(3)
        if t >= self.duration:
            return self.points[-1].copy(), np.zeros(3)
        i = int(np.searchsorted(self.segment_times, t, side='right')) - 1
        i = min(max(i, 0), len(self.segment_blends) - 1)
        return _segment_state(self.points[i], self.points[i + 1],
                              t - self.segment_times[i],
                              self.segment_times[i + 1] - self.segment_times[i],
                              self.segment_blends[i])


def _segment_state(start: np.ndarray, end: np.ndarray, t: np.ndarray | float,
                   duration: float, blend: float) -> tuple[np.ndarray, np.ndarray]:
    """Return position (..., 3) m and velocity (..., 3) m/s on one segment at local times t."""
    delta = end - start
    length = float(np.linalg.norm(delta))
    direction = delta / length
    s, sd = trapezoidal_profile(np.asarray(t, dtype=float), length, duration, blend)
    return start + s[..., None] * direction, sd[..., None] * direction


def segment_timing(length: float, max_speed: float, max_accel: float) -> tuple[float, float]:
    """
    Return the shortest (T, t_a) of a trapezoidal profile over ``length`` m, s each.

    :param max_speed: tip speed limit v, m/s.  :param max_accel: tip acceleration limit a,
        m/s^2.
    """
    if length >= max_speed**2 / max_accel:
        blend = max_speed / max_accel
        return length / max_speed + blend, blend
    blend = float(np.sqrt(length / max_accel))
    return 2.0 * blend, blend


def goal_path(start: np.ndarray, waypoints: np.ndarray, *, dt: float,
              max_tip_speed: float | None = None, max_tip_accel: float | None = None,
              duration: float | None = None, blend: float | None = None) -> TaskPath:
    """
    Build the task path from ``start`` through ``waypoints`` in order (straight segments).

    Either the tip limits or ``duration`` (with ``blend`` for a single segment, or the tip
    limits to shape the segments) must be given.

    :param start: tip position now, shape (3,), m.
    :param waypoints: the target, shape (3,), or the points in order, shape (M, 3), m.
        Consecutive repeats are dropped.
    :param dt: control interval, s.
    :param max_tip_speed: v, m/s.  :param max_tip_accel: a, m/s^2.
    :param duration: total task time T, s (a whole number of control intervals).
    :param blend: t_a of a single segment with a given duration, s.
    :return: a :class:`path.TaskPath` (one segment) or a :class:`WaypointPath`.
    :raises ConfigError: a value out of range, no motion, or too few values to time it.
    """
    start = np.asarray(start, dtype=float)
    points = np.atleast_2d(np.asarray(waypoints, dtype=float))
    if start.shape != (3,) or not np.all(np.isfinite(start)):
        raise ConfigError('start', f'must be 3 finite numbers (m), got {start.tolist()}')
    if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
        raise ConfigError('waypoints', f'must be points of 3 coordinates (m), got shape '
                          f'{np.shape(waypoints)}')
    if not np.all(np.isfinite(points)):
        raise ConfigError('waypoints', 'must be finite numbers (m)')
    if not dt > 0:
        raise ConfigError('control_interval', f'must be > 0 s, got {dt}')
    corners = [start]
    for point in points:
        if np.linalg.norm(point - corners[-1]) > 0.0:
            corners.append(point)
    if len(corners) == 1:
        raise ConfigError('waypoints', 'every point is the current tip position: no motion')
    corners = np.array(corners)
    lengths = np.linalg.norm(np.diff(corners, axis=0), axis=1)
    for name, value in (('max_tip_speed', max_tip_speed), ('max_tip_accel', max_tip_accel),
                        ('duration', duration), ('blend', blend)):
        if value is not None and not (np.isfinite(value) and value > 0):
            raise ConfigError(name, f'must be > 0, got {value}')
    limits = max_tip_speed is not None and max_tip_accel is not None
    if len(lengths) == 1 and duration is not None and blend is not None:
        return straight_line_path(corners[0], corners[1], duration=duration, blend=blend,
                                  dt=dt)
    if not limits:
        raise ConfigError('max_tip_speed', 'give max_tip_speed and max_tip_accel, or a '
                          'duration with a blend time for a single segment')
    optimal = np.array([segment_timing(L, max_tip_speed, max_tip_accel) for L in lengths])
    times, ratios = optimal[:, 0], optimal[:, 1] / optimal[:, 0]
    if duration is None:
        steps = np.ceil(times / dt - 1e-9).astype(int)
    else:
        total = duration / dt
        if abs(total - round(total)) > 1e-9 * max(1.0, total):
            raise ConfigError('duration', f'{duration} s is not a whole number of {dt} s '
                              'intervals')
        steps = _apportion(times / times.sum() * round(total))
        if np.any(steps < 2):
            raise ConfigError('duration', f'{duration} s leaves a segment less than 2 control '
                              'intervals')
    durations = steps * dt
    blends = (np.minimum(optimal[:, 1], durations / 2) if duration is None
              else ratios * durations)
    if len(lengths) == 1:
        return straight_line_path(corners[0], corners[1], duration=float(durations[0]),
                                  blend=float(blends[0]), dt=dt)
    return _waypoint_path(corners, durations, blends, dt)


def _apportion(shares: np.ndarray) -> np.ndarray:
    """Round ``shares`` (summing to a whole number) to integers with that sum."""
    floor = np.floor(shares + 1e-9).astype(int)
    left = int(round(shares.sum())) - int(floor.sum())
    order = np.argsort(-(shares - floor), kind='stable')
    floor[order[:left]] += 1
    return floor


def _waypoint_path(corners: np.ndarray, durations: np.ndarray, blends: np.ndarray,
                   dt: float) -> WaypointPath:
    """Sample the segments at every control interval into a :class:`WaypointPath`."""
    steps = np.rint(durations / dt).astype(int)
    bounds = np.concatenate([[0], np.cumsum(steps)])
    times = np.arange(bounds[-1] + 1) * dt
    position = np.empty((len(times), 3))
    velocity = np.empty((len(times), 3))
    for i in range(len(steps)):
        rows = slice(bounds[i], bounds[i + 1] + 1)
        local = (np.arange(steps[i] + 1)) * dt
        position[rows], velocity[rows] = _segment_state(
            corners[i], corners[i + 1], local, steps[i] * dt, float(blends[i]))
    return WaypointPath(times=times, position=position, velocity=velocity, dt=float(dt),
                        start=corners[0].copy(), target=corners[-1].copy(),
                        blend=float(blends[0]), points=corners.copy(),
                        segment_times=bounds * dt, segment_blends=np.asarray(blends, float))
