"""
Which topics of a log the review reads: joint states, commands and the planner's topics.

Names given without a leading ``/`` are resolved in ``--namespace``. Without ``--namespace`` the
namespace is that of the joint-states topic, and the package's other topics (the lock message,
the planner's topics) are looked up there and then in each parent namespace up to the root.
Without ``--joint-states`` a log lacking ``joint_states`` is read through its only other
JointState topic (the commands and the planner's JointState topics aside; inside
``--namespace`` if given), and the notes say so; likewise a log lacking ``joint_commands`` is
read through its only Float64MultiArray or JointTrajectory topic.
"""

from dataclasses import dataclass

from fault_tolerant_planner import topics as package
from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.errors import PlannerError
from fault_tolerant_planner.tools.joint_series import (
    COMMAND_TYPES, differentiate, FLOAT64_ARRAY, has_velocities, joint_series, JOINT_STATE,
    JOINT_TRAJECTORY, JointSeries, use_stamps)
from fault_tolerant_planner.tools.log_reader import LoggedMessage
import numpy as np

NO_COMMANDS = 'none'   # --commands none: read no commands
# The package's JointState topics that are not measurements.
NOT_STATES = tuple(t.name for t in (package.JOINT_COMMANDS, package.LOCKED_JOINTS,
                                    package.VELOCITY_JUMP))
PLANNER_TOPICS = {'lock': package.JOINT_LOCK, 'locked': package.LOCKED_JOINTS,
                  'jump': package.VELOCITY_JUMP, 'desired': package.DESIRED_POSITION,
                  'actual': package.ACTUAL_POSITION, 'coefficient': package.COEFFICIENT,
                  'task_time': package.TASK_TIME, 'diagnostics': package.DIAGNOSTICS,
                  'status': package.STATUS}


class ReviewError(PlannerError, ValueError):
    """The log cannot be reviewed as asked (missing or mistyped topic); one-line message."""


@dataclass(frozen=True)
class ReviewOptions:
    """
    What to read.

    :ivar joint_states: measured JointState topic (None: ``joint_states`` or the only one).
    :ivar commands: command topic (None: ``joint_commands`` or the only array/trajectory
        topic; ``none``: no commands).
    :ivar namespace: namespace of relative names (None: that of the joint-states topic).
    :ivar arm: arm model YAML (name in config/ or path).
    :ivar joints: joint order of Float64MultiArray commands and of the report (None: the
        arm's joints, or the joint states' names).
    :ivar command_interface: ``velocity`` or ``position``: what Float64MultiArray carries.
    """

    joint_states: str | None = None
    commands: str | None = None
    namespace: str | None = None
    arm: str = 'ssrms_arm.yaml'
    joints: tuple[str, ...] | None = None
    command_interface: str = 'velocity'


@dataclass
class JointTopics:
    """
    The joint topics read: states, commands (None), time base, namespace, planner's topics.

    ``planner`` maps the keys of ``PLANNER_TOPICS`` to their decoded messages (empty lists
    for absent topics), and ``stamped`` to whether header stamps are the time base.
    """

    states: JointSeries
    commands: JointSeries | None
    commands_type: str | None
    stamped: bool
    namespace: str
    planner: dict


def resolve_topic(name: str, namespace: str = '') -> str:
    """``/name`` as given, or ``name`` under ``namespace``, as a fully qualified topic name."""
    if name.startswith('/'):
        return name
    return '/' + '/'.join(p for p in (namespace.strip('/'), name) if p)


def parent_namespace(topic: str) -> str:
    """``/a/b/joint_states`` -> ``/a/b``; ``/joint_states`` -> ``''``."""
    return topic.rsplit('/', 1)[0]


def _namespace_chain(namespace: str) -> list[str]:
    """``/a/b`` -> [``/a/b``, ``/a``, ``''``]."""
    chain = [namespace]
    while chain[-1]:
        chain.append(parent_namespace(chain[-1]))
    return chain


