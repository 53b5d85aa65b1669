"""
Load an arm file: the DH YAML, a URDF, or a YAML file that names a URDF.

The one entry point that picks the loader from the file: :mod:`arm_model` builds DH arms,
:mod:`urdf_chain` URDF chains; this module sits above both, so neither imports the other.
"""

from dataclasses import replace
from pathlib import Path

from fault_tolerant_planner.core.arm_model import (
    arm_model_from_dict, ArmModel, limits_from_dict, URDF_SUFFIXES)
from fault_tolerant_planner.core.config_fields import load_yaml_mapping, require
from fault_tolerant_planner.core.errors import ConfigError
from fault_tolerant_planner.core.urdf_chain import load_urdf_arm


def _urdf_reference(data: dict, path: Path, *, base_link: str | None,
                    tip_link: str | None) -> ArmModel:
    """Load a YAML arm file naming a URDF: ``urdf`` (relative to it), links, limits."""
    source = str(path)
    urdf = require(data, 'urdf', source=source)
    if not isinstance(urdf, str) or not urdf:
        raise ConfigError('urdf', 'must be a path to a URDF file', source=source)
    for key in ('base_link', 'tip_link'):
        if data.get(key) is not None and not isinstance(data[key], str):
            raise ConfigError(key, 'must be a link name', source=source)
    arm = load_urdf_arm(path.parent / urdf, base_link=base_link or data.get('base_link'),
                        tip_link=tip_link or data.get('tip_link'))
    limits = limits_from_dict(data, arm.n_joints, source)
    try:
        arm = arm.with_limits(velocity=limits['velocity_limit'],
                              acceleration=limits['acceleration_limit'])
    except ConfigError as exc:
        raise ConfigError(exc.field, exc.problem, source=source) from None
    return replace(arm, name=str(data['name'])) if 'name' in data else arm


def load_arm_model(path: str | Path, *, base_link: str | None = None,
                   tip_link: str | None = None) -> ArmModel:
    """
    Load an arm file: DH YAML, a URDF (by suffix), or YAML with a ``urdf:`` key.

    :param base_link: URDF link the chain starts from (default: the file's, or the root).
    :param tip_link: URDF tip link (default: the file's, or the only leaf below the base).
    :raises ConfigError: naming the file and the field (or link, joint) at fault.
    """
    path = Path(path)
    if path.suffix.lower() in URDF_SUFFIXES:
        return load_urdf_arm(path, base_link=base_link, tip_link=tip_link)
    data = load_yaml_mapping(path)
    if 'urdf' in data:
        return _urdf_reference(data, path, base_link=base_link, tip_link=tip_link)
    if base_link is not None or tip_link is not None:
        raise ConfigError('base_link', 'base and tip links apply to URDF arms only',
                          source=str(path))
    return arm_model_from_dict(data, source=str(path))
