"""
The rate law's one implementation (:mod:`rate_kernel`) at single configurations and batches.

It is checked against independent computations: numpy's pseudoinverse, central finite
differences of w and the invariant J (I - J^+ J) = 0. A configuration gives the same bits
alone (the planner's tick) and inside any batch.
"""

import traceback

from conftest import REPO
from fault_tolerant_planner.core import kinematics as kin
from fault_tolerant_planner.core.arm_file import load_arm_model
from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.joint_lock import healthy_mask
from fault_tolerant_planner.core.resolved_rate import rate_terms
import numpy as np
import pytest

CONFIG = REPO / 'config'
STEP = 1e-6
"""Central-difference step for dw/dq, rad."""


def _models(arm):
    """Yield the paper's arm, DH arms of both conventions with a tool, and a URDF chain."""
    yield arm
    for convention in ('standard', 'modified'):
        yield ArmModel(name=convention, convention=convention, joint_names=arm.joint_names,
                       theta=arm.theta, d=arm.d, a=arm.a,
                       alpha=[0.3, -1.0, 0.0, 0.2, 1.5, -1.5, 0.0], tool=[0.1, -0.2, 0.3])
    yield load_arm_model(CONFIG / 'panda_arm.urdf')


@pytest.mark.parametrize('locked', [(), (1,), (0, 6)])
def test_single_configuration_matches_the_batch(arm, configurations, locked):
    mask = healthy_mask(7, locked)
    xd = np.random.default_rng(7).normal(size=(24, 3))
    for model in _models(arm):
        batch = rate_terms(model, configurations, xd, mask)
        for k in range(len(configurations)):
            single = rate_terms(model, configurations[k], xd[k], mask)
            for got, want in zip((single.task, single.null, single.w, single.position),
                                 (batch.task, batch.null, batch.w, batch.position)):
                np.testing.assert_array_equal(got, want[k])


def test_shapes_broadcasting_and_chunks(arm):
    rng = np.random.default_rng(8)
    q = rng.uniform(-np.pi, np.pi, (3, 700, 7))
    mask = healthy_mask(7, (1,))
    terms = rate_terms(arm, q, np.array([0.1, 0.0, -0.1]), mask)
    assert terms.task.shape == terms.null.shape == (3, 700, 7)
    assert terms.w.shape == (3, 700) and terms.position.shape == (3, 700, 3)
    one = rate_terms(arm, q[2, 650], np.array([0.1, 0.0, -0.1]), mask)
    np.testing.assert_allclose(one.null, terms.null[2, 650], rtol=1e-10,
                               atol=1e-12 * np.abs(one.null).max())
    assert np.ndim(one.w) == 0
    wide = rate_terms(arm, q[0, 0], rng.normal(size=(4, 3)), mask)
    assert wide.task.shape == (4, 7) and wide.null.shape == (7,)
    empty = rate_terms(arm, np.zeros((0, 7)), np.zeros(3), mask)
    assert empty.task.shape == (0, 7) and empty.w.shape == (0,)


def test_singular_configuration_gives_nan(arm):
    terms = rate_terms(arm, np.zeros(7), np.zeros(3), healthy_mask(7, range(1, 7)))
    assert np.isnan(terms.w) and np.isnan(terms.task).any()


def test_frames_match_the_link_transforms(arm, configurations):
    frames = kin.joint_frames(arm, configurations)
    links = kin.link_transforms(arm, configurations)
    pose = np.broadcast_to(np.eye(4), (24, 4, 4))
    for i in range(7):
        np.testing.assert_allclose(frames.axes[:, i], pose[:, :3, 2], atol=1e-13)
        np.testing.assert_allclose(frames.origins[:, i], pose[:, :3, 3], atol=1e-12)
        pose = pose @ links[:, i]
    np.testing.assert_allclose(frames.end_effector, pose[:, :3, 3], atol=1e-12)
    np.testing.assert_allclose(frames.rotation, pose[:, :3, :3], atol=1e-13)


def _reduced_w(model, q, mask):
    """Return sqrt(det(J J^T)) of the reduced Jacobian from numpy's determinant, m^3."""
    jac = kin.position_jacobian(model, q)[:, mask]
    return np.sqrt(np.linalg.det(jac @ jac.T))


