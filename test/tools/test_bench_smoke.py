"""The offline benchmark script runs and prints its table (no timing is asserted)."""

import subprocess
import sys

from conftest import REPO

SCRIPT = REPO / 'bench' / 'bench_offline.py'


def test_bench_quick_run_prints_the_table():
    out = subprocess.run([sys.executable, str(SCRIPT), '--quick'], capture_output=True,
                         text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    header = out.stdout.splitlines()[0]
    assert [cell.strip() for cell in header.split('|')] == [
        'task', 'ours', 'before (numpy)', 'baseline', 'ratio', 'target', 'met?']
    assert '4.3 sampling' in out.stdout and '4.4 sweep' in out.stdout
    assert 'tick rate_terms, full' in out.stdout
    assert 'tick rate_terms, joint 2 locked' in out.stdout
    assert 'first call on a new model' in out.stdout


def test_bench_methods_quick_run_prints_every_method_for_both_arms():
    script = REPO / 'bench' / 'bench_methods.py'
    out = subprocess.run([sys.executable, str(script), '--quick'], capture_output=True,
                         text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    blocks = [block for block in out.stdout.split('\n\n') if 'random tasks' in block]
    assert [block.split(',')[0] for block in blocks] == ['SSRMS'] * 2 + ['Panda'] * 2
    for block in blocks:
        methods = [line.split('|')[0].strip() for line in block.splitlines()[2:]]
        assert methods == ['c0', 'paper', 'direct', 'exclude', 'null space (mean)',
                           'null space (worst)', 'null space (balanced)']
    # Each arm's shipped task first, as ftplanner methods prints it.
    assert out.stdout.count('the shipped task') == 4 and 'best: exclude' in out.stdout
    # One candidate: the exclusion policy is feasible on the task and beats c = 0.
    exclude = blocks[0].splitlines()[5].split('|')
    assert exclude[5].strip() == '1/1' and float(exclude[1].strip().rstrip('%')) > 50
