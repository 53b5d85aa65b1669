"""
Goals for the planner node: messages to goals, the planning parameters, the plan function.

``planner/goal`` (``geometry_msgs/PointStamped``) is one target tip position; ``planner/path``
(``nav_msgs/Path``) is waypoints visited in order along straight segments, of which only the
positions count: the orientations of the poses are ignored (the task is the tip position,
r = 3). Both must be in the planner's ``frame_id`` (the arm's base frame): a goal in another
frame is rejected naming both frames (no transform is looked up). The goal is planned with
:func:`~fault_tolerant_planner.core.goal_planning.plan_goal` from the measured configuration,
timed by ``max_tip_speed``/``max_tip_accel``, with c(t) for an unexpected lock of
``lock_candidates``.
"""

from collections.abc import Callable
from dataclasses import dataclass

from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.errors import ConfigError, PlannerError
from fault_tolerant_planner.core.goal_planning import ALL_HEALTHY, GoalPlan, plan_goal
from fault_tolerant_planner.core.task_sequence import GoalRequest, TaskSequencer
from geometry_msgs.msg import PointStamped
from nav_msgs.msg import Path
import numpy as np
from rcl_interfaces.msg import ParameterDescriptor

ANY = 'any'
"""``lock_candidates`` value: c(t) for a lock of any healthy joint."""


class GoalError(PlannerError, ValueError):
    """A goal message cannot be planned; the text says why."""


@dataclass(frozen=True)
class GoalSettings:
    """
    How goals are planned (the node's parameters).

    :ivar max_tip_speed: v of the segment timing, m/s.
    :ivar max_tip_accel: a of the segment timing, m/s^2.
    :ivar lock_candidates: joint names, or ``('any',)``.
    """

    max_tip_speed: float
    max_tip_accel: float
    lock_candidates: tuple[str, ...]

    def candidates(self, model: ArmModel) -> list[int] | str:
        """
        Return the candidate joints' indices in ``model``, or ``'all'`` for ``any``.

        :raises ConfigError: a name that is no joint of the arm.
        """
        if self.lock_candidates == (ANY,):
            return ALL_HEALTHY
        unknown = [n for n in self.lock_candidates if n not in model.joint_names]
        if unknown:
            raise ConfigError('parameter lock_candidates', f'unknown joints {unknown} (the '
                              f'arm has {", ".join(model.joint_names)})')
        return [model.joint_names.index(n) for n in self.lock_candidates]


def declare_goal_parameters(node, default_candidate: str) -> GoalSettings:
    """
    Declare ``max_tip_speed``, ``max_tip_accel`` and ``lock_candidates`` on ``node``.

    :param node: a :class:`~fault_tolerant_planner.nodes.node_support.PackageNode`.
    :param default_candidate: the default of ``lock_candidates`` (the scenario's lock joint).
    :raises ConfigError: a value out of range, or ``lock_candidates`` neither a name, a list
        of names nor ``any``.
    """
    speed = node.declare_checked('max_tip_speed', 0.3, 'Tip speed v that times the path of a '
                                 'goal (trapezoidal profile per segment), m/s',
                                 floating_range=(0.001, 10.0))
    accel = node.declare_checked('max_tip_accel', 0.15, 'Tip acceleration a that times the '
                                 'path of a goal, m/s^2', floating_range=(0.001, 100.0))
    descriptor = ParameterDescriptor(
        description=('Joints whose unexpected lock the c(t) of a goal is made for: a joint '
                     f"name, a list of names, or '{ANY}' (every healthy joint); locked ones "
                     'are skipped'),
        read_only=True, dynamic_typing=True,
        additional_constraints="a joint name, a list of joint names, or 'any'")
    value = node.declare_parameter('lock_candidates', default_candidate, descriptor).value
    return GoalSettings(float(speed), float(accel), parse_candidates(value))


