"""The Panda task as shipped: its c(t) file is what precompute writes, and the demo runs it."""

import json
import subprocess
import sys

from conftest import assert_same_tree, CONFIG, ros_child_env, unique_domain_id
from fault_tolerant_planner.core.coefficient_file import load_coefficient_file
from fault_tolerant_planner.core.delayed_lock import simulate_loop
from fault_tolerant_planner.core.direct_fit import SETTLED
from fault_tolerant_planner.core.scenario import load_scenario
from fault_tolerant_planner.tools.cli import main
import numpy as np
import pytest
import yaml

SCENARIO = CONFIG / 'scenario_panda.yaml'
CK = CONFIG / 'ck_scenario_panda_panda_joint4.yaml'
JOINT = 'panda_joint4'


def test_shipped_panda_coefficient_file_is_the_whole_regenerated_file(tmp_path):
    fresh = tmp_path / 'ck.yaml'
    assert main(['precompute', '--scenario', str(SCENARIO), '--joint', JOINT, '--method',
                 'direct', '--out', str(fresh), '--quiet']) == 0
    shipped, regenerated = yaml.safe_load(CK.read_text()), yaml.safe_load(fresh.read_text())
    # The direct method's b is defined to its stopping rule (||b_new - b|| <= SETTLED ||b||):
    # on another CPU, rounding moves it by about 2e-5 of ||b|| (measured), its figures by
    # 1e-7 and its mean jump by 1e-9. Everything else is the same to the letter.
    b_shipped, b_fresh = (np.array(d['bernstein'].pop('weights'))
                          for d in (shipped, regenerated))
    assert np.linalg.norm(b_fresh - b_shipped) <= SETTLED * np.linalg.norm(b_shipped)
    # How many outer iterations reach the stopping rule is not part of what the method
    # defines: rounding of another order of operations took 4 instead of 5 here.
    iterations = [d['fit'].pop('iterations') for d in (shipped, regenerated)]
    assert all(1 <= count <= 30 for count in iterations)
    assert_same_tree(shipped, regenerated, 'file', rel=1e-6)
    assert regenerated['verification'][JOINT]['avg_jump_after'] == pytest.approx(
        shipped['verification'][JOINT]['avg_jump_after'], rel=1e-8)
    # It is made for this scenario and joint (fingerprints), and it reduces the mean jump.
    ck = load_coefficient_file(CK, scenario=load_scenario(SCENARIO), locked_joint=JOINT)
    assert not ck.no_gain


@pytest.mark.graph
@pytest.mark.slow
def test_demo_runs_the_panda_task_with_its_c_t(tmp_path):
    done = subprocess.run(
        [sys.executable, '-m', 'fault_tolerant_planner', 'demo', '--scenario', str(SCENARIO),
         '--lock', JOINT, '--at', '3.0', '--ck', str(CK), '--out', str(tmp_path / 'run'),
         '--json'], capture_output=True, text=True, env=ros_child_env(unique_domain_id()),
        timeout=180)
    assert done.returncode == 0, done.stderr[-3000:]
    result = json.loads(done.stdout[done.stdout.index('{'):])
    assert set(result['exit_codes'].values()) == {0}
    scenario = load_scenario(SCENARIO)
    assert np.all(np.array(result['max_deviation_m']) < scenario.position_threshold)
    assert result['jump_norm_rad_s'] == pytest.approx(result['predicted_jump_norm_rad_s'],
                                                      rel=0.1)
    # The same late switch without compensation jumps more (step-by-step model, c = 0).
    path = scenario.path()
    uncompensated = simulate_loop(
        scenario.arm, path, scenario.start_configuration, np.zeros(path.n_steps + 1),
        gain=result['feedback_gain'], locked=(scenario.arm.joint_index(JOINT),),
        lock_step=result['lock_tick'], delay_steps=result['switch_delay_ticks'])
    assert result['jump_norm_rad_s'] < 0.8 * np.linalg.norm(uncompensated.jump)
