"""precompute never writes a c(t) it has not checked: scenarios off the paper's path (issue 10).

Each fixture scenario (``test/scenarios``, 4.3's arm) has its expected outcome: a file that
passes the checks (re-checked here with the independent per-run ``check_limits``), or the
exact failure named, with its exit code and nothing written.
"""

from pathlib import Path

import numpy as np
import pytest
import yaml

from fault_tolerant_planner.core.coefficient_file import load_coefficient_file
from fault_tolerant_planner.core.errors import ConfigError, InfeasibleScenarioError
from fault_tolerant_planner.core.scenario import load_scenario, scenario_from_dict
from fault_tolerant_planner.core.sweep import lock_sweep
from fault_tolerant_planner.core.trajectory import check_limits, simulate
from fault_tolerant_planner.tools.cli import (
    EXIT_INFEASIBLE, EXIT_NO_GAIN, main)
from fault_tolerant_planner.tools.pipeline import precompute, Status

from conftest import CONFIG

SCENARIOS = Path(__file__).resolve().parent / 'scenarios'


def _recheck(scenario, loaded, joints) -> None:
    """Re-check the written c(t) run by run: limits, threshold, and a gain over c = 0."""
    path = scenario.path()
    c = loaded.function(path.times)
    q0, arm, limit = scenario.start_configuration, scenario.arm, scenario.position_threshold
    free = simulate(arm, path, q0, c)
    assert check_limits(arm, free).ok
    assert np.all(free.max_deviation <= limit)
    for k in joints:
        for f in range(1, path.n_steps + 1, 4):
            run = simulate(arm, path, q0, c, locked=(k,), lock_step=f)
            assert check_limits(arm, run).ok, (k, f)
            assert np.all(run.max_deviation <= limit), (k, f)
        zero = lock_sweep(arm, path, q0, np.zeros(path.n_steps + 1), (k,))
        assert lock_sweep(arm, path, q0, c, (k,)).average_jump < zero.average_jump


def _precompute(capsys, tmp_path, *argv) -> tuple[int, str, Path]:
    out = tmp_path / 'c.yaml'
    code = main(['precompute', *argv, '--out', str(out), '--quiet'])
    return code, capsys.readouterr().err.strip(), out


@pytest.mark.parametrize('scenario_file', ['perturbed_start.yaml', 'other_target.yaml',
                                           str(CONFIG / 'scenario_4_3.yaml')])
@pytest.mark.parametrize('method', ['paper', 'direct'])
def test_files_that_pass_the_checks(scenario_file, method, tmp_path, capsys):
    path = scenario_file if Path(scenario_file).is_absolute() else SCENARIOS / scenario_file
    code, err, out = _precompute(capsys, tmp_path, '--scenario', str(path), '--method', method)
    assert code == 0, err
    scenario = load_scenario(path)
    loaded = load_coefficient_file(out, scenario=scenario, locked_joint='joint_2')
    assert not loaded.no_gain
    verification = loaded.data['verification']
    if method == 'direct':
        verification = verification['joint_2']
    assert verification['checks_passed']
    assert verification['lock_times_checked'] == scenario.path().n_steps
    _recheck(scenario, loaded, [1])


@pytest.mark.parametrize('joint, method, code, message', [
    ('joint_1', 'paper', EXIT_INFEASIBLE, 'joint_1 locked at t_f = 10.00 s: joint_2 speed at '
     't = 10.00 s: 0.108 rad/s > 0.1 rad/s limit (c = 0: 0.109 rad/s)'),
    ('joint_3', 'direct', EXIT_INFEASIBLE, 'joint_3 locked at t_f = 6.55 s: joint_2 speed at '
     't = 6.55 s: 0.16 rad/s > 0.1 rad/s limit (c = 0: 0.21 rad/s); c = 0 fails as well: '
     'joint_3 locked at t_f = 10.00 s: joint_2 speed at t = 10.00 s: 0.283 rad/s'),
    ('joint_3', 'paper', EXIT_INFEASIBLE, 'with c = 0: joint_3 locked at t_f = 10.00 s: '
     'joint_2 speed at t = 10.00 s: 0.283 rad/s > 0.1 rad/s limit'),
    ('joint_4', 'paper', EXIT_INFEASIBLE, 'with c = 0: joint_4 locked at t_f = 9.15 s: '
     'joint_5 acceleration at t = 9.85 s: 83.1 rad/s^2 > 0.5 rad/s^2 limit'),
    ('joint_6', 'paper', EXIT_INFEASIBLE, 'lock-free run: step at a segment point at '
     't = 3.60 s: 0.0143 rad/s > 0.00438 rad/s, the largest lock jump with c = 0'),
    ('joint_7', 'paper', EXIT_NO_GAIN, 'joint_7 does not move the end-effector position'),
    ('joint_7', 'direct', EXIT_NO_GAIN, 'joint_7 does not move the end-effector position'),
])
def test_other_joints_of_4_3_fail_by_name(joint, method, code, message, tmp_path, capsys):
    got, err, out = _precompute(capsys, tmp_path, '--joint', joint, '--method', method)
    assert got == code, err
    assert message in err and len(err.splitlines()) == 1
    assert err.endswith('nothing written') and not out.exists()


