"""Message classes by interface name and back (recording.message_types), without rclpy."""

import subprocess
import sys

from fault_tolerant_planner.recording.message_types import import_message_type, message_type_name
import pytest
from ros_fixtures import child_env
from sensor_msgs.msg import JointState, TimeReference
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory


@pytest.mark.parametrize('cls, name', [
    (JointState, 'sensor_msgs/msg/JointState'),
    (TimeReference, 'sensor_msgs/msg/TimeReference'),
    (Float64MultiArray, 'std_msgs/msg/Float64MultiArray'),
    (JointTrajectory, 'trajectory_msgs/msg/JointTrajectory')])
def test_name_and_class_round_trip(cls, name):
    assert import_message_type(name) is cls
    assert message_type_name(cls()) == name


@pytest.mark.parametrize('name, reason', [
    ('sensor_msgs/JointState', 'not of the form'),
    ('sensor_msgs/msg/', 'not of the form'),
    ('no_such_pkg/msg/Thing', 'is not installed'),
    ('sensor_msgs/msg/NoSuchType', 'is not installed')])
def test_bad_names_raise_value_error(name, reason):
    with pytest.raises(ValueError, match=reason):
        import_message_type(name)


def test_message_type_name_of_a_non_message():
    with pytest.raises(ValueError, match='not a ROS message class'):
        message_type_name(object())


def test_module_imports_no_rclpy():
    code = ('import sys\nimport fault_tolerant_planner.recording.message_types\n'
            'print(sorted(m for m in sys.modules if m.startswith("rclpy")))')
    result = subprocess.run([sys.executable, '-c', code], env=child_env(),
                            capture_output=True, text=True, check=True, timeout=60)
    assert result.stdout.strip() == '[]'
