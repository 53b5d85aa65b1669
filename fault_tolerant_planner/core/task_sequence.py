"""
Tasks at run time: goals planned off the control loop, executed, preempted, refused.

A :class:`TaskSequencer` owns the :class:`~online_planner.OnlinePlanner` of the task in
progress and answers every control tick with one command; it needs no ROS. Its states
(:class:`TaskState`, the words of ``planner/status``):

- ``idle``: nothing started yet: no command at all (as the planner before its start);
- ``planning``: a goal is being planned in a :class:`PlanWorker` thread; the arm is held at
  rest (zero velocity) at every tick meanwhile, so the control rate never waits for a plan;
- ``moving``: a task is followed (the first, fixed scenario task, or a planned goal);
- ``stopping``: a goal came in during a task: the motion is brought to rest within the joint
  acceleration limits (:func:`rest_ramp`), then the goal is planned from the measured
  configuration at rest;
- ``done``: the task ended; zero velocity;
- ``rejected``: the last goal cannot be reached (the reason says why); the arm stays at rest;
- ``stopped``: a lock left fewer than 3 healthy joints during a task: zero velocity, and new
  goals are refused.

A goal that arrives while another is planned or while the arm stops replaces it (the newest
wins; a plan made for a replaced goal, or for a locked set that changed since, is dropped and
the goal planned again). Later goals are planned on the reduced arm of the locked joints
(``plan(q, goal, locked)``, :func:`goal_planning.plan_goal`), and their c(t) covers a further
lock; the new :class:`OnlinePlanner` starts with the locked set, at rest (no switch, no jump).
"""

from collections.abc import Callable
from dataclasses import dataclass, field
from enum import StrEnum
import threading
import time

from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.goal_planning import GoalPlan
from fault_tolerant_planner.core.kinematics import joint_frames
from fault_tolerant_planner.core.online_planner import Command, Mode, OnlinePlanner
from fault_tolerant_planner.core.path import TaskPath
from fault_tolerant_planner.core.safe_command import TASK_DIMENSION
import numpy as np

STOPPING_MODE = 'stopping'
"""The mode word of a command of the rest ramp (not a mode of the tracking law)."""


class TaskState(StrEnum):
    """The state of the task sequence (the word reported on ``planner/status``)."""

    IDLE = 'idle'
    PLANNING = 'planning'
    MOVING = 'moving'
    STOPPING = 'stopping'
    DONE = 'done'
    REJECTED = 'rejected'
    STOPPED = 'stopped'


@dataclass(frozen=True)
class GoalRequest:
    """
    A goal as it arrived.

    :ivar points: target tip position, shape (1, 3), or waypoints in order, shape (M, 3), m,
        in the arm's base frame.
    :ivar kind: ``'point'`` or ``'path'``.
    :ivar received: monotonic time of its arrival, s.
    """

    points: np.ndarray
    kind: str = 'point'
    received: float = field(default_factory=time.monotonic)

    def label(self) -> str:
        """Return the goal in one line: the point, or the waypoints, m."""
        text = ' -> '.join('(' + ', '.join(f'{v:.4g}' for v in p) + ')' for p in self.points)
        return f'{self.kind} {text} m'


def rest_ramp(velocity: np.ndarray, acceleration_limit: np.ndarray, period_s: float
              ) -> list[np.ndarray]:
    """
    Return the commands that bring ``velocity`` to rest within the acceleration limits.

    The velocity is scaled down linearly, every joint together (the tip keeps its direction),
    over N = ceil(max_i |v_i| / (a_i dt)) ticks: v_k = v (N - k) / N, k = 1..N, so each step
    is |v_i| / N <= a_i dt (eq. 12) and the last command is zero.

    :param velocity: the last command, shape (n,), rad/s.
    :param acceleration_limit: a_i, shape (n,), rad/s^2.
    :param period_s: dt, s.
    :return: N commands, each shape (n,), rad/s (empty if already at rest).
    """
    velocity = np.asarray(velocity, dtype=float)
    ratio = np.abs(velocity) / (np.asarray(acceleration_limit, dtype=float) * period_s)
    steps = int(np.ceil(float(np.max(ratio, initial=0.0)) - 1e-9))
    return [velocity * (steps - k) / steps for k in range(1, steps + 1)]