def test_joint_4_direct_is_infeasible_already_with_c_0(scenario_43):
    result = precompute(scenario_43, joint='joint_4', method='direct')
    assert result.status is Status.INFEASIBLE and not result.success
    assert 'c = 0 fails as well: joint_4 locked at t_f = 9.15 s: joint_5 acceleration' in (
        result.reason)


@pytest.mark.parametrize('joint, method', [('joint_6', 'direct'), ('joint_5', 'direct'),
                                           ('joint_1', 'direct')])
def test_other_joints_of_4_3_that_pass(joint, method, scenario_43, tmp_path):
    out = tmp_path / 'c.yaml'
    result = precompute(scenario_43, joint=joint, method=method, out=out)
    assert result.status is Status.OK, result.reason
    assert result.written == out
    loaded = load_coefficient_file(out, scenario=scenario_43, locked_joint=joint)
    _recheck(scenario_43, loaded, [scenario_43.arm.joint_index(joint)])


def test_no_gain_file_only_on_request_and_marked(tmp_path, capsys, scenario_43):
    # Without --allow-no-gain nothing is written (joint_7 above); with it, the file says so.
    out = tmp_path / 'any.yaml'
    code = main(['precompute', '--joint', 'any', '--method', 'direct', '--allow-no-gain',
                 '--out', str(out), '--quiet'])
    err = capsys.readouterr().err.strip()
    assert code == EXIT_NO_GAIN and out.exists()
    assert 'no gain for joint_2: mean jump 0.01796 rad/s with c(t) > 0.01678 rad/s' in err
    loaded = load_coefficient_file(out, scenario=scenario_43, locked_joint='joint_5')
    assert loaded.no_gain and 'joint_2' in loaded.data['no_gain_reason']
    assert set(loaded.data['joints_left_out']) == {'joint_1', 'joint_3', 'joint_4'}
    data = yaml.safe_load(out.read_text())
    data['no_gain'] = 'maybe'
    out.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match='no_gain'):
        load_coefficient_file(out)


@pytest.mark.parametrize('scenario_file, field, message', [
    ('unreachable_target.yaml', 'target_position',
     "30 m from the base, beyond the arm's reach of 12.75 m"),
    ('short_task.yaml', 'path', 'lock-free run: deviation in x at t = 1.50 s: 48.8 mm > 10 mm '
     'threshold; lock-free run: joint_4 speed at t = 1.50 s: 0.437 rad/s > 0.1 rad/s limit'),
    ('perturbed_far_target.yaml', 'path', 'lock-free run: joint_4 speed at t = 12.00 s: '
     '0.12 rad/s > 0.1 rad/s limit'),
])
def test_scenarios_no_c_can_fix_are_rejected_by_the_loader(scenario_file, field, message,
                                                           tmp_path, capsys):
    with pytest.raises(InfeasibleScenarioError) as info:
        load_scenario(SCENARIOS / scenario_file)
    assert info.value.field == field and message in str(info.value)
    code, err, out = _precompute(capsys, tmp_path, '--scenario',
                                 str(SCENARIOS / scenario_file))
    assert code == EXIT_INFEASIBLE and message in err and not out.exists()
    assert main(['simulate', '--scenario', str(SCENARIOS / scenario_file), '--csv',
                 str(tmp_path / 'run.csv')]) == EXIT_INFEASIBLE
    assert not (tmp_path / 'run.csv').exists()


def test_blend_longer_than_half_the_duration_is_rejected():
    data = yaml.safe_load((SCENARIOS / 'other_target.yaml').read_text())
    data['blend_time'] = 7.5
    with pytest.raises(ConfigError) as info:
        scenario_from_dict(data, base_dir=SCENARIOS)
    assert info.value.field == 'blend_time' and '(0, 7.0]' in str(info.value)


def test_shipped_coefficient_file_is_the_whole_regenerated_file(tmp_path, capsys):
    fresh = tmp_path / 'ck.yaml'
    assert main(['precompute', '--scenario', str(CONFIG / 'scenario_4_3.yaml'), '--out',
                 str(fresh), '--quiet']) == 0
    _assert_same(yaml.safe_load((CONFIG / 'ck_scenario_4_3_joint_2.yaml').read_text()),
                 yaml.safe_load(fresh.read_text()), 'file')


def _assert_same(shipped, fresh, where: str) -> None:
    """Equal structure and text; numbers equal to 1e-9 relative (another BLAS may differ)."""
    if isinstance(shipped, dict):
        assert isinstance(fresh, dict) and list(shipped) == list(fresh), where
        for key in shipped:
            _assert_same(shipped[key], fresh[key], f'{where}.{key}')
    elif isinstance(shipped, list):
        assert isinstance(fresh, list) and len(shipped) == len(fresh), where
        for i, (a, b) in enumerate(zip(shipped, fresh)):
            _assert_same(a, b, f'{where}[{i}]')
    elif isinstance(shipped, float) and not isinstance(shipped, bool):
        assert fresh == pytest.approx(shipped, rel=1e-9, abs=1e-15), where
    else:
        assert shipped == fresh, where
