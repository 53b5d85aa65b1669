"""Shared fixtures: the paper's arm and scenarios, seeded configurations."""

from pathlib import Path

import numpy as np
import pytest

from fault_tolerant_planner.core.arm_model import load_arm_model
from fault_tolerant_planner.core.scenario import load_scenario

CONFIG = Path(__file__).resolve().parent.parent / 'config'


@pytest.fixture(scope='session')
def arm():
    """The SSRMS-type arm of Table 1."""
    return load_arm_model(CONFIG / 'ssrms_arm.yaml')


@pytest.fixture(scope='session')
def scenario_42():
    """Section 4.2 scenario."""
    return load_scenario(CONFIG / 'scenario_4_2.yaml')


@pytest.fixture(scope='session')
def scenario_43():
    """Section 4.3 scenario."""
    return load_scenario(CONFIG / 'scenario_4_3.yaml')


@pytest.fixture
def configurations():
    """Twenty-four seeded random configurations, shape (24, 7), rad."""
    return np.random.default_rng(20261214).uniform(-np.pi, np.pi, (24, 7))
