"""URDF arms: chain extraction, fixed joints, axes, limits, and one-line errors for bad input."""

from fault_tolerant_planner.core import kinematics as kin
from fault_tolerant_planner.core.arm_file import load_arm_model
from fault_tolerant_planner.core.errors import ConfigError
from fault_tolerant_planner.core.urdf_chain import arm_from_urdf_string, origin_transform
import numpy as np
import pytest
from urdf_support import CONFIG, DATA, load_test_arm


def _joint(name, parent, child, *, kind='revolute', xyz='0 0 0.1', rpy='0 0 0', axis='0 0 1',
           limit='<limit lower="-2" upper="2" velocity="1.5" effort="1"/>', extra=''):
    axis_tag = f'<axis xyz="{axis}"/>' if axis is not None else ''
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{xyz}" rpy="{rpy}"/>{axis_tag}{limit}{extra}'
            '</joint>')


def _robot(*joints, links=None):
    names = links or sorted({part.split('"')[1] for joint in joints
                             for part in joint.split('link=')[1:]})
    return ('<?xml version="1.0"?><robot name="test">'
            + ''.join(f'<link name="{name}"/>' for name in names) + ''.join(joints)
            + '</robot>')


def _serial(count, **overrides):
    joints = [_joint(f'j{i + 1}', f'l{i}', f'l{i + 1}', **overrides.get(i, {}))
              for i in range(count)]
    return joints


def test_chain_order_names_limits_and_default_links():
    model = load_test_arm('panda')
    assert model.convention == 'urdf' and model.name == 'panda'
    assert model.joint_names == tuple(f'panda_joint{i}' for i in range(1, 8))
    assert (model.base_link, model.tip_link) == ('panda_link0', 'panda_hand_tcp')
    np.testing.assert_allclose(model.position_lower[3:], [-3.0718, -2.8973, -0.0175, -2.8973])
    np.testing.assert_allclose(model.position_upper[3], -0.0698)
    np.testing.assert_allclose(model.velocity_limit, [2.175] * 4 + [2.61] * 3)
    assert np.all(np.isinf(model.acceleration_limit))


def test_fixed_joints_fold_into_the_links():
    # A fixed joint between two arm joints and one after the last: same FK as the origins
    # composed by hand.
    joints = [_joint('j1', 'l0', 'l1', xyz='0.1 0 0.2', rpy='0.1 0.2 0.3', axis='0 1 1'),
              _joint('f1', 'l1', 'm1', kind='fixed', xyz='0 0.3 0', rpy='0.4 -0.1 0.2',
                     axis=None, limit=''),
              _joint('j2', 'm1', 'l2', xyz='0.2 0 0', rpy='-0.3 0 0.5', axis='1 0 0'),
              _joint('j3', 'l2', 'l3', xyz='0 0 0.25', rpy='0 0.6 0', axis='0 0 1'),
              _joint('j4', 'l3', 'l4', xyz='0.05 0.05 0.3', rpy='0.2 0.2 -0.2', axis=None),
              _joint('f2', 'l4', 'tip', kind='fixed', xyz='0 0 0.15', rpy='0 0 1',
                     axis=None, limit='')]
    model = arm_from_urdf_string(_robot(*joints))
    assert model.joint_names == ('j1', 'j2', 'j3', 'j4') and model.tip_link == 'tip'
    axes = {'j1': [0, 1, 1], 'j2': [1, 0, 0], 'j3': [0, 0, 1], 'j4': [1, 0, 0]}  # default x
    origins = {'j1': ([0.1, 0, 0.2], [0.1, 0.2, 0.3]), 'f1': ([0, 0.3, 0], [0.4, -0.1, 0.2]),
               'j2': ([0.2, 0, 0], [-0.3, 0, 0.5]), 'j3': ([0, 0, 0.25], [0, 0.6, 0]),
               'j4': ([0.05, 0.05, 0.3], [0.2, 0.2, -0.2]), 'f2': ([0, 0, 0.15], [0, 0, 1])}
    rng = np.random.default_rng(3)
    for q in rng.uniform(-2, 2, (5, 4)):
        pose, angles = np.eye(4), dict(zip(model.joint_names, q))
        for name in ('j1', 'f1', 'j2', 'j3', 'j4', 'f2'):
            pose = pose @ origin_transform(*origins[name])
            if name in angles:
                axis = np.array(axes[name], dtype=float) / np.linalg.norm(axes[name])
                skew = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]],
                                 [-axis[1], axis[0], 0]])
                rotation = np.eye(4)
                rotation[:3, :3] = (np.eye(3) + np.sin(angles[name]) * skew
                                    + (1 - np.cos(angles[name])) * skew @ skew)
                pose = pose @ rotation
        np.testing.assert_allclose(kin.end_effector_pose(model, q), pose, atol=1e-14)


