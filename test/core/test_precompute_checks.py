"""
precompute never writes a c(t) it has not checked: scenarios off the paper's path (issue 10).

Each fixture scenario (``test/scenarios``, 4.3's arm) has its expected outcome: a file that
passes the checks (re-checked here with the independent per-run ``check_limits``), or the
exact failure named, with its exit code and nothing written.
"""

from pathlib import Path

from conftest import assert_same_tree, CONFIG
from fault_tolerant_planner.core.coefficient_file import (
    load_coefficient_file, write_coefficient_file)
from fault_tolerant_planner.core.errors import ConfigError, InfeasibleScenarioError
from fault_tolerant_planner.core.kinematics import position_jacobian
from fault_tolerant_planner.core.scenario import load_scenario, scenario_from_dict
from fault_tolerant_planner.core.sweep import lock_sweep
from fault_tolerant_planner.core.trajectory import check_limits, simulate
from fault_tolerant_planner.exit_codes import EXIT_INFEASIBLE, EXIT_NO_GAIN
from fault_tolerant_planner.tools.cli import main
from fault_tolerant_planner.tools.pipeline import precompute, Status
import numpy as np
import pytest
import yaml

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
     't = 10.00 s:'),
    ('joint_3', 'direct', EXIT_INFEASIBLE, 'c = 0 fails as well: joint_3 locked at '),
    ('joint_3', 'paper', EXIT_INFEASIBLE, 'with c = 0: joint_3 locked at t_f = 10.00 s: '),
    ('joint_4', 'paper', EXIT_INFEASIBLE, 'with c = 0: joint_4 locked at t_f = 9.15 s: '
     'joint_5 acceleration at t = 9.85 s:'),
    ('joint_6', 'paper', EXIT_INFEASIBLE, 'lock-free run: step at a segment point at '),
    ('joint_7', 'paper', EXIT_NO_GAIN, 'joint_7 does not move the end-effector position'),
    ('joint_7', 'direct', EXIT_NO_GAIN, 'joint_7 does not move the end-effector position'),
])
def test_other_joints_of_4_3_fail_by_name(joint, method, code, message, tmp_path, capsys):
    got, err, out = _precompute(capsys, tmp_path, '--joint', joint, '--method', method)
    assert got == code, err
    assert message in err and len(err.splitlines()) == 1
    assert err.endswith('nothing written') and not out.exists()


def _function(result, scenario, tmp_path) -> np.ndarray:
    """Return c(t_s) of the file a failed precompute would have written, shape (N + 1,)."""
    made = tmp_path / 'made.yaml'
    write_coefficient_file(made, result.data)
    return load_coefficient_file(made).function(scenario.path().times)


def _locked_speed(scenario, c, k: int, f: int, j: int) -> float:
    """Return max |qd_j| over the lock command and after, lock of k at step f (rad/s)."""
    run = simulate(scenario.arm, scenario.path(), scenario.start_configuration, c,
                   locked=(k,), lock_step=f)
    return float(np.abs(run.qd[f + 1:, j]).max())


def test_joint_1_paper_breaks_the_speed_limit_after_a_lock(scenario_43, tmp_path):
    result = precompute(scenario_43, joint='joint_1', method='paper')
    assert result.status is Status.INFEASIBLE
    c = _function(result, scenario_43, tmp_path)
    made, zero = (_locked_speed(scenario_43, value, 0, 200, 1) for value in (c, 0.0))
    assert 0.1 < made < zero
    assert result.reason == (f'joint_1 locked at t_f = 10.00 s: joint_2 speed at t = 10.00 s: '
                             f'{made:.3g} rad/s > 0.1 rad/s limit (c = 0: {zero:.3g} rad/s)')


def test_joint_3_is_infeasible_with_c_0_as_well(scenario_43):
    zero = _locked_speed(scenario_43, 0.0, 2, 200, 1)
    assert zero > 0.1
    for method in ('paper', 'direct'):
        result = precompute(scenario_43, joint='joint_3', method=method)
        assert result.status is Status.INFEASIBLE and not result.success
        assert (f'joint_3 locked at t_f = 10.00 s: joint_2 speed at t = 10.00 s: '
                f'{zero:.3g} rad/s > 0.1 rad/s limit') in result.reason


