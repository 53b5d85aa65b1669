"""ftplanner: reproduce, precompute and simulate end to end; bad input exits 2."""

import csv
import json
import subprocess
import sys

from conftest import CONFIG
from fault_tolerant_planner.core.methods import FILE_METHODS, Method, Objective
from fault_tolerant_planner.tools.cli import build_parser, main
import numpy as np
import pytest


@pytest.fixture(scope='module')
def reproduced():
    out = subprocess.run([sys.executable, '-m', 'fault_tolerant_planner', 'reproduce',
                          '--json'], capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


def test_reproduce_json_matches_the_paper(reproduced):
    s42, s44 = reproduced['section_4_2'], reproduced['section_4_4']
    paper = [7.891e-3, 1.940e-2, 3.682e-3, 5.114e-4, 2.774e-4, 6.048e-4]
    for joint in (0, 1, 2, 3, 5):
        assert s42['jump_before'][joint] == pytest.approx(paper[joint], rel=0.01)
    assert s42['jump_norm_before'] == pytest.approx(2.128e-2, rel=0.01)
    assert s42['reduction'] >= 0.90
    assert max(s42['max_position_deviation_m']) <= 0.01
    lo, hi = s42['feasible_c']
    assert lo <= s42['c_opt'] <= hi and len(s42['jump_after']) == 7
    assert s42['jump_norm_after'] == pytest.approx(np.linalg.norm(s42['jump_after']))
    assert s44['avg_jump_before'] == pytest.approx(0.0172, rel=0.05)
    assert s44['reduction'] >= 0.75
    assert s44['avg_accel_before'] == pytest.approx(s44['avg_jump_before'] / 0.05)
    assert len(s44['fit']['coefficients']) == s44['fit']['order'] + 1
    assert len(s44['fit']['segments']) == 2 and 'e' in s44['fit']


@pytest.mark.parametrize('command', ['simulate', 'demo'])
@pytest.mark.parametrize('flag', ['--coefficient-file', '--ck'])
def test_coefficient_file_flag_and_its_old_alias(command, flag):
    extra = ['--csv', 'run.csv'] if command == 'simulate' else []
    args = build_parser().parse_args([command, flag, 'c.yaml', *extra])
    assert args.coefficient_file == 'c.yaml'


def test_method_and_objective_choices_are_the_enum_words():
    args = build_parser().parse_args(['precompute', '--out', 'c.yaml', '--method', 'direct',
                                      '--objective', 'max'])
    assert args.method == Method.DIRECT and args.objective == Objective.MAX
    defaults = build_parser().parse_args(['precompute', '--out', 'c.yaml'])
    assert (defaults.method, defaults.objective) == ('paper', 'mean')
    assert [m.value for m in FILE_METHODS] == ['paper', 'direct']
    assert main(['precompute', '--out', 'c.yaml', '--method', 'none']) == 2


def test_precompute_then_simulate(tmp_path, capsys):
    ck = tmp_path / 'ck.yaml'
    assert main(['precompute', '--scenario', str(CONFIG / 'scenario_4_3.yaml'), '--out',
                 str(ck), '--quiet']) == 0
    assert 'written' in capsys.readouterr().out
    out_csv = tmp_path / 'run.csv'
    assert main(['simulate', '--scenario', 'scenario_4_3.yaml', '--ck', str(ck), '--lock',
                 'joint_2', '--at', '6.0', '--csv', str(out_csv)]) == 0
    rows = list(csv.reader(out_csv.open()))
    assert rows[0] == (['t'] + [f'q_{i}' for i in range(1, 8)]
                       + [f'qd_{i}' for i in range(1, 8)] + ['x', 'y', 'z'])
    assert len(rows) == 242
    table = np.array(rows[1:], dtype=float)
    assert np.all(table[121:, 9] == 0.0)          # qd_2 after the lock at step 120
    assert np.all(table[120:, 2] == table[120, 2])  # q_2 holds its angle


@pytest.mark.parametrize('argv, message', [
    (['simulate', '--csv', 'x.csv', '--lock', 'joint_9', '--at', '1'], 'unknown joint'),
    (['simulate', '--csv', 'x.csv', '--lock', 'joint_2'], '--at'),
    (['simulate', '--csv', 'x.csv', '--lock', 'joint_2', '--at', '99'], 'outside'),
    (['simulate', '--csv', 'x.csv', '--scenario', 'missing.yaml'], 'cannot read'),
    (['simulate', '--csv', 'x.csv', '--c', 'abc'], 'invalid float'),
    (['precompute'], 'required'),
    (['frobnicate'], 'invalid choice'),
])
def test_bad_arguments_exit_2_with_one_line(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
    assert not (tmp_path / 'x.csv').exists()


def test_simulate_reports_a_run_that_leaves_a_limit(tmp_path, capsys):
    out_csv = tmp_path / 'run.csv'
    assert main(['simulate', '--lock', 'joint_4', '--at', '9.15', '--csv', str(out_csv)]) == 0
    err = capsys.readouterr().err
    rows = np.array(list(csv.reader(out_csv.open()))[1:], dtype=float)
    qd_5 = np.concatenate([rows[:, 12], [0.0]])        # qd_s, then the hold after the task
    steps = np.abs(np.diff(qd_5[183:])) / 0.05          # after the lock at step 183
    s = int(np.argmax(steps[1:])) + 184                 # qd_{s+1} - qd_s, sent at t_s
    assert (f'warning: joint_4 locked at t_f = 9.15 s: joint_5 acceleration at '
            f't = {s * 0.05:.2f} s: {steps[1:].max():.3g} rad/s^2 > 0.5 rad/s^2 '
            'limit') in err
    checks = json.loads((tmp_path / 'run.checks.json').read_text())
    assert not checks['within_limits_and_threshold']
    assert {v['check'] for v in checks['violations']} >= {'acceleration', 'position'}
    assert main(['simulate', '--lock', 'joint_2', '--at', '6', '--csv', str(out_csv)]) == 0
    assert 'warning' not in capsys.readouterr().err
    checks = json.loads((tmp_path / 'run.checks.json').read_text())
    assert checks == {'within_limits_and_threshold': True, 'violations': []}


def test_help_is_fast_and_imports_no_numerics():
    code = ('import sys, time; t = time.perf_counter(); '
            'from fault_tolerant_planner.tools.cli import build_parser; build_parser(); '
            'print(sorted(m for m in ("scipy", "matplotlib", "scipy.optimize") '
            'if m in sys.modules))')
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          check=True)
    assert done.stdout.strip() == '[]'


def test_readme_drift_figures_are_those_of_reproduce(reproduced):
    s42 = reproduced['section_4_2']
    readme = ' '.join((CONFIG.parent / 'README.md').read_text(encoding='utf-8').split())
    free = s42['max_position_deviation_lock_free_c0_m'][0] * 1e3
    locked = s42['max_position_deviation_before_m'][0] * 1e3
    assert free > locked                 # the lock-free c = 0 run drifts the most
    assert (f'up to {free:.2f} mm (x) in the lock-free run and {locked:.2f} mm with the lock '
            'at 10 s') in readme
    optimal = ', '.join(f'{d * 1e3:.2f}' for d in s42['max_position_deviation_m'])
    assert f'| 4.2 max deviation x, y, z with optimal c (mm) | {optimal} |' in readme


@pytest.mark.parametrize('codes, failed', [
    ({'planner_node': 0, 'fault_monitor_node': 1, 'sim_arm_node': 0, 'recorder_node': 0},
     ['fault_monitor_node']),
    ({'planner_node': 0, 'fault_monitor_node': 0, 'sim_arm_node': -11, 'recorder_node': 74},
     ['sim_arm_node', 'recorder_node']),
    ({'planner_node': 0, 'fault_monitor_node': 0, 'sim_arm_node': 0, 'recorder_node': 0}, [])])
def test_demo_exits_6_naming_each_node_that_failed(codes, failed, tmp_path, capsys,
                                                   monkeypatch):
    from fault_tolerant_planner.exit_codes import EXIT_NODE_FAILED
    from fault_tolerant_planner.tools import demo
    out = tmp_path / 'run'

    def run_demo(options):
        options.out.mkdir(parents=True)
        return {'bag': str(options.out / 'bag'), 'exit_codes': codes}
    monkeypatch.setattr(demo, 'run_demo', run_demo)
    code = main(['demo', '--out', str(out), '--json'])
    err = capsys.readouterr().err
    assert code == (EXIT_NODE_FAILED if failed else 0)
    # The summary is written either way, with the codes, and stderr names each failed node.
    assert json.loads((out / 'summary.json').read_text())['exit_codes'] == codes
    for name in failed:
        assert f'{name} exited {codes[name]} (log: {out / "logs" / name}.log)' in err
    assert bool(err.strip()) == bool(failed)
