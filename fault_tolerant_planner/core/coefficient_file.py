"""
The c(t) file: a fitted coefficient function and what it was made for (YAML).

Names, one word each across the package: c(t) is the null-space coefficient of eq. (29), in
rad^2/(m^3 s); the paper's c_k(t) is a c(t) made for the lock of joint k. In code ``c_of_t``
is c as a function of t (a callable such as :class:`fitting.CoefficientFunction` or
:class:`direct_fit.BernsteinCoefficient`), ``c_table`` its values at the path's steps
t_s = s dt (shape (N + 1,)), ``c`` a constant. The YAML file holding a c(t) is the "c(t)
file": ``coefficient_file`` in function names, in the planner node's parameter and in the CLI's
``--coefficient-file`` (``--ck`` is kept as an alias); its ``format`` string is unchanged.
Offline runs count steps s; the online planner counts control ticks.

The file records the arm and path fingerprints and the locked joint; loading it for another
arm, path or joint is refused with the field named. Units: t in s, c in rad^2/(m^3 s), jumps
in rad/s. ``method: paper`` holds the polynomial of eq. (31) (coefficients a_0..a_s in
ascending powers of t) and its segment points; ``method: direct`` holds the Bernstein weights
of :mod:`direct_fit`. ``locked_joint: any`` marks a c(t) made for a lock of an unknown joint.
``no_gain: true`` (with ``no_gain_reason``) marks a c(t) that passed the checks but does not
beat c = 0, written for study only (``precompute --allow-no-gain``).
"""

from dataclasses import dataclass
from pathlib import Path

from fault_tolerant_planner.core.config_fields import as_float, load_yaml_mapping, require
from fault_tolerant_planner.core.direct_fit import BernsteinCoefficient, DirectFit
from fault_tolerant_planner.core.errors import ConfigError
from fault_tolerant_planner.core.fitting import CoefficientFunction, Fit
from fault_tolerant_planner.core.methods import FILE_METHODS, Method, Objective
from fault_tolerant_planner.core.sampling import SampleSet
from fault_tolerant_planner.core.scenario import Scenario
import numpy as np
import yaml

FORMAT = 'fault_tolerant_planner/coefficient_function'
VERSION = 1
ANY_JOINT = 'any'
UNITS = {'time': 's', 'c': 'rad^2/(m^3 s)', 'jump': 'rad/s'}


@dataclass(frozen=True)
class CoefficientFile:
    """
    A loaded c(t) file.

    :ivar function: the coefficient function.
    :ivar locked_joint: the joint it was made for.
    :ivar method: how it was made (``paper``: samples then fit; ``direct``).
    :ivar data: the whole parsed file.
    :ivar no_gain: the c(t) does not beat c = 0 (written for study only); a planner that
        loads it should warn.
    """

    function: CoefficientFunction | BernsteinCoefficient
    locked_joint: str
    method: Method
    data: dict
    no_gain: bool = False


def _header(scenario: Scenario, method: Method) -> dict:
    """Return what every c(t) file starts with: format, units, method, arm and path."""
    return {
        'format': FORMAT, 'version': VERSION, 'units': dict(UNITS),
        'method': Method(method).value,
        'arm': {'name': scenario.arm.name, 'fingerprint': scenario.arm.fingerprint()},
        'path': {'scenario': scenario.name, 'fingerprint': scenario.path_fingerprint(),
                 'duration': scenario.duration, 'blend_time': scenario.blend_time,
                 'control_interval': scenario.control_interval},
    }


def coefficient_file_data(scenario: Scenario, samples: SampleSet, fit: Fit, *,
                          method: Method = Method.PAPER,
                          verification: dict | None = None) -> dict:
    """Return the mapping written to a c(t) file."""
    data = {
        **_header(scenario, method),
        'locked_joint': scenario.lock_joint,
        'polynomial': {'order': fit.order,
                       'coefficients': [float(a) for a in fit.function.coefficients],
                       'segments': [float(t) for t in fit.function.segments]},
        'fit': {'e': fit.e, 'relative_e': fit.relative_e,
                'threshold': scenario.sampling.fit_threshold,
                'meets_threshold': bool(fit.meets_threshold)},
        'samples': {
            'times': samples.times.tolist(), 'c': samples.c.tolist(),
            'jump_norm': samples.jump_norm.tolist(),
            'jump_norm_uncompensated': samples.jump_norm_uncompensated.tolist(),
            'feasible_min': samples.feasible_interval[:, 0].tolist(),
            'feasible_max': samples.feasible_interval[:, 1].tolist(),
            'used_in_fit': fit.used.tolist()},
    }
    if verification is not None:
        data['verification'] = verification
    return data


