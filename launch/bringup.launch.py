"""Bring up the simulated arm, fault monitor, planner and recorder (``ros2 launch``).

    ros2 launch fault_tolerant_planner bringup.launch.py
    ros2 topic pub --once /fault/joint_lock std_msgs/msg/String "{data: joint_2}"

Parameters come from ``config/nodes.yaml``; pass ``params_file:=...`` to use another file.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

EXECUTABLES = ('recorder_node', 'fault_monitor_node', 'planner_node', 'sim_arm_node')


def generate_launch_description():
    """Launch description: one Node action per executable, sharing one parameter file."""
    default_params = os.path.join(get_package_share_directory('fault_tolerant_planner'),
                                  'config', 'nodes.yaml')
    params = LaunchConfiguration('params_file')
    return LaunchDescription(
        [DeclareLaunchArgument('params_file', default_value=default_params,
                               description='Parameter file of the four nodes')]
        + [Node(package='fault_tolerant_planner', executable=executable,
                parameters=[params], output='screen') for executable in EXECUTABLES])