def test_joint_4_lock_leaves_the_path_near_singular_with_c_0(scenario_43):
    sc = scenario_43
    run = simulate(sc.arm, sc.path(), sc.start_configuration, 0.0, locked=(3,), lock_step=183)
    steps = np.abs(np.diff(run.qd[184:, 4])) / sc.path().dt
    assert np.argmax(steps) + 184 == 197 and run.max_deviation.max() > 0.2     # t = 9.85 s
    result = precompute(sc, joint='joint_4', method='direct')
    assert result.status is Status.INFEASIBLE
    assert (f'c = 0 fails as well: joint_4 locked at t_f = 9.15 s: joint_5 acceleration at '
            f't = 9.85 s: {steps.max():.3g} rad/s^2 > 0.5 rad/s^2 limit') in result.reason


def test_joint_6_paper_cut_steps_more_than_the_jumps_it_saves(scenario_43, tmp_path):
    sc = scenario_43
    path = sc.path()
    result = precompute(sc, joint='joint_6', method='paper')
    assert result.status is Status.INFEASIBLE
    c = _function(result, sc, tmp_path)
    free = simulate(sc.arm, path, sc.start_configuration, c)
    t_s2 = result.data['polynomial']['segments'][1]
    s = int(np.flatnonzero(c)[-1]) + 1            # the first step with c = 0 after t_s2
    assert path.times[s - 1] <= t_s2 < path.times[s]
    step = float(np.linalg.norm(free.qd[s + 1] - free.qd[s]))
    zero = lock_sweep(sc.arm, path, sc.start_configuration, np.zeros_like(c), (5,))
    worst = int(np.argmax(zero.jump_norm)) + 1    # cross-checked with a single run there
    zero_max = float(np.linalg.norm(simulate(sc.arm, path, sc.start_configuration, 0.0,
                                             locked=(5,), lock_step=worst).jump))
    assert zero_max == pytest.approx(zero.jump_norm.max(), rel=1e-12)
    assert result.reason == (f'lock-free run: step at a segment point at t = '
                             f'{path.times[s]:.2f} s: {step:.3g} rad/s > {zero_max:.3g} rad/s, '
                             'the largest lock jump with c = 0')


def test_joint_7_lock_changes_nothing_c_can_reduce(scenario_43):
    sc = scenario_43
    run = simulate(sc.arm, sc.path(), sc.start_configuration, 0.0)
    column = np.linalg.norm(position_jacobian(sc.arm, run.q)[:, :, 6], axis=-1)
    assert column.max() < 1e-12                   # it does not move the end-effector point
    for method in ('paper', 'direct'):
        result = precompute(sc, joint='joint_7', method=method)
        assert result.status is Status.NO_GAIN
        assert 'joint_7 does not move the end-effector position' in result.reason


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
    loaded = load_coefficient_file(out, scenario=scenario_43, locked_joint='joint_5')
    sc, path = scenario_43, scenario_43.path()
    before, after = (lock_sweep(sc.arm, path, sc.start_configuration, c, (1,)).average_jump
                     for c in (np.zeros(path.n_steps + 1), loaded.function(path.times)))
    assert after > before
    assert (f'no gain for joint_2: mean jump {after:.4g} rad/s with c(t) > {before:.4g} rad/s '
            f'with c = 0') in err
    assert loaded.no_gain and 'joint_2' in loaded.data['no_gain_reason']
    assert set(loaded.data['joints_left_out']) == {'joint_1', 'joint_3', 'joint_4'}
    data = yaml.safe_load(out.read_text())
    data['no_gain'] = 'maybe'
    out.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match='no_gain'):
        load_coefficient_file(out)


def _c0_worst(scenario_file: str) -> list[str]:
    """Return the worst speed and deviation breach of the c = 0 lock-free run, as messages."""
    sc = load_scenario(SCENARIOS / scenario_file, check_task=False)
    path = sc.path()
    run = simulate(sc.arm, path, sc.start_configuration, 0.0)
    speed = np.abs(run.qd[1:])                    # row r: the command sent at t_r
    r, j = np.unravel_index(np.argmax(speed), speed.shape)
    found = [f'joint_{j + 1} speed at t = {path.times[r]:.2f} s: {speed[r, j]:.3g} rad/s > '
             '0.1 rad/s limit'] if speed[r, j] > 0.1 else []
    deviation = np.abs(run.deviation)
    s, axis = np.unravel_index(np.argmax(deviation), deviation.shape)
    if deviation[s, axis] > 0.01:
        found.append(f'deviation in {"xyz"[axis]} at t = {path.times[s]:.2f} s: '
                     f'{deviation[s, axis] * 1e3:.3g} mm > 10 mm threshold')
    return found


