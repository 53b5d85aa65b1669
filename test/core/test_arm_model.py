"""Arm model: YAML loading, validation, and both DH conventions against plain matrices."""

import json

from conftest import CONFIG
from fault_tolerant_planner.core.arm_file import load_arm_model
from fault_tolerant_planner.core.arm_model import arm_model_from_dict, ArmModel, Convention
from fault_tolerant_planner.core.errors import ConfigError
from fault_tolerant_planner.core.kinematics import end_effector_pose, joint_frames
import numpy as np
import pytest
import yaml


def _rz(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _rx(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[1.0, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])


def _trans(x, y, z):
    m = np.eye(4)
    m[:3, 3] = x, y, z
    return m


def _pose_by_matrices(model, q):
    pose = np.eye(4)
    for i in range(model.n_joints):
        th = q[i] + model.theta[i]
        if model.convention == 'standard':
            pose = pose @ _rz(th) @ _trans(0, 0, model.d[i]) @ _trans(model.a[i], 0, 0) \
                @ _rx(model.alpha[i])
        else:
            pose = pose @ _rx(model.alpha[i]) @ _trans(model.a[i], 0, 0) @ _rz(th) \
                @ _trans(0, 0, model.d[i])
    return pose @ _trans(*model.tool)


def test_table_1_is_loaded_in_si_units(arm):
    assert arm.convention == 'standard'
    assert arm.joint_names == tuple(f'joint_{i}' for i in range(1, 8))
    np.testing.assert_allclose(arm.a, [0, 0, 5, 5, 0, 0, 0])
    np.testing.assert_allclose(arm.d, [0.6, 0.5, 0.5, 0.5, 0.5, 0.5, 0.6])
    np.testing.assert_allclose(np.rad2deg(arm.alpha), [90, -90, 0, 0, 90, -90, 0])
    np.testing.assert_allclose(np.rad2deg(arm.theta), [0, 90, 0, 0, 0, -90, 0])
    assert np.all(arm.velocity_limit == 0.1) and np.all(arm.acceleration_limit == 0.5)


def test_convention_is_an_enum_that_reads_and_writes_as_its_word(arm):
    # The word of an arm file becomes a Convention that still compares and prints as the word.
    assert arm.convention is Convention.STANDARD and arm.convention == 'standard'
    modified = ArmModel(name='m', convention='modified', joint_names=arm.joint_names,
                        theta=arm.theta, d=arm.d, a=arm.a, alpha=arm.alpha)
    assert modified.convention is Convention.MODIFIED and f'{modified.convention}' == 'modified'
    assert json.loads(json.dumps({'c': modified.convention})) == {'c': 'modified'}
    with pytest.raises(ConfigError, match="must be one of \\('standard', 'modified', 'urdf'\\)"):
        ArmModel(name='x', convention='craig', joint_names=arm.joint_names)


@pytest.mark.parametrize('convention', ['standard', 'modified'])
def test_pose_matches_plain_matrix_product(arm, configurations, convention):
    model = ArmModel(name='x', convention=convention, joint_names=arm.joint_names,
                     theta=arm.theta, d=arm.d, a=arm.a, alpha=arm.alpha, tool=[0.1, -0.2, 0.3])
    poses = end_effector_pose(model, configurations)
    for q, pose in zip(configurations, poses):
        np.testing.assert_allclose(pose, _pose_by_matrices(model, q), atol=1e-12)


def test_modified_description_of_the_same_arm_has_the_same_joints(arm, configurations):
    # Craig's row i carries a_{i-1}, alpha_{i-1}: shift the standard columns down by one.
    modified = ArmModel(name='m', convention='modified', joint_names=arm.joint_names,
                        theta=arm.theta, d=arm.d, a=np.r_[0.0, arm.a[:-1]],
                        alpha=np.r_[0.0, arm.alpha[:-1]])
    standard, craig = joint_frames(arm, configurations), joint_frames(modified, configurations)
    np.testing.assert_allclose(craig.end_effector, standard.end_effector, atol=1e-12)
    np.testing.assert_allclose(craig.axes, standard.axes, atol=1e-12)


def _table():
    return yaml.safe_load((CONFIG / 'ssrms_arm.yaml').read_text())


@pytest.mark.parametrize('edit, field', [
    (lambda d: d.pop('convention'), 'convention'),
    (lambda d: d.update(convention='craig'), 'convention'),
    (lambda d: d.update(units={'length': 'mm', 'angle': 'deg'}), 'units'),
    (lambda d: d['joints'][2].pop('a'), 'joints[2].a'),
    (lambda d: d['joints'][4].update(d='half'), 'joints[4].d'),
    (lambda d: d['joints'][1].update(name='joint_1'), 'joints'),
    (lambda d: d.update(velocity_limit=-1.0), 'velocity_limit'),
    (lambda d: d.update(acceleration_limit=[1.0, 2.0]), 'acceleration_limit'),
    (lambda d: d.update(tool=[0, 0]), 'tool'),
    (lambda d: d.update(joints=[]), 'joints'),
])
def test_bad_table_names_the_field(edit, field):
    data = _table()
    edit(data)
    with pytest.raises(ConfigError) as info:
        arm_model_from_dict(data, source='arm.yaml')
    assert info.value.field == field
    assert str(info.value).startswith(f'arm.yaml: {field}:')


def test_unreadable_and_non_mapping_files(tmp_path):
    with pytest.raises(ConfigError, match='cannot read'):
        load_arm_model(tmp_path / 'missing.yaml')
    (tmp_path / 'list.yaml').write_text('- 1\n- 2\n')
    with pytest.raises(ConfigError, match='mapping'):
        load_arm_model(tmp_path / 'list.yaml')
    (tmp_path / 'bad.yaml').write_text('a: [1, 2\n')
    with pytest.raises(ConfigError, match='YAML'):
        load_arm_model(tmp_path / 'bad.yaml')


def test_fingerprint_follows_the_kinematics(arm):
    data = _table()
    data['joints'][3]['a'] = 5.001
    assert arm_model_from_dict(data).fingerprint() != arm.fingerprint()
    assert arm_model_from_dict(_table()).fingerprint() == arm.fingerprint()
    with pytest.raises(ConfigError, match='unknown joint'):
        arm.joint_index('joint_8')


def test_dh_fingerprint_is_unchanged_by_the_link_form(arm):
    # The shipped c_k(t) files are tied to this digest of the DH table.
    assert arm.fingerprint() == '29471daea517cd8a'


def test_link_form_fields_are_checked(arm):
    from fault_tolerant_planner.core.link_table import LinkTable
    with pytest.raises(ConfigError, match='tip_rotation'):
        ArmModel(name='x', convention='standard', joint_names=arm.joint_names, theta=arm.theta,
                 d=arm.d, a=arm.a, alpha=arm.alpha, tip_rotation=np.diag([1.0, -1.0, -1.0]))
    with pytest.raises(ConfigError, match='links'):
        ArmModel(name='x', convention='urdf', joint_names=arm.joint_names)
    with pytest.raises(ConfigError, match='links'):
        ArmModel(name='x', convention='standard', joint_names=arm.joint_names, theta=arm.theta,
                 d=arm.d, a=arm.a, alpha=arm.alpha, links=arm.link_table)
    with pytest.raises(ConfigError, match='links.before'):
        LinkTable(before=np.ones((1, 4, 4)), axes=[[0.0, 0.0, 1.0]], after=np.eye(4)[None])
    with pytest.raises(ConfigError, match='unit'):
        LinkTable(before=np.eye(4)[None], axes=[[0.0, 0.0, 2.0]], after=np.eye(4)[None])
    with pytest.raises(ConfigError, match='position_limits'):
        arm.with_limits(lower=1.0, upper=0.5)
