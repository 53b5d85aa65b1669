"""The planner's parameters and reports as pure functions: c(t) choice, refusals, levels."""

from types import SimpleNamespace

from conftest import CONFIG
from diagnostic_msgs.msg import DiagnosticStatus
from fault_tolerant_planner.core.errors import ConfigError
from fault_tolerant_planner.core.online_planner import Mode
from fault_tolerant_planner.core.scenario import load_scenario
from fault_tolerant_planner.nodes.planner_parameters import (
    compensation_of, PlannerSettings, runtime_change_refused)
from fault_tolerant_planner.nodes.planner_reports import diagnostic_summary, status_level
import numpy as np
import pytest

NO_REJECTIONS = {'goals': 0, 'joint_states': 0, 'locked_joints': 0, 'robot_descriptions': 0}


def settings(**given) -> PlannerSettings:
    values = {'scenario': 'scenario_4_3.yaml', 'coefficient_file': '', 'c_constant': 0.0,
              'rate_hz': 20.0, 'frame_id': 'base', 'feedback_gain': 2.0,
              'state_timeout_s': 0.5, 'autostart': False, 'wait_for_subscribers': 0,
              'wait_for_recorder': False}
    return PlannerSettings(**{**values, **given})


def test_the_c_t_file_is_used_and_a_missing_one_says_compensation_is_off(scenario_43):
    shipped = compensation_of(settings(coefficient_file='ck_scenario_4_3_joint_2.yaml'),
                              scenario_43)
    times = scenario_43.path().times
    assert shipped.warning == '' and 'ck_scenario_4_3_joint_2.yaml' in shipped.source
    assert np.ptp([shipped.function(t) for t in times]) > 0.0     # c varies along the path
    off = compensation_of(settings(), scenario_43)
    assert off.function(3.0) == 0.0 and 'compensation is off' in off.warning
    constant = compensation_of(settings(c_constant=2e-4), scenario_43)
    assert constant.function(3.0) == 2e-4 and 'constant c = 0.0002' in constant.warning


def test_a_c_t_file_of_another_path_is_refused():
    with pytest.raises(ConfigError):
        compensation_of(settings(coefficient_file='ck_scenario_4_3_joint_2.yaml'),
                        load_scenario(CONFIG / 'scenario_4_2.yaml'))


@pytest.mark.parametrize('gain, refused', [(0.0, False), (39.9, False), (40.0, True),
                                           (-0.1, True)])
def test_feedback_gain_is_refused_at_twice_the_rate(gain, refused):
    reason = runtime_change_refused(settings(), [SimpleNamespace(name='feedback_gain',
                                                                 value=gain)])
    assert bool(reason) == refused
    if refused:
        assert '[0, 40.0)' in reason


def command(mode=Mode.TRACKING, scale=1.0, reason=''):
    return SimpleNamespace(mode=mode, scale=scale, reason=reason, sigma_min=0.3)


@pytest.mark.parametrize('last, rejected, warning, level', [
    (None, NO_REJECTIONS, '', DiagnosticStatus.OK),
    (command(), NO_REJECTIONS, '', DiagnosticStatus.OK),
    (command(scale=0.8, reason='scaled'), NO_REJECTIONS, '', DiagnosticStatus.WARN),
    (command(Mode.DAMPED), NO_REJECTIONS, '', DiagnosticStatus.WARN),
    (command(Mode.INFEASIBLE, reason='2 healthy joints'), NO_REJECTIONS, '',
     DiagnosticStatus.ERROR),
    (command(Mode.STALE, scale=0.5), NO_REJECTIONS, '', DiagnosticStatus.ERROR),
    (command(), {**NO_REJECTIONS, 'joint_states': 1}, '', DiagnosticStatus.WARN),
    (command(), NO_REJECTIONS, 'compensation is off', DiagnosticStatus.WARN)])
def test_diagnostics_level_is_the_worst_of_mode_scale_rejections_and_compensation(
        last, rejected, warning, level):
    got, message, values = diagnostic_summary('moving', 'task', last, rejected, warning)
    assert got == level
    assert values['rejected_joint_states'] == rejected['joint_states']
    if last is not None:
        assert message.startswith(last.mode) and values['limit_scale'] == last.scale
    if warning:
        assert message.endswith(f'; {warning}')


def test_a_refused_goal_is_a_warning_on_status_and_diagnostics():
    assert status_level('rejected', '') == DiagnosticStatus.WARN
    assert status_level('moving', '') == DiagnosticStatus.OK
    level, message, _ = diagnostic_summary('rejected', 'outside the workspace', command(),
                                           NO_REJECTIONS, '')
    assert level == DiagnosticStatus.WARN and message == 'rejected: outside the workspace'