def test_axes_are_normalised_and_kept_z_aligned():
    model = load_test_arm('odd_chain')
    assert model.link_table.z_aligned and not model.convention == 'standard'
    # Joint j2's axis at q = 0 in the base frame: its unnormalised URDF axis turned by the
    # origins before it (pedestal, j1, the fixed flange, j2).
    frames = kin.joint_frames(model, np.zeros(6))
    np.testing.assert_allclose(np.linalg.norm(frames.axes, axis=1), 1.0, atol=1e-15)
    turn = np.eye(3)
    for xyz, rpy in (([0.3, 0.1, 0.5], [0.1, -0.2, 0.7]), ([0.05, -0.02, 0.31], [0.2, 0.1, -0.4]),
                     ([0.0, 0.04, 0.12], [-0.3, 0.25, 1.1]), ([0.1, 0.0, 0.05], [1.3, -0.2, 0.4])):
        turn = turn @ origin_transform(xyz, rpy)[:3, :3]
    np.testing.assert_allclose(frames.axes[1], turn @ np.array([1, -2, 0.5]) / np.sqrt(5.25),
                               atol=1e-15)
    assert model.joint_names == ('j1', 'j2', 'j3', 'j4', 'j5', 'j6')
    assert np.isinf(model.position_upper[2])            # j3 is continuous


def test_base_link_may_be_inside_the_tree():
    below = load_arm_model(DATA / 'odd_chain.urdf', base_link='pedestal', tip_link='tool')
    above = load_test_arm('odd_chain')                   # from 'world', 0.5 m lower
    q = np.random.default_rng(4).uniform(-1, 1, (6, 6))
    pedestal = origin_transform([0.3, 0.1, 0.5], [0.1, -0.2, 0.7])
    np.testing.assert_allclose(kin.forward_kinematics(above, q),
                               kin.forward_kinematics(below, q) @ pedestal[:3, :3].T
                               + pedestal[:3, 3], atol=1e-14)


def test_yaml_arm_file_naming_a_urdf(tmp_path):
    (tmp_path / 'arm.yaml').write_text(
        f'urdf: {CONFIG / "panda_arm.urdf"}\nname: my_panda\nbase_link: panda_link0\n'
        'tip_link: panda_link8\nacceleration_limit: [15, 7.5, 10, 12.5, 15, 20, 20]\n'
        'velocity_limit: 1.0\n')
    model = load_arm_model(tmp_path / 'arm.yaml')
    assert model.name == 'my_panda' and model.tip_link == 'panda_link8'
    np.testing.assert_allclose(model.acceleration_limit, [15, 7.5, 10, 12.5, 15, 20, 20])
    np.testing.assert_allclose(model.velocity_limit, 1.0)
    np.testing.assert_allclose(kin.forward_kinematics(model, np.zeros(7)),
                               [0.088, 0, 0.333 + 0.316 + 0.384 - 0.107], atol=1e-12)
    # The command line's links win over the file's.
    assert load_arm_model(tmp_path / 'arm.yaml', tip_link='panda_hand').tip_link == 'panda_hand'


def test_scenario_override_of_the_limits():
    model = load_test_arm('iiwa14')
    slower = model.with_limits(velocity=0.5, acceleration=[2.0] * 7)
    assert np.all(slower.velocity_limit == 0.5) and np.all(slower.acceleration_limit == 2.0)
    np.testing.assert_array_equal(slower.position_lower, model.position_lower)
    assert slower.fingerprint() == model.fingerprint()
    with pytest.raises(ConfigError, match='velocity_limit'):
        model.with_limits(velocity=-1.0)


def test_fingerprint_follows_the_kinematics():
    text = (DATA / 'iiwa14.urdf').read_text()
    one = arm_from_urdf_string(text)
    assert arm_from_urdf_string(text).fingerprint() == one.fingerprint()
    moved = arm_from_urdf_string(text.replace('xyz="0 0 0.045"', 'xyz="0 0 0.046"'))
    assert moved.fingerprint() != one.fingerprint()


