"""Shared fixtures: the paper's arm and scenarios, seeded configurations."""

from pathlib import Path

from fault_tolerant_planner.core.arm_file import load_arm_model
from fault_tolerant_planner.core.scenario import load_scenario
import numpy as np
import pytest

REPO = Path(__file__).resolve().parent.parent
"""The repository's root folder."""
CONFIG = REPO / 'config'


def assert_same_tree(shipped, fresh, where: str, *, rel: float = 1e-9) -> None:
    """
    Assert two parsed YAML files are the same: structure and text equal, numbers to ``rel``.

    Relative 1e-9 (and 1e-15 absolute) by default, because another BLAS or CPU may round
    differently.
    """
    if isinstance(shipped, dict):
        assert isinstance(fresh, dict) and list(shipped) == list(fresh), where
        for key in shipped:
            assert_same_tree(shipped[key], fresh[key], f'{where}.{key}', rel=rel)
    elif isinstance(shipped, list):
        assert isinstance(fresh, list) and len(shipped) == len(fresh), where
        for i, (a, b) in enumerate(zip(shipped, fresh)):
            assert_same_tree(a, b, f'{where}[{i}]', rel=rel)
    elif isinstance(shipped, float) and not isinstance(shipped, bool):
        assert fresh == pytest.approx(shipped, rel=rel, abs=1e-15), where
    else:
        assert shipped == fresh, where


@pytest.fixture(scope='session')
def arm():
    """Return the SSRMS-type arm of Table 1."""
    return load_arm_model(CONFIG / 'ssrms_arm.yaml')


@pytest.fixture(scope='session')
def scenario_42():
    """Section 4.2 scenario."""
    return load_scenario(CONFIG / 'scenario_4_2.yaml')


@pytest.fixture(scope='session')
def scenario_43():
    """Section 4.3 scenario."""
    return load_scenario(CONFIG / 'scenario_4_3.yaml')


@pytest.fixture
def configurations():
    """Twenty-four seeded random configurations, shape (24, 7), rad."""
    return np.random.default_rng(20261214).uniform(-np.pi, np.pi, (24, 7))


# --- ROS graph helpers -------------------------------------------------------------------

DOMAIN_BLOCK = 30
"""ROS domain ids a test run cycles through (10..99 hold three such blocks)."""

_DOMAIN: dict = {'block': None, 'lock': None, 'next': 0}


def _claim_domain_block() -> int:
    """
    Return the first id of a block of domain ids no other test run on this machine holds.

    Each run holds an ``flock`` on its block's file until it exits, so two suites run at once
    (or a suite and a benchmark) never share a domain. Without a free block: by process id.
    """
    import fcntl
    import os
    import tempfile
    for first in range(10, 100, DOMAIN_BLOCK):
        stream = open(os.path.join(tempfile.gettempdir(),
                                   f'fault_tolerant_planner_domains_{first}.lock'), 'w')
        try:
            fcntl.flock(stream, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            stream.close()
            continue
        _DOMAIN['lock'] = stream      # held for the life of this process
        return first
    return 10 + (os.getpid() % 9) * DOMAIN_BLOCK


def unique_domain_id() -> int:
    """Return a ROS domain id no other test of this run, nor another run, uses at the moment."""
    if _DOMAIN['block'] is None:
        _DOMAIN['block'] = _claim_domain_block()
    value = _DOMAIN['block'] + _DOMAIN['next'] % DOMAIN_BLOCK
    _DOMAIN['next'] += 1
    return value


def ros_child_env(domain_id: int) -> dict:
    """Environment of a child Python process on its own ROS domain, this machine only."""
    from ros_fixtures import child_env
    return child_env(ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', ROS_DOMAIN_ID=str(domain_id))


@pytest.fixture
def graph():
    """Yield a fresh private ROS graph, with its own rclpy Context, per test."""
    from graph_support import Graph
    g = Graph()
    yield g
    g.close()


def _run_demo(out, *extra):
    import json
    import subprocess
    import sys
    done = subprocess.run(
        [sys.executable, '-m', 'fault_tolerant_planner', 'demo', '--lock', 'joint_2', '--at',
         '6.0', '--out', str(out), '--json', *extra], capture_output=True, text=True,
        env=ros_child_env(unique_domain_id()), timeout=180)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout[done.stdout.index('{'):])


@pytest.fixture(scope='session')
def demo_runs(tmp_path_factory):
    """Run the main job twice (compensated and --c0): {name: (folder, summary)}."""
    root = tmp_path_factory.mktemp('demo')
    return {'compensated': (root / 'ck', _run_demo(root / 'ck')),
            'c0': (root / 'c0', _run_demo(root / 'c0', '--c0'))}
