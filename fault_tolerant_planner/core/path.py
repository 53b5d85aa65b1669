"""
Straight-line task-space path with a trapezoidal speed profile and parabolic blends.

The path length L is covered in the task time T; the speed ramps up with constant acceleration
over the blend time t_a, cruises at v = L / (T - t_a) and ramps down over the last t_a:

    s(t) = a t^2 / 2                      0 <= t < t_a,       a = v / t_a
         = a t_a^2 / 2 + v (t - t_a)      t_a <= t <= T - t_a
         = L - a (T - t)^2 / 2            T - t_a < t <= T

Section 4.2 of the paper uses T = 20 s, t_a = 5 s; Section 4.3 T = 12 s, t_a = 2 s; both
Delta t = 0.05 s.
"""

from dataclasses import dataclass

from fault_tolerant_planner.core.errors import ConfigError
import numpy as np


@dataclass(frozen=True)
class TaskPath:
    """
    A sampled task-space path; step s is at time t_s = s * dt, s = 0..N.

    :ivar times: t_s, shape (N + 1,), s.
    :ivar position: desired end-effector position x_d(t_s), shape (N + 1, 3), m.
    :ivar velocity: desired velocity xd_d(t_s), shape (N + 1, 3), m/s; zero at s = 0 and N.
    :ivar dt: control interval, s.
    :ivar start: x_d(0), shape (3,), m.  :ivar target: x_d(T), shape (3,), m.
    :ivar blend: blend time t_a, s.
    """

    times: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    dt: float
    start: np.ndarray
    target: np.ndarray
    blend: float

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """
        Desired position (m) and velocity (m/s) at any time t (s), shape (3,) each.

        Before 0 the path is at its start, after T at its target, at rest.
        """
        delta = self.target - self.start
        length = float(np.linalg.norm(delta))
        direction = delta / length if length > 0 else np.zeros(3)
        s, sd = trapezoidal_profile(np.array(t), length, self.duration, self.blend)
        moving = 0.0 <= t <= self.duration
        return self.start + float(s) * direction, float(sd) * direction * moving

    @property
    def n_steps(self) -> int:
        """Return the number of control intervals N = T / dt."""
        return len(self.times) - 1

    @property
    def duration(self) -> float:
        """Task time T, s."""
        return float(self.times[-1])


def trapezoidal_profile(t: np.ndarray, length: float, duration: float, blend: float
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Arc length s(t) (m) and speed ds/dt (m/s) of the trapezoidal profile at times t (s)."""
    t = np.clip(np.asarray(t, dtype=float), 0.0, duration)
    speed = length / (duration - blend)
    accel = speed / blend
    rising, falling = t < blend, t > duration - blend
    s = np.where(rising, 0.5 * accel * t**2,
                 np.where(falling, length - 0.5 * accel * (duration - t)**2,
                          0.5 * accel * blend**2 + speed * (t - blend)))
    sd = np.where(rising, accel * t, np.where(falling, accel * (duration - t), speed))
    return s, sd


def straight_line_path(start: np.ndarray, target: np.ndarray, *, duration: float,
                       blend: float, dt: float) -> TaskPath:
    """
    Sample the straight line from ``start`` to ``target`` (shape (3,), m).

    :param duration: task time T, s; must be a whole number of control intervals.
    :param blend: blend (acceleration) time t_a, s, 0 < t_a <= T / 2.
    :param dt: control interval Delta t, s.
    :raises ConfigError: a timing value is out of range.
    """
    if not dt > 0:
        raise ConfigError('control_interval', f'must be > 0 s, got {dt}')
    if not duration > 0:
        raise ConfigError('duration', f'must be > 0 s, got {duration}')
    if not 0 < blend <= duration / 2:
        raise ConfigError('blend_time', f'must be in (0, T/2] = (0, {duration / 2}] s, '
                          f'got {blend}')
    steps = duration / dt
    if abs(steps - round(steps)) > 1e-9 * max(1.0, steps):
        raise ConfigError('duration', f'{duration} s is not a whole number of {dt} s intervals')
    start, target = np.asarray(start, dtype=float), np.asarray(target, dtype=float)
    delta = target - start
    length = float(np.linalg.norm(delta))
    direction = delta / length if length > 0 else np.zeros(3)
    times = np.arange(int(round(steps)) + 1) * dt
    s, sd = trapezoidal_profile(times, length, duration, blend)
    return TaskPath(times=times, position=start + s[:, None] * direction,
                    velocity=sd[:, None] * direction, dt=float(dt), start=start,
                    target=target, blend=float(blend))
