"""Trapezoidal straight-line path."""

from fault_tolerant_planner.core.errors import ConfigError
from fault_tolerant_planner.core.path import straight_line_path, trapezoidal_profile
import numpy as np
import pytest


@pytest.mark.parametrize('duration, blend', [(20.0, 5.0), (12.0, 2.0)])
def test_path_shape_and_profile(duration, blend):
    start, target = np.array([7.7, 2.6, 4.2]), np.array([9.6, 0.0, 3.0])
    path = straight_line_path(start, target, duration=duration, blend=blend, dt=0.05)
    assert path.n_steps == round(duration / 0.05) and path.duration == duration
    np.testing.assert_allclose(path.position[0], start)
    np.testing.assert_allclose(path.position[-1], target, atol=1e-12)
    np.testing.assert_allclose(path.velocity[[0, -1]], 0.0, atol=1e-12)
    length = np.linalg.norm(target - start)
    speed = np.linalg.norm(path.velocity, axis=1)
    np.testing.assert_allclose(speed.max(), length / (duration - blend))
    # The velocity integrates to the position (trapezoid rule is exact up to O(dt^2)).
    fine = np.linspace(0, duration, 20001)
    s, sd = trapezoidal_profile(fine, length, duration, blend)
    integral = np.concatenate([[0], np.cumsum(0.5 * (sd[1:] + sd[:-1]) * np.diff(fine))])
    np.testing.assert_allclose(integral, s, atol=1e-6)
    # Points stay on the segment.
    direction = (target - start) / length
    offsets = path.position - start
    np.testing.assert_allclose(offsets - np.outer(offsets @ direction, direction), 0,
                               atol=1e-12)


@pytest.mark.parametrize('kwargs, field', [
    ({'duration': 12.0, 'blend': 7.0, 'dt': 0.05}, 'blend_time'),
    ({'duration': 12.0, 'blend': 2.0, 'dt': 0.07}, 'duration'),
    ({'duration': 12.0, 'blend': 2.0, 'dt': 0.0}, 'control_interval'),
    ({'duration': -1.0, 'blend': 2.0, 'dt': 0.05}, 'duration'),
])
def test_bad_timing(kwargs, field):
    with pytest.raises(ConfigError) as info:
        straight_line_path(np.zeros(3), np.ones(3), **kwargs)
    assert info.value.field == field
