"""
rosbag2's YAML: offered QoS profiles and the block layout of ``metadata.yaml``.

Profiles are encoded as rosbag2 Jazzy does (``rosbag2_storage/qos.cpp``, metadata version 9:
policy names as rmw's strings, durations as ``{sec, nsec}``), and YAML is emitted in the shape
yaml-cpp gives it (indented sequences, ``~`` for null, ``""`` for empty strings, no aliases).
"""

from collections.abc import Sequence
from dataclasses import dataclass

import yaml

INT64_MAX = 2 ** 63 - 1
NS_PER_S = 1_000_000_000
# rmw's RMW_DURATION_INFINITE, as publishers of most middlewares report it.
DURATION_INFINITE_NS = INT64_MAX

_ANY = ('system_default', 'best_available', 'unknown')
_POLICIES = {
    'history': ('system_default', 'keep_last', 'keep_all', 'unknown'),
    'reliability': ('reliable', 'best_effort') + _ANY,
    'durability': ('transient_local', 'volatile') + _ANY,
    'liveliness': ('automatic', 'manual_by_topic') + _ANY,
}


@dataclass(frozen=True)
class OfferedQos:
    """A publisher's offered QoS profile; policies are rmw's strings, durations int ns."""

    history: str = 'keep_last'
    depth: int = 10
    reliability: str = 'reliable'
    durability: str = 'volatile'
    deadline_ns: int = 0
    lifespan_ns: int = 0
    liveliness: str = 'system_default'
    liveliness_lease_duration_ns: int = 0
    avoid_ros_namespace_conventions: bool = False

    def __post_init__(self) -> None:
        """Reject unknown policy strings and durations that are not int ns >= 0."""
        for policy, allowed in _POLICIES.items():
            if getattr(self, policy) not in allowed:
                raise ValueError(f'{policy} {getattr(self, policy)!r} not one of {allowed}')
        for name in ('depth', 'deadline_ns', 'lifespan_ns', 'liveliness_lease_duration_ns'):
            value = getattr(self, name)
            if not is_int_in(value, 0, INT64_MAX):
                raise ValueError(f'{name} must be an int >= 0, got {value!r}')

    def to_yaml_dict(self) -> dict[str, object]:
        """Return the profile as rosbag2 Jazzy encodes it (``rosbag2_storage/qos.cpp``)."""
        def rmw_time(duration_ns: int) -> dict[str, int]:
            return {'sec': duration_ns // NS_PER_S, 'nsec': duration_ns % NS_PER_S}
        return {
            'history': self.history, 'depth': self.depth,
            'reliability': self.reliability, 'durability': self.durability,
            'deadline': rmw_time(self.deadline_ns), 'lifespan': rmw_time(self.lifespan_ns),
            'liveliness': self.liveliness,
            'liveliness_lease_duration': rmw_time(self.liveliness_lease_duration_ns),
            'avoid_ros_namespace_conventions': self.avoid_ros_namespace_conventions,
        }


def is_int_in(value: object, low: int, high: int) -> bool:
    """Tell whether ``value`` is an int (not a bool) in [low, high]."""
    return isinstance(value, int) and not isinstance(value, bool) and low <= value <= high


class _Rosbag2Dumper(yaml.SafeDumper):
    """Emit YAML shaped like yaml-cpp's: indented sequences, ``~``, ``""``, no aliases."""

    def increase_indent(self, flow: bool = False, indentless: bool = False) -> None:
        return super().increase_indent(flow, False)

    def ignore_aliases(self, data: object) -> bool:
        return True


def _represent_str(dumper: yaml.SafeDumper, value: str) -> yaml.ScalarNode:
    if value == '':
        return dumper.represent_scalar('tag:yaml.org,2002:str', '', style='"')
    return dumper.represent_str(value)


_Rosbag2Dumper.add_representer(
    type(None), lambda dumper, _: dumper.represent_scalar('tag:yaml.org,2002:null', '~'))
_Rosbag2Dumper.add_representer(str, _represent_str)


def dump_yaml(data: object) -> str:
    """Dump ``data`` as block YAML in rosbag2's layout, without a trailing newline."""
    text = yaml.dump(data, Dumper=_Rosbag2Dumper, sort_keys=False, default_flow_style=False,
                     allow_unicode=True, width=1 << 30)
    return text.rstrip('\n')


def serialize_qos_profiles(profiles: Sequence[OfferedQos]) -> str:
    """Serialize profiles as the ``offered_qos_profiles`` channel metadata string."""
    return dump_yaml([profile.to_yaml_dict() for profile in profiles])
