"""Validated reads of fields from parsed YAML mappings; every failure names the field."""

from collections.abc import Mapping
import math
from pathlib import Path
from typing import Any

from fault_tolerant_planner.core.errors import ConfigError
import numpy as np
import yaml


def load_yaml_mapping(path: str | Path) -> dict:
    """
    Read a YAML file whose top level is a mapping.

    :raises ConfigError: the file is missing, unreadable, not YAML, or not a mapping.
    """
    source = str(path)
    try:
        text = Path(path).read_text(encoding='utf-8')
    except OSError as exc:
        raise ConfigError('file', f'cannot read ({exc.strerror or exc})', source=source) from exc
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError('file', f'not valid YAML ({exc})', source=source) from exc
    if not isinstance(data, dict):
        raise ConfigError('file', 'top level must be a mapping', source=source)
    return data


def require(data: Mapping, key: str, prefix: str = '', source: str | None = None) -> Any:
    """Return ``data[key]``, or raise naming the missing field ``prefix + key``."""
    if key not in data:
        raise ConfigError(prefix + key, 'missing', source=source)
    return data[key]


def as_float(value: Any, field: str, *, source: str | None = None,
             minimum: float | None = None, exclusive_minimum: bool = False) -> float:
    """Convert a YAML scalar to a finite float, optionally bounded below."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(field, f'must be a number, got {value!r}', source=source)
    number = float(value)
    if not math.isfinite(number):
        raise ConfigError(field, f'must be finite, got {value!r}', source=source)
    if minimum is not None:
        if exclusive_minimum and number <= minimum:
            raise ConfigError(field, f'must be > {minimum}, got {number}', source=source)
        if not exclusive_minimum and number < minimum:
            raise ConfigError(field, f'must be >= {minimum}, got {number}', source=source)
    return number


def as_vector(value: Any, field: str, length: int, *, source: str | None = None) -> np.ndarray:
    """Convert a YAML list to a finite float vector of the given length."""
    if not isinstance(value, (list, tuple)) or len(value) != length:
        raise ConfigError(field, f'must be a list of {length} numbers, got {value!r}',
                          source=source)
    return np.array([as_float(v, f'{field}[{i}]', source=source) for i, v in enumerate(value)])
