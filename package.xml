<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>fault_tolerant_planner</name>
  <version>0.1.0</version>
  <description>
    Resolved-rate planning for a redundant (SSRMS-type, 7-DOF) manipulator that keeps the
    end-effector on its path when a joint locks, with a global null-space compensation that keeps
    the joint-velocity jump at the lock small.
  </description>
  <maintainer email="maintainers@fault-tolerant-planner.invalid">fault_tolerant_planner maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- ROS packages the nodes, the launch file and the tools import. -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <!-- urdf_parser_py (core/urdf_chain.py) is released as the ROS package urdfdom_py. -->
  <exec_depend>urdfdom_py</exec_depend>

  <!-- Python libraries, by rosdep key. -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- The bag reader decodes CDR with mcap-ros2-support (a pip rosdep key). The mcap library itself
       (the bag writer) has no rosdep key: it comes from pip (requirements.txt), and
       mcap-ros2-support depends on it. -->
  <exec_depend>mcap-ros2-support</exec_depend>

  <!-- The lint tests (test/test_flake8.py, test/test_pep257.py) and the test suite. -->
  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-catkin-pkg</test_depend>
  <test_depend>python3-colcon-common-extensions</test_depend>
  <test_depend>python3-pil</test_depend>
  <test_depend>python3-rosbags-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
