"""Recording of ROS 2 topics to rosbag2 (Jazzy) MCAP bag folders, in pure Python.

:class:`BagWriter` writes ``<folder>/<folder name>_0.mcap`` and ``metadata.yaml`` the way
rosbag2's MCAP storage plugin does; :mod:`.message_definitions` builds the ``ros2msg``
schemas from the installed ``.msg`` files. Nothing here imports rclpy; the ROS side is
:mod:`fault_tolerant_planner.nodes.recorder_node`.
"""

from fault_tolerant_planner.recording.bag_writer import (
    BagWriter, DURATION_INFINITE_NS, OfferedQos, RecordingError, serialize_qos_profiles)
from fault_tolerant_planner.recording.message_definitions import (
    build_msg_schema_text, get_message_definition, MessageDefinition, MessageDefinitionError)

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