def direct_file_data(scenario: Scenario, fit: DirectFit, *, locked_joint: str,
                     joints: list[str], verification: dict | None = None) -> dict:
    """Return the mapping written for a c(t) of :func:`direct_fit.fit_direct`."""
    data = {
        **_header(scenario, Method.DIRECT),
        'locked_joint': locked_joint, 'joints_considered': list(joints),
        'bernstein': {'degree': fit.function.degree, 'duration': fit.function.duration,
                      'weights': [float(b) for b in fit.function.weights]},
        'fit': {'iterations': fit.iterations, 'shrink': fit.shrink,
                'objective': Objective(fit.objective).value},
    }
    if verification is not None:
        data['verification'] = verification
    return data


def write_coefficient_file(path: str | Path, data: dict) -> None:
    """Write ``data`` (from :func:`coefficient_file_data`) as YAML."""
    Path(path).write_text(yaml.safe_dump(data, sort_keys=False), encoding='utf-8')


def load_coefficient_file(path: str | Path, *, scenario: Scenario | None = None,
                          locked_joint: str | None = None) -> CoefficientFile:
    """
    Load and check a c(t) file.

    :param scenario: if given, the file must have been made for its arm and path.
    :param locked_joint: if given, the file must have been made for this joint.
    :raises ConfigError: naming the field that is missing, malformed or does not match.
    """
    source = str(path)
    data = load_yaml_mapping(path)
    if data.get('format') != FORMAT:
        raise ConfigError('format', f'expected {FORMAT!r}, got {data.get("format")!r}',
                          source=source)
    if data.get('version') != VERSION:
        raise ConfigError('version', f'expected {VERSION}, got {data.get("version")!r}',
                          source=source)
    if data.get('units') != UNITS:
        raise ConfigError('units', f'expected {UNITS}, got {data.get("units")!r}',
                          source=source)
    method = data.get('method', Method.PAPER.value)
    if not isinstance(method, str) or method not in FILE_METHODS:
        raise ConfigError('method', f'must be paper or direct, got {method!r}', source=source)
    method = Method(method)
    function = (_paper_function(data, source) if method == Method.PAPER
                else _direct_function(data, source))
    joint = require(data, 'locked_joint', source=source)
    if scenario is not None:
        arm = require(data, 'arm', source=source)
        if not isinstance(arm, dict) or arm.get('fingerprint') != scenario.arm.fingerprint():
            raise ConfigError('arm.fingerprint', 'the file was made for another arm model',
                              source=source)
        file_path = require(data, 'path', source=source)
        if (not isinstance(file_path, dict)
                or file_path.get('fingerprint') != scenario.path_fingerprint()):
            raise ConfigError('path.fingerprint', 'the file was made for another path '
                              '(start, target or timing differ)', source=source)
        if joint != ANY_JOINT and joint not in scenario.arm.joint_names:
            raise ConfigError('locked_joint', f'unknown joint {joint!r}', source=source)
    if locked_joint is not None and joint not in (locked_joint, ANY_JOINT):
        raise ConfigError('locked_joint', f'the file was made for {joint!r}, not '
                          f'{locked_joint!r}', source=source)
    no_gain = data.get('no_gain', False)
    if not isinstance(no_gain, bool):
        raise ConfigError('no_gain', f'must be true or false, got {no_gain!r}', source=source)
    return CoefficientFile(function=function, locked_joint=str(joint), method=method,
                           data=data, no_gain=no_gain)


def _direct_function(data: dict, source: str) -> BernsteinCoefficient:
    bernstein = require(data, 'bernstein', source=source)
    if not isinstance(bernstein, dict):
        raise ConfigError('bernstein', 'must be a mapping {degree, duration, weights}',
                          source=source)
    weights = require(bernstein, 'weights', 'bernstein.', source)
    if not isinstance(weights, list) or not weights:
        raise ConfigError('bernstein.weights', 'must be a non-empty list', source=source)
    weights = np.array([as_float(b, f'bernstein.weights[{i}]', source=source)
                        for i, b in enumerate(weights)])
    duration = as_float(require(bernstein, 'duration', 'bernstein.', source),
                        'bernstein.duration', source=source, minimum=0.0,
                        exclusive_minimum=True)
    return BernsteinCoefficient(weights=weights, duration=duration)


def _paper_function(data: dict, source: str) -> CoefficientFunction:
    poly = require(data, 'polynomial', source=source)
    coefficients = require(poly, 'coefficients', 'polynomial.', source)
    if not isinstance(coefficients, list) or not coefficients:
        raise ConfigError('polynomial.coefficients', 'must be a non-empty list',
                          source=source)
    coefficients = np.array([as_float(a, f'polynomial.coefficients[{i}]', source=source)
                             for i, a in enumerate(coefficients)])
    segments = require(poly, 'segments', 'polynomial.', source)
    if not isinstance(segments, list) or len(segments) != 2:
        raise ConfigError('polynomial.segments', 'must be [t_s1, t_s2] in s', source=source)
    t_s1, t_s2 = (as_float(t, f'polynomial.segments[{i}]', source=source, minimum=0.0)
                  for i, t in enumerate(segments))
    if t_s2 < t_s1:
        raise ConfigError('polynomial.segments', 't_s2 must not be before t_s1', source=source)
    return CoefficientFunction(coefficients=coefficients, segments=(t_s1, t_s2))
