<?xml version="1.0"?>
<!--
  A made-up 6-joint chain for the kinematics tests: axes of odd, unnormalised directions (the
  default x axis once), rpy offsets on every joint, fixed joints between arm joints and after
  the last one, a continuous joint, a side branch (a camera on a fixed joint, so the tip must be
  named) and a pedestal above the base link. Lengths m, angles rad.
-->
<robot name="odd_chain">
  <link name="world"/>
  <link name="pedestal"/>
  <link name="l1"/>
  <link name="l1_flange"/>
  <link name="l2"/>
  <link name="l3"/>
  <link name="l3_spacer"/>
  <link name="l3_adapter"/>
  <link name="l4"/>
  <link name="l5"/>
  <link name="l6"/>
  <link name="camera"/>
  <link name="tool"/>
  <joint name="pedestal_joint" type="fixed">
    <parent link="world"/>
    <child link="pedestal"/>
    <origin xyz="0.3 0.1 0.5" rpy="0.1 -0.2 0.7"/>
  </joint>
  <joint name="j1" type="revolute">
    <parent link="pedestal"/>
    <child link="l1"/>
    <origin xyz="0.05 -0.02 0.31" rpy="0.2 0.1 -0.4"/>
    <axis xyz="0.2 0.1 1.0"/>
    <limit lower="-2.5" upper="2.5" velocity="1.2" effort="50"/>
  </joint>
  <joint name="flange" type="fixed">
    <parent link="l1"/>
    <child link="l1_flange"/>
    <origin xyz="0.0 0.04 0.12" rpy="-0.3 0.25 1.1"/>
  </joint>
  <joint name="j2" type="revolute">
    <parent link="l1_flange"/>
    <child link="l2"/>
    <origin xyz="0.1 0.0 0.05" rpy="1.3 -0.2 0.4"/>
    <axis xyz="1 -2 0.5"/>
    <limit lower="-1.9" upper="1.7" velocity="1.0" effort="50"/>
  </joint>
  <joint name="j3" type="continuous">
    <parent link="l2"/>
    <child link="l3"/>
    <origin xyz="0.42 0.03 -0.06" rpy="-0.7 0.9 0.2"/>
    <axis xyz="0 0.6 -0.8"/>
    <limit velocity="1.5" effort="30"/>
  </joint>
  <joint name="spacer" type="fixed">
    <parent link="l3"/>
    <child link="l3_spacer"/>
    <origin xyz="0.1 -0.05 0.2" rpy="0.5 0 -0.6"/>
  </joint>
  <joint name="adapter" type="fixed">
    <parent link="l3_spacer"/>
    <child link="l3_adapter"/>
    <origin xyz="0.0 0.02 0.03" rpy="0 1.2 0"/>
  </joint>
  <joint name="j4" type="revolute">
    <parent link="l3_adapter"/>
    <child link="l4"/>
    <origin xyz="0.25 0.1 0.0" rpy="2.1 0.3 -1.2"/>
    <limit lower="-2.2" upper="2.0" velocity="2.0" effort="20"/>
  </joint>
  <joint name="j5" type="revolute">
    <parent link="l4"/>
    <child link="l5"/>
    <origin xyz="0.0 0.33 0.07" rpy="0 -0.5 3.0"/>
    <axis xyz="-0.3 0.3 0.9"/>
    <limit lower="-2.9" upper="2.9" velocity="2.5" effort="10"/>
  </joint>
  <joint name="j6" type="revolute">
    <parent link="l5"/>
    <child link="l6"/>
    <origin xyz="0.04 0.0 0.11" rpy="-1.0 0.4 0.1"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.0" upper="1.0" velocity="3.0" effort="10"/>
  </joint>
  <joint name="camera_mount" type="fixed">
    <parent link="l4"/>
    <child link="camera"/>
    <origin xyz="0.05 0.05 0.05" rpy="0 0 0"/>
  </joint>
  <joint name="tool_mount" type="fixed">
    <parent link="l6"/>
    <child link="tool"/>
    <origin xyz="0.02 -0.03 0.15" rpy="0.3 0.2 0.1"/>
  </joint>
</robot>
