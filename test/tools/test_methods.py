"""``ftplanner methods``: every method side by side, its JSON, and its c0 row replayed."""

import json

from fault_tolerant_planner.core.trajectory import simulate
from fault_tolerant_planner.tools.cli import main
import numpy as np
import pytest

KEYS = {'name', 'mean_jump_rad_s', 'worst_jump_rad_s', 'mean_reduction', 'worst_reduction',
        'mean_added_jump_rad_s', 'worst_added_jump_rad_s', 'mean_added_reduction',
        'worst_added_reduction', 'feasible', 'reason', 'min_manipulability',
        'planning_time_s', 'policy'}


@pytest.fixture(scope='module')
def joint_2_methods():
    """Return the JSON of ``ftplanner methods`` on 4.3 for joint_2."""
    import contextlib
    import io
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(['methods', '--scenario', 'scenario_4_3.yaml', '--joints', 'joint_2',
                     '--json'])
    assert code == 0
    return json.loads(out.getvalue())


def test_json_has_every_method_and_the_best(joint_2_methods):
    rows = joint_2_methods['methods']
    assert [row['name'].split(':')[0] for row in rows] == [
        'c0', 'paper', 'direct', 'exclude', 'null space (mean)', 'null space (worst)',
        'null space (balanced)']
    assert all(set(row) == KEYS for row in rows)
    by_name = {row['name']: row for row in rows}
    # The paper's and the direct c(t) as the README's per-joint table has them.
    assert by_name['paper']['mean_reduction'] == pytest.approx(0.788, abs=0.001)
    assert by_name['direct']['mean_reduction'] == pytest.approx(0.900, abs=0.001)
    exclude = by_name['exclude']
    assert exclude['feasible'] and exclude['mean_added_jump_rad_s'] == 0.0
    assert exclude['mean_reduction'] > by_name['direct']['mean_reduction']
    assert joint_2_methods['best'] in ('exclude', 'null space (mean): exclude')


def test_c0_row_agrees_with_simulate_replayed_at_every_lock_step(scenario_43, joint_2_methods):
    sc = scenario_43
    path = sc.path()
    jumps = [np.linalg.norm(simulate(sc.arm, path, sc.start_configuration, 0.0, locked=(1,),
                                     lock_step=f).jump) for f in range(1, path.n_steps + 1)]
    zero = joint_2_methods['methods'][0]
    assert zero['mean_jump_rad_s'] == pytest.approx(np.mean(jumps), rel=1e-12)
    assert zero['worst_jump_rad_s'] == pytest.approx(np.max(jumps), rel=1e-12)


@pytest.mark.parametrize('args, message', [
    (['--joints', 'joint_9'], 'joint_9'),
    (['--joints', 'joint_2,joint_2'], 'twice'),
    (['--joints', 'joint_1,joint_2', '--weights', '1'], 'one number per joint'),
])
def test_bad_arguments_exit_2_naming_the_problem(args, message, capsys):
    assert main(['methods', '--scenario', 'scenario_4_3.yaml'] + args) == 2
    assert message in capsys.readouterr().err


def test_readme_rows_for_joint_2_are_this_output(joint_2_methods):
    from conftest import REPO
    readme = ' '.join((REPO / 'README.md').read_text(encoding='utf-8').split())
    rows = {row['name']: row for row in joint_2_methods['methods']}

    def pct(value):
        return f'{100 * value:.1f} %'

    for name in ('paper', 'direct'):
        row = rows[name]
        jump = f'{row["mean_jump_rad_s"]:.3e}'.replace('e-03', 'e-3')
        assert (f'| | {name} | {jump} | {pct(row["mean_reduction"])} | '
                f'{pct(row["worst_reduction"])} | {pct(row["mean_added_reduction"])} | yes |'
                ) in readme, name
    row = rows['exclude']
    jump = f'{row["mean_jump_rad_s"]:.3e}'.replace('e-04', 'e-4')
    assert (f'| | **exclude** | {jump} | **{pct(row["mean_reduction"])}** | '
            f'{pct(row["worst_reduction"])} | **100 %** |') in readme
