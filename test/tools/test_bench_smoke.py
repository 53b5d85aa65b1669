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
        'task', 'ours', 'baseline', 'ratio', 'target', 'met?']
    assert '4.3 sampling' in out.stdout and '4.4 sweep' in out.stdout
    assert 'tick rate_terms, full' in out.stdout
    assert 'tick rate_terms, joint 2 locked' in out.stdout
    assert 'first call on a new model' in out.stdout
