"""Beyond the paper: direct c(t), unknown joint, report; each claim checked on 4.3."""

import json
import subprocess
import sys

from conftest import REPO
from fault_tolerant_planner.core.coefficient_file import load_coefficient_file
from fault_tolerant_planner.core.direct_fit import bernstein_basis, fit_direct
from fault_tolerant_planner.core.online_planner import OnlinePlanner
from fault_tolerant_planner.core.sweep import lock_sweep
from fault_tolerant_planner.core.trajectory import simulate
from fault_tolerant_planner.tools.cli import main
import numpy as np
import pytest


def test_bernstein_basis_meets_eq_32_and_sums_to_the_bump():
    t = np.linspace(0, 12, 97)
    basis = bernstein_basis(t, 12.0, 6)
    np.testing.assert_allclose(basis.sum(axis=1), (t / 12) * (1 - t / 12), atol=1e-15)
    np.testing.assert_array_equal(basis[[0, -1]], 0.0)


@pytest.fixture(scope='module')
def direct(scenario_43):
    sc = scenario_43
    return fit_direct(sc.arm, sc.path(), sc.start_configuration, [1],
                      threshold=sc.position_threshold)


def test_direct_c_beats_the_paper_method_without_a_new_jump(direct, scenario_43):
    sc = scenario_43
    path = sc.path()
    before, after = direct.uncompensated[1], direct.sweeps[1]
    assert 1 - after.average_jump / before.average_jump >= 0.85
    assert np.all(after.max_deviation <= sc.position_threshold)
    # A lock-free run gets no step larger than the uncompensated planner's own.
    assert after.healthy_max_step <= 1.01 * before.healthy_max_step
    # The sweep is exact: a single run at one lock time agrees.
    c = direct.function(path.times)
    run = simulate(sc.arm, path, sc.start_configuration, c, locked=(1,), lock_step=77)
    np.testing.assert_allclose(after.jump[76], run.jump, atol=1e-15)
    np.testing.assert_allclose(direct.function([0.0, 12.0]), 0.0, atol=1e-18)


def test_worst_case_objective(direct, scenario_43):
    sc = scenario_43
    worst = fit_direct(sc.arm, sc.path(), sc.start_configuration, [1],
                       threshold=sc.position_threshold, objective='max')
    assert worst.objective == 'max'
    # It minimises the worst lock, so it does no worse there than the mean objective.
    assert worst.sweeps[1].jump_norm.max() <= direct.sweeps[1].jump_norm.max() * (1 + 1e-6)
    assert worst.sweeps[1].jump_norm.max() < 0.2 * worst.uncompensated[1].jump_norm.max()
    with pytest.raises(ValueError):
        fit_direct(sc.arm, sc.path(), sc.start_configuration, [1], objective='median')


def test_direct_file_round_trip_and_planner_use(direct, scenario_43, tmp_path):
    sc = scenario_43
    out = tmp_path / 'direct.yaml'
    assert main(['precompute', '--scenario', 'scenario_4_3.yaml', '--method', 'direct',
                 '--out', str(out)]) == 0
    loaded = load_coefficient_file(out, scenario=sc, locked_joint='joint_2')
    path = sc.path()
    assert loaded.method == 'direct'
    np.testing.assert_allclose(loaded.function(path.times), direct.function(path.times),
                               rtol=1e-9, atol=1e-15)
    run = simulate(sc.arm, path, sc.start_configuration, loaded.function(path.times))
    planner = OnlinePlanner(sc.arm, path, loaded.function, period_s=path.dt)
    for s in range(path.n_steps):               # tick by tick, as the node runs it
        np.testing.assert_allclose(planner.step(s, run.q[s]).velocity, run.qd[s + 1],
                                   atol=1e-15)


def test_unknown_joint_file_and_bad_combinations(tmp_path, capsys):
    # On 4.3 the shared c(t) makes joint_2's locks worse: no gain, written only on request.
    out = tmp_path / 'any.yaml'
    assert main(['precompute', '--method', 'direct', '--joint', 'any', '--allow-no-gain',
                 '--out', str(out)]) == 4
    loaded = load_coefficient_file(out, locked_joint='joint_6')      # any joint accepted
    assert loaded.locked_joint == 'any' and loaded.no_gain
    assert set(loaded.data['joints_left_out']) == {'joint_1', 'joint_3', 'joint_4'}
    capsys.readouterr()
    assert main(['precompute', '--joint', 'any', '--out', str(tmp_path / 'x.yaml')]) == 2
    assert 'needs --method direct' in capsys.readouterr().err
    assert main(['precompute', '--method', 'direct', '--joint', 'any', '--weights',
                 'joint_9=1', '--out', str(tmp_path / 'y.yaml')]) == 2


