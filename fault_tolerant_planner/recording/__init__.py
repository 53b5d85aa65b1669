"""
Recording of ROS 2 topics to rosbag2 (Jazzy) MCAP bag folders, in pure Python.

:class:`BagWriter` writes ``<folder>/<folder name>_0.mcap`` and ``metadata.yaml`` the way
rosbag2's MCAP storage plugin does; :mod:`.message_definitions` builds the ``ros2msg``
schemas from the installed ``.msg`` files; :mod:`.rosbag2_yaml` holds the QoS profiles and
the YAML layout rosbag2 uses. Nothing here imports rclpy; the ROS side is
:mod:`fault_tolerant_planner.nodes.recorder_node`.
"""

from fault_tolerant_planner.recording.bag_writer import BagWriter, RecordingError
from fault_tolerant_planner.recording.message_definitions import (
    build_msg_schema_text, get_message_definition, MessageDefinition, MessageDefinitionError)
from fault_tolerant_planner.recording.rosbag2_yaml import (
    DURATION_INFINITE_NS, OfferedQos, serialize_qos_profiles)

__all__ = [
    'BagWriter',
    'build_msg_schema_text',
    'DURATION_INFINITE_NS',
    'get_message_definition',
    'MessageDefinition',
    'MessageDefinitionError',
    'OfferedQos',
    'RecordingError',
    'serialize_qos_profiles',
]
