"""Scenario validation and the c_k(t) file: round trip and refusal of mismatched files."""

from dataclasses import replace

from conftest import CONFIG
from fault_tolerant_planner.core.coefficient_file import (
    coefficient_file_data, load_coefficient_file, write_coefficient_file)
from fault_tolerant_planner.core.errors import ConfigError
from fault_tolerant_planner.core.fitting import fit_coefficient_function
from fault_tolerant_planner.core.sampling import sample_lock_steps, sample_optimal_c
from fault_tolerant_planner.core.scenario import load_scenario, scenario_from_dict
import numpy as np
import pytest
import yaml


def _scenario_data():
    return yaml.safe_load((CONFIG / 'scenario_4_3.yaml').read_text())


def test_paper_scenarios(scenario_42, scenario_43):
    assert scenario_42.path().n_steps == 400 and scenario_43.path().n_steps == 240
    assert scenario_42.lock_step == 200 and scenario_42.lock_index == 1
    np.testing.assert_allclose(np.rad2deg(scenario_43.start_configuration)[:2],
                               [-61.5146, -176.3220])
    grid = scenario_43.c_search.grid()
    assert 0.0 in grid and len(grid) >= 400


@pytest.mark.parametrize('edit, field', [
    (lambda d: d.pop('duration'), 'duration'),
    (lambda d: d.update(blend_time=8.0), 'blend_time'),
    (lambda d: d.update(start_configuration_deg=[0, 1]), 'start_configuration_deg'),
    (lambda d: d.update(start_configuration_rad=[0] * 7), 'start_configuration_deg'),
    (lambda d: d['lock'].update(joint='joint_9'), 'lock.joint'),
    (lambda d: d['lock'].update(time=13.0), 'lock.time'),
    (lambda d: d.update(position_threshold=[0.01, 0, 0.01]), 'position_threshold'),
    (lambda d: d['c_search'].update(step=0), 'c_search.step'),
    (lambda d: d['sampling'].update(failure_times=0), 'sampling.failure_times'),
    (lambda d: d.update(target_position='far'), 'target_position'),
    (lambda d: d.update(arm='no_such_arm.yaml'), 'file'),
])
def test_bad_scenario_names_the_field(edit, field):
    data = _scenario_data()
    edit(data)
    with pytest.raises(ConfigError) as info:
        scenario_from_dict(data, base_dir=CONFIG, source='s.yaml')
    assert info.value.field == field


@pytest.fixture(scope='module')
def ck_file(tmp_path_factory, scenario_43):
    sc = scenario_43
    path = sc.path()
    samples = sample_optimal_c(sc.arm, path, sc.start_configuration, (1,),
                               sample_lock_steps(path.n_steps, 10),
                               np.linspace(-1.5e-3, 1.5e-3, 61), sc.position_threshold)
    fit = fit_coefficient_function(samples, t0=0.0, te=path.duration, order=5)
    out = tmp_path_factory.mktemp('ck') / 'ck.yaml'
    write_coefficient_file(out, coefficient_file_data(sc, samples, fit))
    return out, fit


def test_coefficient_file_round_trip(ck_file, scenario_43):
    out, fit = ck_file
    loaded = load_coefficient_file(out, scenario=scenario_43, locked_joint='joint_2')
    times = scenario_43.path().times
    np.testing.assert_array_equal(loaded.function(times), fit.function(times))
    assert loaded.locked_joint == 'joint_2' and loaded.method == 'paper'
    assert loaded.data['units']['c'] == 'rad^2/(m^3 s)'


def test_coefficient_file_for_another_joint_arm_or_path(ck_file, scenario_43, scenario_42):
    out, _ = ck_file
    with pytest.raises(ConfigError, match='locked_joint'):
        load_coefficient_file(out, scenario=scenario_43, locked_joint='joint_3')
    with pytest.raises(ConfigError, match='path.fingerprint'):
        load_coefficient_file(out, scenario=scenario_42)
    other_arm = replace(scenario_43, arm=replace(scenario_43.arm, d=scenario_43.arm.d + 0.1))
    with pytest.raises(ConfigError, match='arm.fingerprint'):
        load_coefficient_file(out, scenario=other_arm)


@pytest.mark.parametrize('edit, field', [
    (lambda d: d.update(format='other'), 'format'),
    (lambda d: d.update(units={'time': 'ms'}), 'units'),
    (lambda d: d['polynomial'].update(coefficients=[]), 'polynomial.coefficients'),
    (lambda d: d['polynomial'].update(coefficients=[1, 'x']), 'polynomial.coefficients[1]'),
    (lambda d: d['polynomial'].update(segments=[3.0, 1.0]), 'polynomial.segments'),
    (lambda d: d.pop('locked_joint'), 'locked_joint'),
])
def test_malformed_coefficient_file(ck_file, tmp_path, edit, field):
    data = yaml.safe_load(ck_file[0].read_text())
    edit(data)
    bad = tmp_path / 'bad.yaml'
    bad.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError) as info:
        load_coefficient_file(bad)
    assert info.value.field == field


def test_scenario_file_loads_its_arm_relative_to_itself(tmp_path):
    (tmp_path / 'arms').mkdir()
    (tmp_path / 'arms' / 'a.yaml').write_text((CONFIG / 'ssrms_arm.yaml').read_text())
    data = _scenario_data()
    data['arm'] = 'arms/a.yaml'
    (tmp_path / 's.yaml').write_text(yaml.safe_dump(data))
    assert load_scenario(tmp_path / 's.yaml').arm.n_joints == 7
