"""Schemas built from the installed .msg files, checked against mcap-ros2 and rosbags."""

import os
import subprocess
import sys

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from fault_tolerant_planner.recording import message_definitions as md
from geometry_msgs.msg import Point, PointStamped
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory
import pytest
from rclpy.serialization import serialize_message
from ros_fixtures import child_env
from rosbags.typesys import get_types_from_msg, get_typestore, Stores
from sensor_msgs.msg import JointState, NavSatFix
from std_msgs.msg import Header

DELIMITER = '=' * 80 + '\n'


def _share_text(package: str, name: str) -> str:
    with open(os.path.join(sys.prefix, 'share', package, 'msg', name + '.msg')) as stream:
        return stream.read()


def _parts(text: str):
    """Split a schema into its root text and [(name, text)] of the appended types."""
    chunks = text.split('\n' + DELIMITER)
    parts = []
    for chunk in chunks[1:]:
        first, _, rest = chunk.partition('\n')
        assert first.startswith('MSG: ')
        parts.append((first[len('MSG: '):], rest))
    return chunks[0], parts


def _decode_both(type_name: str, message) -> tuple:
    text = md.build_msg_schema_text(type_name)
    data = serialize_message(message)
    schema = Schema(id=1, name=type_name, encoding='ros2msg', data=text.encode())
    by_mcap = DecoderFactory().decoder_for('cdr', schema)(data)
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(text, type_name))
    # serialize_message reports a few bytes more than it wrote (bytes received over DDS are
    # exact), which trips rosbags' size check; parse with its deserializer and check the end.
    msgdef = store.get_msgdef(type_name)
    by_rosbags, end = msgdef.deserialize_cdr_le(data[4:], 0, msgdef.cls, store)
    assert 4 + end <= len(data) <= 4 + end + 16
    return by_mcap, by_rosbags


def test_joint_state_schema_has_header_and_time():
    """The JointState schema has Header and Time, each once, in rosbag2 layout."""
    text = md.build_msg_schema_text('sensor_msgs/msg/JointState')
    root, parts = _parts(text)
    assert root == _share_text('sensor_msgs', 'JointState')
    assert [name for name, _ in parts] == ['std_msgs/Header', 'builtin_interfaces/Time']
    assert parts[0][1] == _share_text('std_msgs', 'Header')
    assert parts[1][1] == _share_text('builtin_interfaces', 'Time')
    assert text.count('MSG: ') == 2 and DELIMITER + 'MSG: std_msgs/Header\n' in text


def test_diagnostic_array_nested_types_depth_first_in_sorted_order():
    """Nested dependencies come depth first, sorted, once each."""
    _, parts = _parts(md.build_msg_schema_text('diagnostic_msgs/msg/DiagnosticArray'))
    # rosbag2's LocalMessageDefinitionSource: a std::set of dependencies, depth first.
    assert [name for name, _ in parts] == [
        'diagnostic_msgs/DiagnosticStatus', 'diagnostic_msgs/KeyValue', 'std_msgs/Header',
        'builtin_interfaces/Time']


def test_point_stamped_schema():
    """The PointStamped schema has Point, Header and Time."""
    _, parts = _parts(md.build_msg_schema_text('geometry_msgs/msg/PointStamped'))
    assert [name for name, _ in parts] == [
        'geometry_msgs/Point', 'std_msgs/Header', 'builtin_interfaces/Time']


def test_decoders_parse_the_schemas():
    """The mcap-ros2 and rosbags decoders parse rclpy-serialized messages."""
    joint = JointState(header=Header(stamp=Time(sec=12, nanosec=345), frame_id='base'),
                       name=['a', 'b'], position=[0.5, -1.0], velocity=[], effort=[2.0])
    by_mcap, by_rosbags = _decode_both('sensor_msgs/msg/JointState', joint)
    for decoded in (by_mcap, by_rosbags):
        assert decoded.header.stamp.sec == 12 and decoded.header.stamp.nanosec == 345
        assert decoded.header.frame_id == 'base' and list(decoded.name) == ['a', 'b']
        assert list(decoded.position) == [0.5, -1.0] and list(decoded.effort) == [2.0]
    array = DiagnosticArray(status=[DiagnosticStatus(
        level=DiagnosticStatus.WARN, name='joint 3', message='locked', hardware_id='j3',
        values=[KeyValue(key='rate', value='0.0')])])
    for decoded in _decode_both('diagnostic_msgs/msg/DiagnosticArray', array):
        [status] = decoded.status
        assert (status.level, status.name, status.values[0].key) == (1, 'joint 3', 'rate')
    point = PointStamped(point=Point(x=1.0, y=2.0, z=3.0))
    for decoded in _decode_both('geometry_msgs/msg/PointStamped', point):
        assert (decoded.point.x, decoded.point.y, decoded.point.z) == (1.0, 2.0, 3.0)
    fix = NavSatFix(latitude=1.5, position_covariance=[float(i) for i in range(9)])
    for decoded in _decode_both('sensor_msgs/msg/NavSatFix', fix):
        assert decoded.latitude == 1.5 and list(decoded.position_covariance)[8] == 8.0