class PlanWorker:
    """
    One background thread that plans goals, the newest first.

    :meth:`submit` replaces a job not yet started; :meth:`result` returns a finished one. The
    planning releases the GIL in its compiled kernels, so the control loop keeps its rate.
    """

    def __init__(self, plan: Callable[..., GoalPlan]) -> None:
        """Start the thread; ``plan(*args)`` is called for each job."""
        self._plan = plan
        self._condition = threading.Condition()
        self._job = None
        self._done: tuple[int, GoalPlan | Exception] | None = None
        self._closed = False
        self._thread = threading.Thread(target=self._run, name='goal-planning', daemon=True)
        self._thread.start()

    def submit(self, job_id: int, *args) -> None:
        """Plan ``args`` as job ``job_id`` (a job still waiting is dropped)."""
        with self._condition:
            self._job = (job_id, args)
            self._condition.notify()

    def result(self) -> tuple[int, GoalPlan | Exception] | None:
        """Return (job id, plan or the exception it raised) of a finished job, once, or None."""
        with self._condition:
            done, self._done = self._done, None
        return done

    def close(self) -> None:
        """Stop the thread after the job in progress."""
        with self._condition:
            self._closed = True
            self._condition.notify()
        self._thread.join(timeout=5.0)

    def _run(self) -> None:
        while True:
            with self._condition:
                while self._job is None and not self._closed:
                    self._condition.wait()
                if self._closed:
                    return
                (job_id, args), self._job = self._job, None
            try:
                outcome = self._plan(*args)
            except Exception as exc:  # noqa: B902 - handed to the control loop as a rejection
                outcome = exc
            with self._condition:
                self._done = (job_id, outcome)