_FOUR = _serial(4)
BAD = [
    ('<robot name="x"><link name="a"/>', 'urdf: does not parse'),
    ('<robot name="x"><joint name="j" type="revolute"><parent link="a"/></joint></robot>',
     'urdf: does not parse.*child'),
    ('<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="x"><xacro:macro name="m"/>'
     '</robot>', 'xacro'),
    (_robot(*_FOUR[:3]), r"joints: the chain 'l0' -> 'l3' has 3 revolute joints"),
    (_robot(*_FOUR[:3], _joint('j4', 'l3', 'l4', kind='prismatic')),
     "joint 'j4': type 'prismatic' is not supported"),
    (_robot(_joint('j0', 'l0', 'l1', kind='floating', axis=None, limit=''),
            *_serial(5)[1:]), "joint 'j0': type 'floating'.*base link 'l1'"),
    (_robot(*_FOUR[:2], _joint('j3', 'l2', 'l3', kind='planar'), _FOUR[3]),
     "joint 'j3': type 'planar'"),
    (_robot(*_FOUR[:3], _joint('j4', 'l3', 'l4', extra='<mimic joint="j3"/>')),
     "joint 'j4': mimics 'j3'"),
    (_robot(*_FOUR[:3], _joint('j4', 'l3', 'l4', limit='')),
     r"joint 'j4': missing <limit velocity"),
    (_robot(*_FOUR[:3], _joint('j4', 'l3', 'l4', limit='<limit velocity="1" effort="1"/>')),
     "joint 'j4': revolute joint needs <limit lower < upper>"),
    (_robot(*_FOUR[:3], _joint('j4', 'l3', 'l4', axis='0 0 0')), "joint 'j4': axis"),
    (_robot(*_FOUR, _joint('j5', 'l2', 'side', kind='continuous',
                           limit='<limit velocity="1" effort="1"/>')),
     r"tip_link: ambiguous: 2 candidate tip links below 'l0' \('l4', 'side'\)"),
    (_robot(*_FOUR, _joint('k1', 'm0', 'm1')), 'base_link: the URDF has 2 root links'),
]


@pytest.mark.parametrize('text, message', BAD)
def test_bad_urdf_is_one_line_naming_the_problem(text, message):
    with pytest.raises(ConfigError, match=message) as error:
        arm_from_urdf_string(text, source='arm.urdf')
    assert '\n' not in str(error.value) and str(error.value).startswith('arm.urdf: ')


@pytest.mark.parametrize('base, tip, message', [
    (None, 'nope', "tip_link: no link 'nope' in the URDF"),
    ('nope', None, "base_link: no link 'nope'"),
    ('panda_link3', 'panda_link1', "'panda_link1' is not below base link 'panda_link3'"),
    (None, 'panda_leftfinger', "joint 'panda_finger_joint1': type 'prismatic'"),
])
def test_bad_links_name_the_candidates(base, tip, message):
    with pytest.raises(ConfigError, match=message):
        load_arm_model(CONFIG / 'panda_arm.urdf', base_link=base, tip_link=tip)


def test_links_apply_to_urdf_arms_only():
    with pytest.raises(ConfigError, match='URDF arms only'):
        load_arm_model(CONFIG / 'ssrms_arm.yaml', tip_link='x')


def test_parser_warnings_are_not_printed(capsys):
    text = _robot(*_FOUR).replace('</robot>', '<gazebo><plugin/></gazebo></robot>')
    assert arm_from_urdf_string(text).n_joints == 4
    captured = capsys.readouterr()
    assert captured.err == '' and captured.out == ''


@pytest.mark.parametrize('name', ['panda', 'odd_chain'])
def test_single_configuration_rate_terms_match_the_batch(name):
    from fault_tolerant_planner.core.joint_lock import healthy_mask
    from fault_tolerant_planner.core.resolved_rate import rate_terms
    from urdf_support import configurations_within_limits
    model = load_test_arm(name)
    configurations = configurations_within_limits(model, 10, seed=6)
    mask = healthy_mask(model.n_joints, (1,))
    xd = np.array([0.1, -0.2, 0.05])
    batch = rate_terms(model, configurations, xd, mask)
    for k, q in enumerate(configurations):
        single = rate_terms(model, q, xd, mask)
        np.testing.assert_allclose(single.task, batch.task[k], rtol=0, atol=1e-10)
        np.testing.assert_allclose(single.null, batch.null[k], rtol=0,
                                   atol=1e-10 * np.abs(batch.null).max())
        np.testing.assert_allclose(single.position, batch.position[k], rtol=0, atol=1e-13)


def test_reach_bounds_the_tip_distance():
    for name in ('panda', 'iiwa14', 'odd_chain'):
        model = load_test_arm(name)
        q = np.random.default_rng(8).uniform(-np.pi, np.pi, (2000, model.n_joints))
        distance = np.linalg.norm(kin.forward_kinematics(model, q), axis=-1)
        assert distance.max() <= model.reach
    ssrms = load_arm_model(CONFIG / 'ssrms_arm.yaml')
    assert ssrms.reach == pytest.approx(np.sum(np.hypot(ssrms.a, ssrms.d)), rel=1e-15)
