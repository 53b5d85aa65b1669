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

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