def test_field_parsing_covers_ros2_msg_syntax():
    """Arrays, bounds, constants, comments and short names are parsed."""
    text = '\n'.join([
        '# comment line',
        '   ',
        'Header header  # trailing comment',
        'time stamp',
        'int32 LIMIT=5',
        'string NAME="a # not a comment"',
        'string<=8 short_name',
        'string<=8[<=2] short_names',
        'wstring wide',
        'float64[3] triple',
        'uint8[<=4] bounded',
        'Point[] points',
        'geometry_msgs/Pose pose',
        'geometry_msgs/msg/Twist twist',
        'builtin_interfaces/Duration duration',
        'int32 value 7',
        '---',
        'bool ok',
    ])
    assert md.parse_msg_dependencies(text, 'my_msgs') == [
        'builtin_interfaces/Duration', 'builtin_interfaces/Time', 'geometry_msgs/Pose',
        'geometry_msgs/Twist', 'my_msgs/Point', 'std_msgs/Header']


@pytest.mark.parametrize('line', ['float64', 'float64[x] values', 'int32<=3 bounded',
                                  'a/b/c/d field', 'foo/srv/Bar field'])
def test_malformed_fields_raise(line):
    """A line that is not a field raises MessageDefinitionError."""
    with pytest.raises(md.MessageDefinitionError):
        md.parse_msg_dependencies(line, 'pkg')


def test_missing_definitions_are_reported_not_raised():
    """Unknown types give encoding unknown with a reason."""
    definition = md.get_message_definition('no_such_msgs/msg/Thing')
    assert (definition.encoding, definition.text) == ('unknown', '')
    assert 'no_such_msgs' in definition.error
    assert md.get_message_definition('not a type').encoding == 'unknown'
    with pytest.raises(md.MessageDefinitionError):
        md.build_msg_schema_text('std_msgs/msg/NoSuchType')
    with pytest.raises(md.MessageDefinitionError, match='pkg/msg/Type'):
        md.split_type_name('std_msgs')


def test_local_package_with_short_names_and_idl_fallback(tmp_path, monkeypatch):
    """A package found through AMENT_PREFIX_PATH, with an .idl-only type."""
    share = tmp_path / 'share'
    (share / 'ament_index' / 'resource_index' / 'packages').mkdir(parents=True)
    for package in ('rec_test_msgs',):
        (share / 'ament_index' / 'resource_index' / 'packages' / package).write_text('')
    (share / 'rec_test_msgs' / 'msg').mkdir(parents=True)
    (share / 'rec_test_msgs' / 'msg' / 'Outer.msg').write_text(
        'Header header\nInner[<=3] inner\nInner again\n')
    (share / 'rec_test_msgs' / 'msg' / 'Inner.msg').write_text('string<=4 tag\n')
    (share / 'rec_test_msgs' / 'msg' / 'OnlyIdl.idl').write_text(
        '#include "std_msgs/msg/Header.idl"\nmodule rec_test_msgs { };\n')
    monkeypatch.setenv('AMENT_PREFIX_PATH', f'{tmp_path}{os.pathsep}{sys.prefix}')
    outer = md.get_message_definition('rec_test_msgs/msg/Outer')
    assert outer.encoding == 'ros2msg'
    assert [name for name, _ in _parts(outer.text)[1]] == [
        'rec_test_msgs/Inner', 'std_msgs/Header', 'builtin_interfaces/Time']
    idl = md.get_message_definition('rec_test_msgs/msg/OnlyIdl')
    assert idl.encoding == 'ros2idl'
    assert idl.text.startswith(DELIMITER + 'IDL: rec_test_msgs/msg/OnlyIdl\n#include')
    assert '\n' + DELIMITER + 'IDL: std_msgs/msg/Header\n' in idl.text


def test_module_imports_no_rclpy():
    """The recording package imports no rclpy."""
    code = ('import sys\nimport fault_tolerant_planner.recording\n'
            'print(sorted(m for m in sys.modules if m.startswith("rclpy")))')
    result = subprocess.run([sys.executable, '-c', code], env=child_env(),
                            capture_output=True, text=True, check=True, timeout=60)
    assert result.stdout.strip() == '[]'
