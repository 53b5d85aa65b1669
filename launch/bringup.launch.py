"""
Bring up the simulated arm, fault monitor, planner and recorder (``ros2 launch``).

    ros2 launch fault_tolerant_planner bringup.launch.py [namespace:=arm1] [output:=DIR]
    ros2 service call /planner/start std_srvs/srv/Trigger
    ros2 topic pub --once -w 3 /fault/joint_lock std_msgs/msg/String "{data: joint_2}"

Parameters come from ``config/nodes.yaml`` (keys that match under any namespace); pass
``params_file:=...`` to use another file. The task starts on the ``planner/start`` service.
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
    namespace = LaunchConfiguration('namespace')
    # The recorder's output folder is a launch argument ('' = the recorder's default name).
    overrides = {'recorder_node': [{'output': LaunchConfiguration('output')}]}
    nodes = [Node(package='fault_tolerant_planner', executable=executable, namespace=namespace,
                  parameters=[params] + overrides.get(executable, []), output='screen')
             for executable in EXECUTABLES]
    return LaunchDescription([
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='Parameter file of the four nodes'),
        DeclareLaunchArgument('namespace', default_value='',
                              description='Namespace of the four nodes and their topics'),
        DeclareLaunchArgument('output', default_value='',
                              description='Bag folder of the recorder; empty: '
                                          'rosbag2_YYYY_MM_DD-HH_MM_SS in the working folder'),
    ] + nodes)
