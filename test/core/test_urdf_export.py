"""The DH arm as a URDF (ftplanner arm --urdf), loaded back; ftplanner arm's output and errors."""

import json

from fault_tolerant_planner.core import kinematics as kin
from fault_tolerant_planner.core.arm_file import load_arm_model
from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.errors import ConfigError
from fault_tolerant_planner.core.manipulability import manipulability
from fault_tolerant_planner.core.urdf_chain import (
    arm_from_urdf_string, origin_transform, parse_urdf)
from fault_tolerant_planner.core.urdf_export import arm_to_urdf, rotation_to_rpy
from fault_tolerant_planner.tools.cli import main
import numpy as np
import pytest
from urdf_support import CONFIG, DATA, load_test_arm


def _dh_models(arm):
    yield arm
    for convention in ('standard', 'modified'):
        yield ArmModel(name=convention, convention=convention, joint_names=arm.joint_names,
                       theta=arm.theta + 0.3, d=arm.d, a=arm.a,
                       alpha=[0.3, -1.0, 0.0, 0.2, 1.5, -1.5, 0.0], tool=[0.1, -0.2, 0.3],
                       velocity_limit=0.1, position_lower=-3.0, position_upper=2.5)


def test_dh_arm_exported_and_loaded_back_has_the_same_kinematics(arm, tmp_path):
    q = np.random.default_rng(21).uniform(-np.pi, np.pi, (100, 7))
    for model in _dh_models(arm):
        path = tmp_path / f'{model.name}.urdf'
        if model is arm:
            assert main(['arm', str(CONFIG / 'ssrms_arm.yaml'), '--urdf', str(path)]) == 0
        else:
            path.write_text(arm_to_urdf(model))
        back = load_arm_model(path)
        assert back.joint_names == model.joint_names
        assert (back.base_link, back.tip_link) == ('base_link', 'tip_link')
        np.testing.assert_allclose(kin.forward_kinematics(back, q),
                                   kin.forward_kinematics(model, q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(kin.position_jacobian(back, q),
                                   kin.position_jacobian(model, q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(kin.end_effector_pose(back, q),
                                   kin.end_effector_pose(model, q), rtol=0, atol=1e-12)
        np.testing.assert_array_equal(back.velocity_limit, model.velocity_limit)
        np.testing.assert_array_equal(back.position_lower, model.position_lower)
        np.testing.assert_array_equal(back.position_upper, model.position_upper)


def test_urdf_arm_round_trips_too():
    model = load_test_arm('odd_chain')
    back = arm_from_urdf_string(arm_to_urdf(model))
    q = np.random.default_rng(22).uniform(-2, 2, (50, 6))
    np.testing.assert_allclose(kin.end_effector_pose(back, q), kin.end_effector_pose(model, q),
                               rtol=0, atol=1e-12)
    assert np.isinf(back.position_upper[2])              # continuous stays continuous


def test_shipped_urdf_of_the_paper_arm_is_current(arm):
    shipped = (CONFIG / 'ssrms_arm.urdf').read_text()
    assert shipped == arm_to_urdf(arm), (
        'config/ssrms_arm.urdf is stale: ftplanner arm ssrms_arm.yaml --urdf '
        'config/ssrms_arm.urdf')


@pytest.mark.parametrize('rpy', [[0.1, 0.2, 0.3], [-3.0, 1.4, 2.9], [0.5, np.pi / 2, 0.0],
                                 [0.5, -np.pi / 2, 0.0], [np.pi, 0.0, -np.pi]])
def test_rpy_of_a_rotation_rebuilds_it(rpy):
    rotation = origin_transform(None, rpy)[:3, :3]
    np.testing.assert_allclose(origin_transform(None, rotation_to_rpy(rotation))[:3, :3],
                               rotation, atol=1e-15)


def test_export_needs_speed_limits(arm):
    with pytest.raises(ConfigError, match='velocity_limit'):
        arm_to_urdf(ArmModel(name='x', convention='standard', joint_names=arm.joint_names,
                             theta=arm.theta, d=arm.d, a=arm.a, alpha=arm.alpha))


def test_arm_command_json(capsys):
    q = [0.1, -0.3, 0.2, -1.5, 0.4, 1.2, -0.6]
    assert main(['arm', str(CONFIG / 'panda_arm.urdf'), '--q', *map(str, q), '--json']) == 0
    out = json.loads(capsys.readouterr().out)
    model = load_test_arm('panda')
    assert out['joint_names'] == list(model.joint_names)
    np.testing.assert_allclose(out['position_m'], kin.forward_kinematics(model, q), atol=1e-15)
    jacobian = kin.position_jacobian(model, q)
    assert len(out['jacobian']) == 3 and all(len(row) == 7 for row in out['jacobian'])
    np.testing.assert_allclose(out['jacobian'], jacobian, atol=1e-15)
    assert out['manipulability'] == pytest.approx(float(manipulability(jacobian)), rel=1e-12)
    assert out['tip_link'] == 'panda_hand_tcp' and out['velocity_limit_rad_s'][0] == 2.175


def test_arm_command_text_and_degrees(capsys):
    assert main(['arm', 'ssrms_arm.yaml', '--q-deg', '0', '10', '0', '0', '0', '0', '0']) == 0
    text = capsys.readouterr().out
    assert 'joint_7' in text and 'tip position p_e (m)' in text and 'manipulability' in text
    assert main(['arm', str(DATA / 'odd_chain.urdf'), '--base', 'pedestal', '--tip', 'tool',
                 '--json']) == 0
    out = json.loads(capsys.readouterr().out)
    assert out['base_link'] == 'pedestal' and out['q_rad'] == [0.0] * 6
    assert out['position_upper_rad'][2] is None


@pytest.mark.parametrize('argv, message', [
    (['arm', str(CONFIG / 'panda_arm.urdf'), '--q', '1', '2'], 'needs 7 joint angles'),
    (['arm', str(CONFIG / 'panda_arm.urdf'), '--tip', 'panda_rightfinger'],
     "joint 'panda_finger_joint2': type 'prismatic'"),
    (['arm', str(DATA / 'odd_chain.urdf')], 'tip_link: ambiguous'),
    (['arm', str(DATA / 'odd_chain.urdf'), '--tip', 'l3'], 'has 3 revolute joints'),
    (['arm', str(DATA / 'missing.urdf')], 'cannot read'),
])
def test_arm_command_bad_input_is_one_line_and_exit_2(capsys, argv, message):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count('\n') == 1


def test_arm_command_unparsable_urdf(tmp_path, capsys):
    (tmp_path / 'bad.urdf').write_text('<robot name="x"><link name="a">')
    assert main(['arm', str(tmp_path / 'bad.urdf')]) == 2
    err = capsys.readouterr().err
    assert 'urdf: does not parse' in err and err.count('\n') == 1


def test_exported_geometry_is_a_stick_figure_through_the_joints(arm):
    # Every link's cylinder runs from its origin to the next joint's (or the tip's) origin.
    robot = parse_urdf(arm_to_urdf(arm))
    joints = {joint.parent: joint for joint in robot.joints}
    for link in robot.links[1:-1]:
        sphere, cylinder = link.visuals
        assert sphere.geometry.radius == 2 * cylinder.geometry.radius == 0.26
        pose = origin_transform(cylinder.origin.xyz, cylinder.origin.rpy)
        half = cylinder.geometry.length / 2
        ends = [pose[:3, 3] + pose[:3, 2] * s * half for s in (-1, 1)]
        np.testing.assert_allclose(ends[0], 0.0, atol=1e-12)
        np.testing.assert_allclose(ends[1], joints[link.name].origin.xyz, atol=1e-12)
