"""
Locks in a log, the planner's switch for each, and the joint states around it.

The rules, in one place (the README's "Reviewing a recording" states them too):

* A **lock** is a ``fault/joint_lock`` message naming a joint not named before, or a
  ``planner/locked_joints`` message naming joints that no lock message named (those joints
  together form one lock). Its event time is the earlier log time of the lock message and of
  the first locked set that names its joints.
* The **switch** of a lock is the first command (not the first of the log) logged after the
  event in which every joint of the lock is commanded zero (|qd| <= ``ZERO_VELOCITY_RAD_S``).
  The commanded jump is that command minus the one before (eq. 14).
* The **measured** jump comes from the joint states alone, whether commands were recorded or
  not: the velocity of the *after* state minus that of the *before* state. *Before* is the
  last state logged at or before the event. *Stop* is the first later state in which every
  locked joint has stopped (|qd| <= ``STOPPED_SPEED_RAD_S``, the fault monitor's default
  ``stuck_speed``); *after* is the state that ends the largest step of the healthy joints'
  velocities (the norm of the change from the state before) among the stop state and the
  states up to ``SETTLE_S`` after it: the first state driven by the switch command. An arm
  that freezes the joint at once and a controller that switches one or two ticks later are
  both inside the window; the healthy joints' drift between *before* and the switch (at most
  a tick or two of the planned motion) counts in the measured jump.
"""

from dataclasses import dataclass

from fault_tolerant_planner.tools.joint_series import JointSeries
from fault_tolerant_planner.tools.log_reader import LoggedMessage
import numpy as np

ZERO_VELOCITY_RAD_S = 1e-12   # a locked joint commanded at most this is commanded zero
STOPPED_SPEED_RAD_S = 1e-3    # a locked joint measured at most this has stopped
SETTLE_S = 0.5                # how long after the stop the switch's step is looked for


@dataclass(frozen=True)
class Lock:
    """
    One lock of a log (log times in int ns; indices into the command series).

    :ivar joints: the joints that locked.
    :ivar columns: their columns in the joint series (those that the series has).
    :ivar message: the lock message (None: only the planner's locked set named them).
    :ivar locked: the first planner/locked_joints message naming them (None: none).
    :ivar event_ns: log time of the earlier of the two.
    :ivar switch: index of the switch command (None: no commands, or none zero).
    """

    joints: tuple[str, ...]
    columns: tuple[int, ...]
    message: LoggedMessage | None
    locked: LoggedMessage | None
    event_ns: int
    switch: int | None

    def lock_angles(self) -> dict[str, float | None]:
        """Return each joint's lock angle from the planner's locked set, rad (None: unknown)."""
        if self.locked is None:
            return {j: None for j in self.joints}
        angles = dict(zip(self.locked.message.name, map(float, self.locked.message.position)))
        return {j: angles.get(j) for j in self.joints}


def find_locks(planner: dict, commands: JointSeries | None, joints: tuple[str, ...],
               notes: list[str]) -> list[Lock]:
    """Every lock of the log in the order of their events (see the module's rules)."""
    events: list[dict] = []
    by_joint: dict[str, dict] = {}
    for logged in planner['lock']:
        joint = logged.message.data.strip()
        if joint and joint not in by_joint:
            by_joint[joint] = {'joints': [joint], 'message': logged, 'locked': None}
            events.append(by_joint[joint])
    for logged in planner['locked']:
        new = []
        for joint in logged.message.name:
            if joint in by_joint:
                if by_joint[joint]['locked'] is None:
                    by_joint[joint]['locked'] = logged
            else:
                new.append(joint)
        if new:
            event = {'joints': new, 'message': None, 'locked': logged}
            events.append(event)
            by_joint.update({joint: event for joint in new})
    locks = []
    for event in events:
        names = tuple(event['joints'])
        columns = tuple(joints.index(n) for n in names if n in joints)
        if len(columns) != len(names):
            notes.append(f'locked joints {list(names)} are not all in the joint states')
        event_ns = min(m.log_time_ns for m in (event['message'], event['locked'])
                       if m is not None)
        switch = _switch(commands, columns, event_ns)
        if commands is not None and columns and switch is None:
            notes.append(f'no command after the lock of {", ".join(names)} holds the locked '
                         'joints at zero')
        locks.append(Lock(names, columns, event['message'], event['locked'], event_ns, switch))
    return sorted(locks, key=lambda lock: lock.event_ns)


def _switch(commands: JointSeries | None, columns: tuple[int, ...],
            event_ns: int) -> int | None:
    if commands is None or not columns:
        return None
    zero = np.all(np.abs(commands.velocity[:, list(columns)]) <= ZERO_VELOCITY_RAD_S, axis=1)
    after = np.flatnonzero((commands.log_time_ns > event_ns) & zero)
    after = after[after >= 1]
    return int(after[0]) if len(after) else None


def zero_after_switch(lock: Lock, commands: JointSeries | None,
                      until_ns: int | None = None) -> bool:
    """Every command from the switch on (to ``until_ns``, log time) holds the lock at zero."""
    if commands is None or lock.switch is None:
        return False
    rows = np.arange(len(commands.log_time_ns)) >= lock.switch
    if until_ns is not None:
        rows &= commands.log_time_ns < until_ns
    held = np.abs(commands.velocity[np.ix_(rows, list(lock.columns))])
    return bool(np.all(held <= ZERO_VELOCITY_RAD_S))


def measured_window(lock: Lock, states: JointSeries) -> tuple[int, int] | None:
    """Find the *before* and *after* joint states of the lock: indices (None: not found)."""
    if not lock.columns:
        return None
    before = np.flatnonzero(states.log_time_ns <= lock.event_ns)
    if not len(before):
        return None
    before = int(before[-1])
    locked = list(lock.columns)
    stopped = np.all(np.abs(states.velocity[:, locked]) <= STOPPED_SPEED_RAD_S, axis=1)
    stopped[:before + 1] = False
    if not stopped.any():
        return None
    stop = int(np.argmax(stopped))
    healthy = [k for k in range(len(states.names)) if k not in lock.columns]
    horizon = states.log_time_ns[stop] + int(SETTLE_S * 1e9)
    rows = np.flatnonzero((np.arange(len(states.log_time_ns)) >= stop)
                          & (states.log_time_ns <= horizon))
    if not healthy:
        return before, stop
    steps = np.linalg.norm(np.nan_to_num(states.velocity[rows][:, healthy]
                                         - states.velocity[rows - 1][:, healthy]), axis=1)
    return before, int(rows[int(np.argmax(steps))])