class TaskSequencer:
    """The task in progress and the goals to come, tick by tick (no ROS)."""

    def __init__(self, model: ArmModel, *, period_s: float,
                 plan: Callable[[np.ndarray, np.ndarray, tuple[int, ...]], GoalPlan],
                 make_planner: Callable[[TaskPath, Callable], OnlinePlanner],
                 worker: PlanWorker | None = None) -> None:
        """
        Sequence tasks of ``model`` at one tick every ``period_s``.

        :param plan: ``plan(q, points, locked)``: a goal's plan from the full configuration q
            (rad), its points (M, 3) (m) and the locked joints (:func:`goal_planning.plan_goal`).
        :param make_planner: ``make_planner(path, c_of_t)``: the tick planner of a plan.
        :param worker: where plans run (default: a :class:`PlanWorker` of ``plan``).
        """
        self.model, self.period_s = model, float(period_s)
        self.make_planner = make_planner
        self.worker = worker or PlanWorker(plan)
        self.state, self.reason = TaskState.IDLE, ''
        self.planner: OnlinePlanner | None = None
        self.task_name = ''
        self.goal: GoalRequest | None = None
        self.plan: GoalPlan | None = None
        self.latency_s: float | None = None
        """From the goal's arrival to the first command of its task (tick 0), s."""
        self.locked: tuple[int, ...] = ()
        self.tick = 0
        self._job = 0
        self._job_locked: tuple[int, ...] = ()
        self._ramp: list[np.ndarray] = []
        self._previous = np.zeros(model.n_joints)
        self._latency_pending = False

    def start(self, planner: OnlinePlanner, name: str) -> None:
        """Follow ``planner``'s task (the fixed first task) from the next tick."""
        planner.set_locked(self.locked)
        self.planner, self.task_name, self.tick = planner, name, 0
        self._set(TaskState.MOVING, f'{name} started')

    def _set(self, state: TaskState, reason: str) -> None:
        self.state, self.reason = state, reason

    @property
    def healthy(self) -> int:
        """Return the number of healthy joints."""
        return self.model.n_joints - len(self.locked)

    def submit(self, goal: GoalRequest, q: np.ndarray | None) -> bool:
        """
        Take a goal: plan it now, or after the motion in progress has come to rest.

        :param q: the measured configuration, shape (n,), rad (None: none yet).
        :return: False if it is refused at once (the state says why), else True.
        """
        self.goal, self.plan, self.latency_s = goal, None, None
        if self.healthy < TASK_DIMENSION:
            names = [self.model.joint_names[k] for k in range(self.model.n_joints)
                     if k not in self.locked]
            self._set(TaskState.REJECTED, f'goal refused: {self.healthy} healthy joints left '
                      f'({", ".join(names) or "none"}); a 3-D position needs at least '
                      f'{TASK_DIMENSION}')
            return False
        if q is None:
            self._set(TaskState.REJECTED, 'goal refused: no joint state yet')
            return False
        if self.state == TaskState.MOVING:
            self._ramp = rest_ramp(self._previous, self.model.acceleration_limit,
                                   self.period_s)
            self._set(TaskState.STOPPING, f'{goal.label()}: coming to rest first '
                      f'({len(self._ramp)} ticks) to preempt {self.task_name}')
        elif self.state != TaskState.STOPPING:
            self._plan_now(q)
        return True

    def warm_up(self, q: np.ndarray, points: np.ndarray) -> None:
        """
        Plan a goal once in the worker and drop the plan (job 0, never current).

        The first plan of a process pays for lazy imports and first calls beyond the compiled
        kernels' own warm-up; this moves that cost to the node's start.
        """
        self.worker.submit(0, np.array(q, dtype=float), np.atleast_2d(points), ())

    def reject(self, reason: str) -> bool:
        """
        Note a goal refused before planning (a bad message); True if the state changed.

        At rest the state becomes ``rejected``; a motion or a plan in progress goes on.
        """
        if self.state in (TaskState.MOVING, TaskState.PLANNING, TaskState.STOPPING):
            return False
        self._set(TaskState.REJECTED, reason)
        return True

    @property
    def active(self) -> bool:
        """Return True while a task moves, stops or is planned."""
        return self.state in (TaskState.MOVING, TaskState.PLANNING, TaskState.STOPPING)

    def _plan_now(self, q: np.ndarray) -> None:
        self._job += 1
        self._job_locked = self.locked
        self.worker.submit(self._job, np.array(q, dtype=float), self.goal.points, self.locked)
        self._set(TaskState.PLANNING, f'planning {self.goal.label()}')

    def set_locked(self, locked: tuple[int, ...], q: np.ndarray | None) -> bool:
        """
        Treat ``locked`` (full-arm indices) as locked from the next tick; True if it changed.

        A plan in progress for the former set is made again for the new one.
        """
        new = tuple(sorted(int(k) for k in locked))
        if new == self.locked:
            return False
        self.locked = new
        if self.planner is not None:
            self.planner.set_locked(new)
        if self.state == TaskState.PLANNING and q is not None:
            self._plan_now(q)
        return True

    def step(self, q: np.ndarray, *, measurement_age_s: float = 0.0) -> Command | None:
        """
        Return the command of this tick from the measured ``q`` (rad); None while idle.

        :param measurement_age_s: age of ``q``, s (for the tracking law's feedback).
        """
        q = np.asarray(q, dtype=float)
        if self.state == TaskState.PLANNING:
            self._collect()
        if self.state == TaskState.STOPPING:
            if self._ramp:
                velocity = np.where(self._healthy_mask(), self._ramp.pop(0), 0.0)
                return self._rest_command(q, velocity, STOPPING_MODE, self.reason)
            self._plan_now(q)
        if self.state == TaskState.IDLE:
            return None
        if self.state == TaskState.PLANNING:
            return self._rest_command(q, np.zeros(self.model.n_joints), Mode.IDLE,
                                      self.reason)
        if self.planner is None or self.state in (TaskState.REJECTED, TaskState.STOPPED):
            return self._rest_command(q, np.zeros(self.model.n_joints), Mode.IDLE,
                                      self.reason)
        command = self.planner.step(self.tick, q, measurement_age_s=measurement_age_s)
        self.tick += 1
        if self.state == TaskState.MOVING:
            if command.mode == Mode.FINISHED:
                self._set(TaskState.DONE, f'{self.task_name} ended at t = '
                          f'{command.time:.3f} s')
            elif self.healthy < TASK_DIMENSION:
                self._set(TaskState.STOPPED, f'{self.healthy} healthy joints left: stopped; '
                          'new goals are refused')
            if self._latency_pending:
                self.latency_s = time.monotonic() - self.goal.received
                self._latency_pending = False
        self._previous = command.velocity
        return command

    def hold(self, q: np.ndarray, reason: str) -> Command | None:
        """Return a zero command (stale joint states); a task's time does not advance."""
        if self.state == TaskState.IDLE:
            return None
        if self.planner is not None and self.state in (TaskState.MOVING, TaskState.DONE):
            command = self.planner.hold(self.tick, q, reason)
        else:
            command = self._rest_command(np.asarray(q, dtype=float),
                                         np.zeros(self.model.n_joints), Mode.STALE, reason)
        self._ramp = []
        self._previous = command.velocity
        return command

    def close(self) -> None:
        """Stop the planning thread."""
        self.worker.close()

    def _collect(self) -> None:
        """Take a finished plan of the current goal and locked set; drop any other."""
        done = self.worker.result()
        if done is None:
            return
        job_id, outcome = done
        if job_id != self._job or self._job_locked != self.locked:
            return
        if isinstance(outcome, Exception):
            self._set(TaskState.REJECTED, f'{self.goal.label()} rejected: {outcome}')
            return
        self.plan = outcome
        if not outcome.success:
            self._set(TaskState.REJECTED, f'{self.goal.label()} rejected: {outcome.reason}')
            return
        planner = self.make_planner(outcome.path, outcome.c_of_t)
        planner.set_locked(self.locked)
        self.planner, self.tick = planner, 0
        self.task_name = self.goal.label()
        self._latency_pending = True
        self._set(TaskState.MOVING, f'{self.task_name}: c(t) {outcome.method}, expected '
                  f'reduction {outcome.expected_reduction:.1%}, planned in '
                  f'{outcome.planning_time * 1e3:.0f} ms'
                  + (f'; {outcome.reason}' if outcome.reason else ''))

    def _healthy_mask(self) -> np.ndarray:
        mask = np.ones(self.model.n_joints, dtype=bool)
        mask[list(self.locked)] = False
        return mask

    def _rest_command(self, q: np.ndarray, velocity: np.ndarray, mode: str,
                      reason: str) -> Command:
        self._previous = velocity
        tip = joint_frames(self.model, q).end_effector
        return Command(tick=self.tick, time=self.tick * self.period_s, velocity=velocity,
                       position=q + velocity * self.period_s, desired_position=tip,
                       actual_position=tip, c=0.0, mode=mode, locked=self.locked,
                       reason=reason)
