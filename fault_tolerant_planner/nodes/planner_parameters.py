"""
The planner node's own parameters: their declaration, run-time changes, the c(t) they select.

Arm, command-interface and goal parameters are declared by their own modules
(:mod:`~.arm_source`, :mod:`~.command_interface`, :mod:`~.goal_input`).
"""

from dataclasses import dataclass

from fault_tolerant_planner import topics
from fault_tolerant_planner.core.coefficient_file import load_coefficient_file
from fault_tolerant_planner.core.online_planner import DEFAULT_GAIN
from fault_tolerant_planner.core.scenario import Scenario
from fault_tolerant_planner.paths import config_file

RUNTIME_PARAMETERS = ('feedback_gain', 'state_timeout_s')
"""Parameters that ``ros2 param set`` may change while the node runs (validated)."""


@dataclass
class PlannerSettings:
    """
    The planner's parameters as declared (``feedback_gain``, ``state_timeout_s`` change).

    :ivar scenario: scenario file (a name in ``config/`` or a path).
    :ivar coefficient_file: c_k(t) file; empty: the constant ``c_constant``, rad^2/(m^3 s).
    :ivar rate_hz: command rate, Hz.
    :ivar frame_id: frame of the end-effector points and of accepted goals.
    :ivar feedback_gain: K of the task-space feedback, 1/s.
    :ivar state_timeout_s: hold zero velocity after this long without a valid state, s.
    :ivar autostart: start the task at the first joint state, without ``planner/start``.
    :ivar wait_for_subscribers: command subscriptions (summed) to match before a start.
    :ivar wait_for_recorder: also wait until every per-tick report has a subscription.
    """

    scenario: str
    coefficient_file: str
    c_constant: float
    rate_hz: float
    frame_id: str
    feedback_gain: float
    state_timeout_s: float
    autostart: bool
    wait_for_subscribers: int
    wait_for_recorder: bool

    @property
    def period_s(self) -> float:
        """Return the control interval, s."""
        return 1.0 / self.rate_hz


def declare_planner_parameters(node) -> PlannerSettings:
    """
    Declare the planner's parameters on ``node`` (a :class:`~.node_support.PackageNode`).

    :raises ConfigError: a value outside its range or of another type.
    """
    declare = node.declare_checked
    return PlannerSettings(
        scenario=declare('scenario', 'scenario_4_3.yaml',
                         'Scenario YAML (name in config/ or path): arm, start, path'),
        coefficient_file=declare('coefficient_file', '',
                                 'c_k(t) file from `ftplanner precompute`; empty: constant c'),
        c_constant=declare('c_constant', 0.0,
                           'Constant c used without a c_k(t) file, rad^2/(m^3 s)',
                           floating_range=(-1.0, 1.0)),
        rate_hz=declare('rate_hz', 20.0, 'Command rate, Hz', floating_range=(1.0, 1000.0)),
        frame_id=declare('frame_id', 'base', 'Frame of the end-effector points'),
        feedback_gain=declare(
            'feedback_gain', DEFAULT_GAIN,
            'K of the task-space feedback xd_d + K (x_d - x), 1/s; 0: open loop as the paper',
            floating_range=(0.0, 20.0), read_only=False),
        state_timeout_s=declare(
            'state_timeout_s', 0.5,
            'Hold zero velocity if no valid joint state arrived for this long, s',
            floating_range=(0.01, 10.0), read_only=False),
        autostart=declare('autostart', False, 'Start the task at the first joint state, '
                          f'without {topics.START_SERVICE}'),
        wait_for_subscribers=declare(
            'wait_for_subscribers', 0,
            'Start the task only once this many subscriptions of the command topics (summed)'
            ' have matched', integer_range=(0, 100)),
        wait_for_recorder=declare(
            'wait_for_recorder', False,
            'Start the task only once every topic published each tick (task time, desired '
            'and actual position, c) has a matched subscription: a recorder records all of '
            'the task'))


def runtime_change_refused(settings: PlannerSettings, parameters) -> str:
    """
    Return why a ``ros2 param set`` of ``parameters`` is refused, or ``''`` to accept it.

    ``feedback_gain`` must stay below 2 ``rate_hz`` (the discrete feedback loop's stability).
    """
    for parameter in parameters:
        if parameter.name == 'feedback_gain':
            limit = 2.0 * settings.rate_hz
            if not 0.0 <= parameter.value < limit:
                return (f'feedback_gain must be in [0, {limit}) 1/s (stability at '
                        f'{settings.rate_hz} Hz)')
    return ''


@dataclass(frozen=True)
class Compensation:
    """
    The c(t) a task runs with.

    :ivar function: c(t), rad^2/(m^3 s), of the task time t, s.
    :ivar source: what it is, for logs and status.
    :ivar warning: why compensation is off or weak (``''`` when it is on).
    """

    function: object
    source: str
    warning: str


def compensation_of(settings: PlannerSettings, scenario: Scenario) -> Compensation:
    """
    Return the c(t) the parameters select for ``scenario``.

    :raises ConfigError: the c_k(t) file is unreadable, or made for another arm, path or joint.
    """
    if settings.coefficient_file:
        name = settings.coefficient_file
        ck = load_coefficient_file(config_file(name), scenario=scenario)
        return Compensation(ck.function, f'c_k(t) from {name}', (
            f'{name} is marked no gain: its c(t) does not beat c = 0 (written with '
            '--allow-no-gain, for study)' if ck.no_gain else ''))
    c_constant = settings.c_constant
    return Compensation(
        lambda t: c_constant, f'constant c = {c_constant}',
        'no c_k(t) file (parameter coefficient_file): compensation is off' if c_constant == 0.0
        else f'no c_k(t) file (parameter coefficient_file): constant c = {c_constant}')