def test_joint_weights_steer_the_unknown_joint_c(scenario_43):
    sc = scenario_43
    path = sc.path()
    mostly_2 = fit_direct(sc.arm, path, sc.start_configuration, [1, 5],
                          joint_weights=np.array([1.0, 1e-3]), iterations=3)
    mostly_6 = fit_direct(sc.arm, path, sc.start_configuration, [1, 5],
                          joint_weights=np.array([1e-3, 1.0]), iterations=3)
    zero = np.zeros(path.n_steps + 1)
    base_2 = lock_sweep(sc.arm, path, sc.start_configuration, zero, (1,)).average_jump
    assert mostly_2.sweeps[1].average_jump < mostly_6.sweeps[1].average_jump < base_2 * 1.5
    assert mostly_6.sweeps[5].average_jump < mostly_2.sweeps[5].average_jump


@pytest.mark.slow   # the whole report in a child process, about 20 s
def test_report_command():
    done = subprocess.run([sys.executable, '-m', 'fault_tolerant_planner', 'report',
                           '--json'], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    figures = json.loads(done.stdout)
    methods = figures['methods']
    assert methods['direct']['avg_reduction'] >= 0.85 > methods['paper']['avg_reduction']
    assert (methods['direct']['healthy_max_step_change']
            < methods['paper']['healthy_max_step_change'])
    for name, row in figures['joints'].items():
        assert row['recoverable'] == (name not in figures['joints_left_out_of_unknown'])
        if row['recoverable']:
            assert row['gives_up'] == pytest.approx(row['own_reduction']
                                                    - row['unknown_joint_reduction'])
    # The per-joint table of 4.3: a reduction where precompute writes a file, else the reason.
    joints = figures['joints']
    assert joints['joint_2']['paper']['status'] == joints['joint_2']['direct']['status'] == 'ok'
    assert joints['joint_2']['direct']['avg_reduction'] >= 0.85
    for name in ('joint_3', 'joint_4'):
        assert joints[name]['direct']['status'] == 'infeasible'
        assert 'c = 0 fails as well' in joints[name]['direct']['reason']
    assert joints['joint_6']['paper']['status'] == 'infeasible'
    assert 'segment point' in joints['joint_6']['paper']['reason']
    assert all('does not move the end-effector' in joints['joint_7'][m]['reason']
               for m in ('paper', 'direct'))
    assert figures['unknown_joint']['status'] == 'no_gain'
    # The README's tables are this output.
    readme = ' '.join((REPO / 'README.md').read_text(
        encoding='utf-8').split())
    for name, row in joints.items():
        cells = [f'{100 * row[m]["avg_reduction"]:.1f} % / {100 * row[m]["max_reduction"]:.1f} %'
                 .replace('-', '\N{MINUS SIGN}') if row[m]['status'] == 'ok' else '—'
                 for m in ('paper', 'direct')]
        assert f'| {name} | {cells[0]} | {cells[1]} |' in readme, name
    direct = methods['direct']
    assert (f'| direct: c(t) optimised for eq. (30) | {direct["avg_jump"]:.3e} | '
            f'{direct["max_jump"]:.3e} | {100 * direct["avg_reduction"]:.1f} % |'
            ).replace('e-03', 'e-3') in readme
    delays = figures['detection_delay']
    assert [d['delay_ticks'] for d in delays] == [0, 1, 2, 3, 5]
    deviations = [d['max_position_deviation_m'] for d in delays]
    assert deviations == sorted(deviations)
    open_loop, closed = figures['drift']['K=0'], figures['drift']['K=5']
    assert closed['healthy_max_deviation_m'] <= 1e-3 and closed['locked_max_deviation_m'] <= 1e-3
    assert open_loop['locked_max_deviation_m'] > 5e-3
    assert closed['avg_jump'] == pytest.approx(open_loop['avg_jump'], rel=0.1)