@pytest.mark.parametrize('locked', [(), (1,), (0, 6)])
def test_single_configuration_against_independent_computations(arm, configurations, locked):
    mask = healthy_mask(7, locked)
    xd = np.random.default_rng(9).normal(size=(24, 3)) * 0.1
    for model in _models(arm):
        for k, q in enumerate(configurations):
            terms = rate_terms(model, q, xd[k], mask)
            task, null, w, position = terms.task, terms.null, terms.w, terms.position
            jac = kin.position_jacobian(model, q)[:, mask]
            pinv = np.linalg.pinv(jac)
            # J^+ xd from numpy's SVD-based pseudoinverse.
            np.testing.assert_allclose(task[mask], pinv @ xd[k], rtol=1e-9,
                                       atol=1e-12 * np.abs(task).max())
            # grad w by central differences of w over the healthy joints, projected.
            numeric = np.array([(_reduced_w(model, q + STEP * e, mask)
                                 - _reduced_w(model, q - STEP * e, mask)) / (2 * STEP)
                                for e in np.eye(7)[mask]])
            scale = np.abs(numeric).max()
            projected = (np.eye(mask.sum()) - pinv @ jac) @ numeric
            np.testing.assert_allclose(null[mask], projected, rtol=0, atol=1e-6 * scale)
            # J (I - J^+ J) grad w = 0: the null term does not move the end effector (to
            # rounding, which grows with the condition number of J).
            singular = np.linalg.svd(jac, compute_uv=False)
            bound = 1e-12 * singular[0] / singular[-1] * np.abs(jac).max() * scale
            assert np.abs(jac @ null[mask]).max() <= bound
            np.testing.assert_allclose(w, _reduced_w(model, q, mask), rtol=1e-10)
            np.testing.assert_allclose(position, kin.forward_kinematics(model, q), rtol=0,
                                       atol=1e-12)
            np.testing.assert_array_equal(task[~mask], 0.0)
            np.testing.assert_array_equal(null[~mask], 0.0)


def test_single_configuration_singular_gives_nan_terms(arm):
    mask = healthy_mask(7, range(1, 7))
    terms = rate_terms(arm, np.zeros(7), np.zeros(3), mask)
    assert np.isnan(terms.w) and np.isnan(terms.task).all() and np.isnan(terms.null).all()
    np.testing.assert_allclose(terms.position, kin.forward_kinematics(arm, np.zeros(7)),
                               atol=1e-12)


@pytest.mark.parametrize('q, xd, mask', [
    (np.zeros(7), np.zeros(3), np.ones(6, dtype=bool)),
    (np.zeros(6), np.zeros(3), np.ones(7, dtype=bool)),
    (np.zeros(7), np.zeros(2), np.ones(7, dtype=bool)),
])
def test_shapes_that_do_not_fit_the_arm_are_refused_before_the_kernel(arm, q, xd, mask):
    # The compiled loops check no bounds: a wrong shape is refused with the shapes named,
    # in the Python wrapper (the traceback names its line).
    with pytest.raises(ValueError, match='7 joints') as error:
        rate_terms(arm, q, xd, mask)
    frame = traceback.extract_tb(error.value.__traceback__)[-1]
    assert frame.filename.endswith('resolved_rate.py') and frame.line


def test_results_do_not_share_scratch_memory(arm, configurations):
    mask = healthy_mask(7)
    first = rate_terms(arm, configurations[:12], np.ones(3), mask)
    kept = [np.array(v) for v in (first.task, first.null, first.w, first.position)]
    rate_terms(arm, configurations[12:], -np.ones(3), mask)
    kin.joint_frames(arm, configurations)
    for got, want in zip((first.task, first.null, first.w, first.position), kept):
        np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize('step', [-1, 241])
def test_lock_steps_outside_the_task_are_refused(scenario_43, step):
    from fault_tolerant_planner.core.simulation import locked_runs
    sc = scenario_43
    path = sc.path()
    with pytest.raises(ValueError, match=r'lock steps must lie in \[0, 240\]'):
        locked_runs(sc.arm, path, sc.start_configuration[None], np.array([step]),
                    healthy_mask(7, (1,)), np.zeros((1, path.n_steps + 1)))