def parse_candidates(value) -> tuple[str, ...]:
    """
    Return ``lock_candidates`` as a tuple of joint names (or ``('any',)``).

    A string may list names separated by commas.

    :raises ConfigError: not a non-empty name, list of names, or ``any``.
    """
    if isinstance(value, str):
        names = [n.strip() for n in value.split(',')]
    elif isinstance(value, (list, tuple)) and all(isinstance(n, str) for n in value):
        names = [n.strip() for n in value]
    else:
        raise ConfigError('parameter lock_candidates', 'must be a joint name, a list of '
                          f"names or '{ANY}', got {value!r}")
    if not names or not all(names) or (ANY in names and len(names) > 1):
        raise ConfigError('parameter lock_candidates', 'must be a joint name, a list of '
                          f"names or '{ANY}' alone, got {value!r}")
    return tuple(names)


def goal_of_point(msg: PointStamped, frame_id: str) -> GoalRequest:
    """
    Return the goal of a ``planner/goal`` message.

    :raises GoalError: another frame than ``frame_id``, or a non-finite point.
    """
    _check_frame(msg.header.frame_id, frame_id, 'goal')
    point = np.array([[msg.point.x, msg.point.y, msg.point.z]], dtype=float)
    if not np.all(np.isfinite(point)):
        raise GoalError(f'goal rejected: non-finite point {point[0].tolist()}')
    return GoalRequest(point, 'point')


def goal_of_path(msg: Path, frame_id: str) -> GoalRequest:
    """
    Return the goal of a ``planner/path`` message: its positions in order.

    The orientations are ignored. A pose whose own frame is empty is in the path's frame.

    :raises GoalError: no pose, a frame other than ``frame_id``, a non-finite position.
    """
    if not msg.poses:
        raise GoalError('path rejected: no poses')
    _check_frame(msg.header.frame_id, frame_id, 'path')
    for i, pose in enumerate(msg.poses):
        if pose.header.frame_id:
            _check_frame(pose.header.frame_id, frame_id, f'path (pose {i + 1})')
    points = np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z]
                       for p in msg.poses], dtype=float)
    if not np.all(np.isfinite(points)):
        raise GoalError('path rejected: non-finite positions')
    return GoalRequest(points, 'path')


def _check_frame(frame: str, frame_id: str, what: str) -> None:
    if frame != frame_id:
        raise GoalError(f"{what} rejected: frame '{frame}' is not the planner's frame "
                        f"'{frame_id}' (goals are tip positions in the arm's base frame; "
                        'no transform is looked up)')


def goal_planner(model: ArmModel, settings: GoalSettings, *, dt: float,
                 threshold: np.ndarray) -> Callable[[np.ndarray, np.ndarray, tuple], GoalPlan]:
    """
    Return ``plan(q, points, locked)`` for :class:`~task_sequence.TaskSequencer`.

    :param model: the full arm.  :param dt: control interval, s.
    :param threshold: l of eq. (26), shape (3,), m.
    :raises ConfigError: ``lock_candidates`` names a joint the arm does not have.
    """
    candidates = settings.candidates(model)
    threshold = np.asarray(threshold, dtype=float)

    def plan(q: np.ndarray, points: np.ndarray, locked: tuple) -> GoalPlan:
        return plan_goal(model, q, points, locked=locked, lock_candidates=candidates, dt=dt,
                         threshold=threshold, max_tip_speed=settings.max_tip_speed,
                         max_tip_accel=settings.max_tip_accel)
    return plan


def goal_values(sequencer: TaskSequencer | None, settings: GoalSettings,
                rejection: str) -> dict:
    """
    Return the status values of the goal: its plan (c(t) method, expected reduction), latency.

    :param rejection: the last goal message rejected before planning, or ``''``.
    """
    values = {'lock_candidates': ','.join(settings.lock_candidates)}
    if rejection:
        values['goal_rejected'] = rejection
    if sequencer is None or sequencer.goal is None:
        return values
    values['goal'] = sequencer.goal.label()
    plan = sequencer.plan
    if plan is not None:
        names = sequencer.model.joint_names
        values.update({'method': str(plan.method),
                       'expected_reduction': plan.expected_reduction,
                       'planning_time_s': plan.planning_time,
                       'plan_reason': plan.reason,
                       'covered_locks': [names[k] for k in plan.candidates],
                       'planned_locked': [names[k] for k in plan.locked]})
        if plan.path is not None:
            values['goal_duration_s'] = plan.path.duration
    if sequencer.latency_s is not None:
        values['goal_latency_s'] = sequencer.latency_s
    return values