def read_joint_topics(log, options: ReviewOptions, arm: ArmModel, name: str,
                      notes: list[str]) -> JointTopics:
    """Pick and read the joint states, the commands and the planner's topics of ``log``."""
    cut = ' (the file is truncated)' if log.truncated else ''
    states_topic = _pick_states(log, options, cut, notes)
    namespace = (options.namespace if options.namespace is not None
                 else parent_namespace(states_topic))
    commands_topic = _pick_commands(log, options, namespace, notes)
    state_msgs = log.decode(states_topic)
    if len(state_msgs) < 2:
        raise ReviewError(f'{name}: fewer than two messages on {states_topic} could be '
                          f'read{cut}')
    command_msgs = log.decode(commands_topic) if commands_topic else []
    commands_type = log.topic_types[commands_topic] if commands_topic else None
    stamped = use_stamps(state_msgs + [m for m in command_msgs
                                       if getattr(m.message, 'header', None) is not None])
    joints = options.joints or _joint_names(state_msgs, arm)
    states = joint_series(state_msgs, states_topic, JOINT_STATE, joints, stamped)
    if not has_velocities(states):
        states = differentiate(states)
        notes.append(f'{states_topic} has no velocities: measured velocities are position '
                     'differences')
    commands = None
    if len(command_msgs) >= 2:
        try:
            commands = joint_series(command_msgs, commands_topic, commands_type, joints,
                                    stamped, array_joints=options.joints or arm.joint_names,
                                    interface=options.command_interface,
                                    order_from='--joints' if options.joints else
                                    f'the arm model {arm.name}')
        except ValueError as error:
            raise ReviewError(str(error)) from None
        if not has_velocities(commands):
            commands = differentiate(commands)
            notes.append(f'{commands_topic} carries positions: commanded velocities are '
                         'position differences')
        if commands_type == FLOAT64_ARRAY:
            carried = 'velocities' if options.command_interface == 'velocity' else 'positions'
            notes.append(f'{commands_topic} ({FLOAT64_ARRAY}): values taken as joint {carried} '
                         f'in the order {",".join(options.joints or arm.joint_names)}, timed by '
                         'log time')
        if np.all(np.isnan(commands.velocity)):
            notes.append(f'{commands_topic} names none of the joints: no commanded figures')
            commands = None
    elif commands_topic:
        notes.append(f'fewer than two messages on {commands_topic}: no commanded figures')
    planner = _planner_topics(log, namespace, options.namespace is None, notes)
    planner['stamped'] = stamped
    return JointTopics(states, commands, commands_type if commands is not None else None,
                       stamped, namespace, planner)


def _is_state_candidate(topic: str) -> bool:
    return not any(topic.endswith('/' + name) for name in NOT_STATES)


def _pick_states(log, options: ReviewOptions, cut: str, notes: list[str]) -> str:
    typed = log.topics_of_type(JOINT_STATE)
    if not typed:
        raise ReviewError(f'no {JOINT_STATE} topic in the log{cut}')
    if options.joint_states is not None:
        return _checked(log, resolve_topic(options.joint_states, options.namespace or ''),
                        (JOINT_STATE,), typed)
    default = resolve_topic(package.JOINT_STATES.name, options.namespace or '')
    if log.topic_types.get(default) == JOINT_STATE:
        return default
    inside = resolve_topic('', options.namespace or '').rstrip('/') + '/'
    candidates = [t for t in typed if _is_state_candidate(t)
                  and (options.namespace is None or t.startswith(inside))]
    named = [t for t in candidates if t.endswith('/' + package.JOINT_STATES.name)]
    chosen = named if len(named) == 1 else candidates
    if len(chosen) != 1:
        raise ReviewError(f'topic {default} is not in the log and its {JOINT_STATE} topics '
                          f'are {", ".join(typed)}: choose one with --joint-states')
    notes.append(f'no {default} in the log: joint states read from {chosen[0]}, its only '
                 f'{JOINT_STATE} topic of measurements (--joint-states to choose another)')
    return chosen[0]


def _pick_commands(log, options: ReviewOptions, namespace: str,
                   notes: list[str]) -> str | None:
    if options.commands == NO_COMMANDS:
        return None
    if options.commands is not None:
        typed = sorted(t for t, k in log.topic_types.items() if k in COMMAND_TYPES)
        return _checked(log, resolve_topic(options.commands, options.namespace or ''),
                        COMMAND_TYPES, typed)
    default = resolve_topic(package.JOINT_COMMANDS.name, namespace)
    if log.topic_types.get(default) == JOINT_STATE:
        return default
    others = sorted(t for t, k in log.topic_types.items()
                    if k in (FLOAT64_ARRAY, JOINT_TRAJECTORY))
    if len(others) == 1:
        notes.append(f'no {default} in the log: commands read from {others[0]} '
                     f'({log.topic_types[others[0]]}), the only command topic')
        return others[0]
    if others:
        notes.append(f'no {default} in the log and several command topics '
                     f'({", ".join(others)}): none read (choose one with --commands)')
    return None


def _checked(log, topic: str, types: tuple[str, ...], typed: list[str]) -> str:
    if topic not in log.topic_types:
        raise ReviewError(f'topic {topic} is not in the log; its {" or ".join(types)} topics: '
                          f'{", ".join(typed) or "none"}')
    if log.topic_types[topic] not in types:
        raise ReviewError(f'topic {topic} is {log.topic_types[topic]}, not '
                          f'{" or ".join(types)}')
    return topic


def _joint_names(messages: list[LoggedMessage], arm: ArmModel) -> tuple[str, ...]:
    """Return the arm's joints if every message names them all, else the first message's."""
    if all(set(arm.joint_names) <= set(m.message.name) for m in messages):
        return arm.joint_names
    return tuple(messages[0].message.name)


def _planner_topics(log, namespace: str, search_parents: bool, notes: list[str]) -> dict:
    """Decode the package's other topics that are present with their expected types."""
    found = {}
    spaces = _namespace_chain(namespace) if search_parents else [namespace]
    for key, topic in PLANNER_TOPICS.items():
        found[key] = []
        for space in spaces:
            name = resolve_topic(topic.name, space)
            if name not in log.topic_types:
                continue
            if log.topic_types[name] != topic.type:
                notes.append(f'{name} is {log.topic_types[name]}, not {topic.type}: not used')
            else:
                found[key] = log.decode(name)
            break
    return found
