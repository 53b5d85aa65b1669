"""The method on a URDF arm: the Panda scenario loads through the arm file and runs."""

import json

from fault_tolerant_planner.core.kinematics import forward_kinematics
from fault_tolerant_planner.core.scenario import load_scenario
from fault_tolerant_planner.core.trajectory import simulate
from fault_tolerant_planner.tools.cli import main
import numpy as np
from urdf_support import CONFIG


def test_panda_scenario_names_a_urdf_arm_and_stays_inside_its_limits():
    scenario = load_scenario(CONFIG / 'scenario_panda.yaml')
    arm = scenario.arm
    assert arm.convention == 'urdf' and arm.tip_link == 'panda_hand_tcp'
    assert arm.joint_names[scenario.lock_index] == 'panda_joint2'
    np.testing.assert_allclose(arm.acceleration_limit, [15, 7.5, 10, 12.5, 15, 20, 20])
    path = scenario.path()
    run = simulate(arm, path, scenario.start_configuration, 0.0)
    assert np.all(run.q >= arm.position_lower) and np.all(run.q <= arm.position_upper)
    assert np.all(np.abs(run.qd) <= arm.velocity_limit)
    assert np.all(np.abs(run.deviation) <= scenario.position_threshold)
    np.testing.assert_allclose(forward_kinematics(arm, run.q[-1]), scenario.target_position,
                               atol=0.01)


def test_simulate_runs_the_panda_scenario_with_a_lock(tmp_path, capsys):
    csv = tmp_path / 'run.csv'
    assert main(['simulate', '--scenario', 'scenario_panda.yaml', '--lock', 'panda_joint2',
                 '--at', '3.0', '--csv', str(csv)]) == 0
    assert 'jump at the lock' in capsys.readouterr().out
    rows = np.loadtxt(csv, delimiter=',', skiprows=1)
    assert rows.shape[1] == 1 + 7 + 7 + 3
    lock_step = int(round(3.0 / 0.05))
    q2 = rows[:, 2]                                  # columns t, q_1, q_2, ...
    np.testing.assert_array_equal(q2[lock_step:], q2[lock_step])
    assert np.ptp(q2[:lock_step]) > 0.01
    checks = json.loads(csv.with_suffix('.checks.json').read_text())
    assert checks['within_limits_and_threshold'] is True
