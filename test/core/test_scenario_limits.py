"""A scenario's overrides of the arm's limits and its start configuration by joint name."""

from conftest import CONFIG
from fault_tolerant_planner.core.arm_file import load_arm_model
from fault_tolerant_planner.core.errors import ConfigError, InfeasibleScenarioError
from fault_tolerant_planner.core.scenario import scenario_from_dict
from fault_tolerant_planner.core.trajectory import simulate
import numpy as np
import pytest
import yaml

READY_DEG = [0.0, -45.0, 0.0, -135.0, 0.0, 90.0, 45.0]     # Franka's "ready" pose


@pytest.fixture(scope='module')
def urdf_arm():
    """Return the Panda arm as its arm file gives it (URDF limits)."""
    return load_arm_model(CONFIG / 'panda_arm.yaml')


def _data(**changes) -> dict:
    data = yaml.safe_load((CONFIG / 'scenario_panda.yaml').read_text())
    data.update(changes)
    return data


def _load(data: dict, *, check_task: bool = False):
    return scenario_from_dict(data, base_dir=CONFIG, source='test.yaml', check_task=check_task)


def test_the_shipped_start_by_name_is_the_ready_pose_in_joint_order(urdf_arm):
    scenario = _load(_data(), check_task=True)
    np.testing.assert_array_equal(scenario.start_configuration, np.deg2rad(READY_DEG))
    listed = _load(_data(start_configuration_deg=READY_DEG))
    assert listed.path_fingerprint() == scenario.path_fingerprint()
    shuffled = dict(reversed(list(zip(urdf_arm.joint_names, READY_DEG))))
    assert _load(_data(start_configuration_deg=shuffled)).path_fingerprint() == \
        scenario.path_fingerprint()
    by_rad = {name: float(np.deg2rad(v)) for name, v in zip(urdf_arm.joint_names, READY_DEG)}
    data = _data(start_configuration_rad=by_rad)
    del data['start_configuration_deg']
    np.testing.assert_allclose(_load(data).start_configuration, scenario.start_configuration,
                               rtol=0, atol=1e-15)


@pytest.mark.parametrize('change, words', [
    (lambda start: start.pop('panda_joint3'), ["missing joints ['panda_joint3']"]),
    (lambda start: start.update(elbow=0.0), ["unknown joints ['elbow']"]),
    (lambda start: (start.pop('panda_joint1'), start.update(joint_1=0.0)),
     ["missing joints ['panda_joint1']", "unknown joints ['joint_1']"]),
    (lambda start: start.update(panda_joint2='up'), ['start_configuration_deg.panda_joint2']),
    (lambda start: start.update(panda_joint4=0.0), ['panda_joint4 = 0 is outside']),
])
def test_a_bad_start_by_name_is_one_line_naming_the_field(change, words):
    data = _data()
    change(data['start_configuration_deg'])
    with pytest.raises(ConfigError) as error:
        _load(data)
    text = str(error.value)
    assert '\n' not in text and text.startswith('test.yaml: start_configuration_deg')
    for word in words:
        assert word in text


def test_limits_override_one_value_for_all_or_by_joint_name(urdf_arm):
    arm = _load(_data(limits={
        'velocity_limit': 0.8, 'acceleration_limit': {'panda_joint4': 5.0},
        'position_limits_deg': {'panda_joint4': [-170.0, None], 'panda_joint6': [0.0, 200.0]},
    })).arm
    np.testing.assert_array_equal(arm.velocity_limit, np.full(7, 0.8))
    expected = urdf_arm.acceleration_limit.copy()
    expected[3] = 5.0
    np.testing.assert_array_equal(arm.acceleration_limit, expected)
    lower, upper = urdf_arm.position_lower.copy(), urdf_arm.position_upper.copy()
    lower[3], lower[5], upper[5] = np.deg2rad([-170.0, 0.0, 200.0])
    np.testing.assert_array_equal(arm.position_lower, lower)
    np.testing.assert_array_equal(arm.position_upper, upper)
    assert arm.fingerprint() == urdf_arm.fingerprint()      # kinematics unchanged
    every = _load(_data(limits={'position_limits_rad': [-3.0, 3.0]})).arm
    assert np.all(every.position_lower == -3.0) and np.all(every.position_upper == 3.0)


@pytest.mark.parametrize('limits, field', [
    ({'speed_limit': 1.0}, 'limits.speed_limit'),
    ({'velocity_limit': {'elbow': 1.0}}, 'limits.velocity_limit.elbow'),
    ({'velocity_limit': 0.0}, 'limits.velocity_limit'),
    ({'acceleration_limit': {'panda_joint2': -1.0}}, 'limits.acceleration_limit.panda_joint2'),
    ({'acceleration_limit': 'fast'}, 'limits.acceleration_limit'),
    ({'position_limits_deg': {'panda_joint4': [-10.0, -20.0]}},
     'limits.position_limits_deg.panda_joint4'),
    ({'position_limits_deg': {'panda_joint4': [None, -177.0]}},
     'limits.position_limits_deg.panda_joint4'),
    ({'position_limits_deg': {'panda_joint4': -10.0}},
     'limits.position_limits_deg.panda_joint4'),
    ({'position_limits_rad': [-1.0, 'x']}, 'limits.position_limits_rad[1]'),
    ({'position_limits_deg': [-1.0, 1.0], 'position_limits_rad': [-1.0, 1.0]},
     'limits.position_limits_deg'),
    ([1.0], 'limits'),
])
def test_bad_limit_overrides_are_one_line_naming_the_field(limits, field):
    with pytest.raises(ConfigError) as error:
        _load(_data(limits=limits))
    assert error.value.field == field and '\n' not in str(error.value)


def test_a_limit_the_c0_path_breaks_makes_the_scenario_infeasible(urdf_arm):
    plain = _load(_data())
    run = simulate(plain.arm, plain.path(), plain.start_configuration, 0.0)
    top = float(np.rad2deg(run.q[:, 2].max()))               # panda_joint3, independent
    data = _data(limits={'position_limits_deg': {'panda_joint3': [None, 0.5 * top]}})
    with pytest.raises(InfeasibleScenarioError) as error:
        _load(data, check_task=True)
    assert error.value.field == 'path'
    assert 'lock-free run: panda_joint3 angle at t = ' in str(error.value)
    assert 'upper limit' in str(error.value)
    _load(_data(limits={'position_limits_deg': {'panda_joint3': [None, top + 1.0]}}),
          check_task=True)
