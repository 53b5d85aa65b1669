"""The single-configuration and chunked paths of the rate law agree with the batched one.

Both perform the same floating-point operations, so on this platform they agree to the bit;
the tolerances only leave room for C-library sine and cosine that differ from numpy's.
"""

import math

import numpy as np
import pytest

from fault_tolerant_planner.core import kinematics as kin
from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.joint_lock import healthy_mask
from fault_tolerant_planner.core.resolved_rate import rate_terms, rate_terms_batch_last


def _models(arm):
    yield arm
    for convention in ('standard', 'modified'):
        yield ArmModel(name=convention, convention=convention, joint_names=arm.joint_names,
                       theta=arm.theta, d=arm.d, a=arm.a,
                       alpha=[0.3, -1.0, 0.0, 0.2, 1.5, -1.5, 0.0], tool=[0.1, -0.2, 0.3])


@pytest.mark.parametrize('locked', [(), (1,), (0, 6)])
def test_single_configuration_matches_the_batch(arm, configurations, locked):
    mask = healthy_mask(7, locked)
    xd = np.random.default_rng(7).normal(size=(24, 3))
    for model in _models(arm):
        batch = rate_terms_batch_last(model, configurations, xd.T, mask)
        for k in range(len(configurations)):
            single = rate_terms(model, configurations[k], xd[k], mask)
            for got, want in zip((single.task, single.null, single.w, single.position),
                                 batch):
                np.testing.assert_allclose(got, want[..., k], rtol=1e-10,
                                           atol=1e-12 * np.abs(want).max())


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


def test_single_configuration_is_the_batch_to_the_bit(arm, configurations):
    # Holds wherever numpy's sine and cosine are the C library's (checked first).
    angles = (configurations + arm.theta).ravel()
    if not (np.array_equal(np.cos(angles), [math.cos(v) for v in angles])
            and np.array_equal(np.sin(angles), [math.sin(v) for v in angles])):
        pytest.skip('numpy and the C library differ in sine or cosine here')
    mask = healthy_mask(7, (1,))
    xd = np.random.default_rng(9).normal(size=(24, 3))
    batch = rate_terms_batch_last(arm, configurations, xd.T, mask)
    for k in range(len(configurations)):
        single = rate_terms(arm, configurations[k], xd[k], mask)
        for got, want in zip((single.task, single.null, single.w, single.position), batch):
            np.testing.assert_array_equal(got, want[..., k])


def test_results_do_not_share_scratch_memory(arm, configurations):
    mask = healthy_mask(7)
    first = rate_terms(arm, configurations[:12], np.ones(3), mask)
    kept = [np.array(v) for v in (first.task, first.null, first.w, first.position)]
    rate_terms(arm, configurations[12:], -np.ones(3), mask)
    kin.joint_frames(arm, configurations)
    for got, want in zip((first.task, first.null, first.w, first.position), kept):
        np.testing.assert_array_equal(got, want)