def test_scenarios_no_c_can_fix_are_rejected_by_the_loader(tmp_path, capsys):
    arm = yaml.safe_load((CONFIG / 'ssrms_arm.yaml').read_text())
    reach = sum(np.hypot(row['a'], row['d']) for row in arm['joints'])
    expected = {
        'unreachable_target.yaml': ('target_position', [
            f"30 m from the base, beyond the arm's reach of {reach:.4g} m"]),
        'short_task.yaml': ('path', _c0_worst('short_task.yaml')),
        'perturbed_far_target.yaml': ('path', _c0_worst('perturbed_far_target.yaml')),
    }
    assert len(expected['short_task.yaml'][1]) == 2          # T = 2 s: speed and deviation
    for scenario_file, (field, messages) in expected.items():
        assert messages
        with pytest.raises(InfeasibleScenarioError) as info:
            load_scenario(SCENARIOS / scenario_file)
        assert info.value.field == field
        assert all(message in str(info.value) for message in messages), str(info.value)
        code, err, out = _precompute(capsys, tmp_path, '--scenario',
                                     str(SCENARIOS / scenario_file))
        assert code == EXIT_INFEASIBLE and messages[0] in err and not out.exists()
        assert len(err.splitlines()) == 1
        assert main(['simulate', '--scenario', str(SCENARIOS / scenario_file), '--csv',
                     str(tmp_path / 'run.csv')]) == EXIT_INFEASIBLE
        assert field in capsys.readouterr().err and not (tmp_path / 'run.csv').exists()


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
    shipped = yaml.safe_load((CONFIG / 'ck_scenario_4_3_joint_2.yaml').read_text())
    assert_same_tree(shipped, yaml.safe_load(fresh.read_text()), 'file')


def test_shrink_is_a_bisection_that_never_gives_up_silently():
    from fault_tolerant_planner.core.direct_fit import _shrink, SHRINK_HALVINGS
    from fault_tolerant_planner.core.verification import CoefficientCheck, Violation
    b = np.array([2.0, -1.0])
    breach = Violation('speed', 'lock-free run', 'joint_2', 1.0, 0.2, 0.1, 'rad/s')

    def check_of(limit: float):
        return lambda sweeps: CoefficientCheck(
            violations=() if sweeps['factor'] <= limit else (breach,))

    def sweep_all(weights: np.ndarray) -> dict:
        return {'factor': float(weights[0] / b[0])}

    factor, sweeps, check = _shrink(b, sweep_all, check_of(0.3))
    assert check.ok and sweeps['factor'] == factor
    assert 0.3 - 2.0 ** -SHRINK_HALVINGS < factor <= 0.3
    factor, sweeps, check = _shrink(b, sweep_all, check_of(-1.0))      # nothing passes
    assert not check.ok and check.reason == breach.message
    assert factor == sweeps['factor'] == 2.0 ** -SHRINK_HALVINGS


def test_direct_fit_converges_or_says_it_did_not(scenario_43):
    from fault_tolerant_planner.core.direct_fit import fit_direct, MAX_ITERATIONS
    sc = scenario_43
    args = (sc.arm, sc.path(), sc.start_configuration, [1])
    done = fit_direct(*args, threshold=sc.position_threshold)
    assert done.success and done.converged and done.reason == ''
    assert 1 < done.iterations < MAX_ITERATIONS and done.check.ok
    cut = fit_direct(*args, threshold=sc.position_threshold, iterations=2)
    assert not cut.success and not cut.converged and cut.iterations == 2
    assert cut.reason.startswith('b did not settle in 2 outer iterations (last relative '
                                 'change ')


def test_sample_set_says_when_no_c_is_feasible(scenario_43):
    from fault_tolerant_planner.core.sampling import sample_optimal_c
    sc = scenario_43
    path = sc.path()
    grid = np.linspace(-1e-3, 1e-3, 5)
    fine = sample_optimal_c(sc.arm, path, sc.start_configuration, (1,), np.array([60, 120]),
                            grid, sc.position_threshold)
    assert fine.success and fine.reason == ''
    late = sample_optimal_c(sc.arm, path, sc.start_configuration, (0,), np.array([60, 200]),
                            grid, sc.position_threshold)          # joint_1 at 10 s: none
    assert late.success and list(late.has_feasible) == [True, False]
    assert late.reason.endswith('at 1 of the 2 sampled lock times (first t_f = 10.00 s)')
    none = sample_optimal_c(sc.arm, path, sc.start_configuration, (2,), np.array([60, 200]),
                            grid, sc.position_threshold)          # joint_3: never
    assert not none.success and none.reason.endswith('at any')
