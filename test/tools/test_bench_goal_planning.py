"""The goal-planning benchmark runs and prints its table (no timing is asserted)."""

import subprocess
import sys

from conftest import REPO

SCRIPT = REPO / 'bench' / 'bench_goal_planning.py'


def test_bench_quick_run_prints_precompute_and_goal_side_by_side():
    out = subprocess.run([sys.executable, str(SCRIPT), '--quick'], capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert [cell.strip() for cell in lines[0].split('|')] == [
        'task', 'T (s)', 'precompute paper', 'precompute direct', 'goal: first',
        'goal: median (best)', 'goal reduction', '<= 200 ms?', 'goal, before (numpy)']
    row = [cell.strip() for cell in lines[1].split('|')]
    assert row[0] == '4.3 path, joint_2' and row[1] == '12'
    # The goal's c(t) and precompute's direct one reduce the mean jump alike (two fits).
    direct, goal = float(row[3].split(', ')[1].rstrip('%')), float(row[6].rstrip('%'))
    assert abs(goal - direct) <= 0.2 and goal > 0
    assert row[2].split(', ')[1].endswith('%')
