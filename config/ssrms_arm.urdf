<?xml version="1.0"?>
<robot name="ssrms_type_7dof" version="1.0">
  <!-- ssrms_type_7dof: exported by the ftplanner arm command from the arm model (fingerprint 29471daea517cd8a). Lengths m, angles rad, speeds rad/s; effort limits unknown (written as 0); acceleration limits are not part of URDF. -->
  <link name="base_link" />
  <link name="link_1">
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <geometry>
        <sphere radius="0.26" />
      </geometry>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 0.3" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.13" length="0.6" />
      </geometry>
    </visual>
  </link>
  <link name="link_2">
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <geometry>
        <sphere radius="0.26" />
      </geometry>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 0.25" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.13" length="0.5" />
      </geometry>
    </visual>
  </link>
  <link name="link_3">
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <geometry>
        <sphere radius="0.26" />
      </geometry>
    </visual>
    <visual>
      <origin xyz="2.5 0.0 0.25" rpy="0.0 1.4711276743037347 0.0" />
      <geometry>
        <cylinder radius="0.13" length="5.024937810560445" />
      </geometry>
    </visual>
  </link>
  <link name="link_4">
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <geometry>
        <sphere radius="0.26" />
      </geometry>
    </visual>
    <visual>
      <origin xyz="2.5 0.0 0.25" rpy="0.0 1.4711276743037347 0.0" />
      <geometry>
        <cylinder radius="0.13" length="5.024937810560445" />
      </geometry>
    </visual>
  </link>
  <link name="link_5">
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <geometry>
        <sphere radius="0.26" />
      </geometry>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 0.25" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.13" length="0.5" />
      </geometry>
    </visual>
  </link>
  <link name="link_6">
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <geometry>
        <sphere radius="0.26" />
      </geometry>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 0.25" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.13" length="0.5" />
      </geometry>
    </visual>
  </link>
  <link name="link_7">
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <geometry>
        <sphere radius="0.26" />
      </geometry>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 0.3" rpy="0.0 0.0 0.0" />
      <geometry>
        <cylinder radius="0.13" length="0.6" />
      </geometry>
    </visual>
  </link>
  <link name="tip_link" />
  <joint name="joint_1" type="continuous">
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
    <axis xyz="0.0 0.0 1.0" />
    <parent link="base_link" />
    <child link="link_1" />
    <limit effort="0.0" velocity="0.1" />
  </joint>
  <joint name="joint_2" type="continuous">
    <origin xyz="0.0 0.0 0.6" rpy="1.5707963267948966 -1.5707963267948966 0.0" />
    <axis xyz="0.0 0.0 1.0" />
    <parent link="link_1" />
    <child link="link_2" />
    <limit effort="0.0" velocity="0.1" />
  </joint>
  <joint name="joint_3" type="continuous">
    <origin xyz="0.0 0.0 0.5" rpy="-1.5707963267948966 0.0 0.0" />
    <axis xyz="0.0 0.0 1.0" />
    <parent link="link_2" />
    <child link="link_3" />
    <limit effort="0.0" velocity="0.1" />
  </joint>
  <joint name="joint_4" type="continuous">
    <origin xyz="5.0 0.0 0.5" rpy="0.0 0.0 0.0" />
    <axis xyz="0.0 0.0 1.0" />
    <parent link="link_3" />
    <child link="link_4" />
    <limit effort="0.0" velocity="0.1" />
  </joint>
  <joint name="joint_5" type="continuous">
    <origin xyz="5.0 0.0 0.5" rpy="0.0 0.0 0.0" />
    <axis xyz="0.0 0.0 1.0" />
    <parent link="link_4" />
    <child link="link_5" />
    <limit effort="0.0" velocity="0.1" />
  </joint>
  <joint name="joint_6" type="continuous">
    <origin xyz="0.0 0.0 0.5" rpy="1.5707963267948966 1.5707963267948966 0.0" />
    <axis xyz="0.0 0.0 1.0" />
    <parent link="link_5" />
    <child link="link_6" />
    <limit effort="0.0" velocity="0.1" />
  </joint>
  <joint name="joint_7" type="continuous">
    <origin xyz="0.0 0.0 0.5" rpy="-1.5707963267948966 0.0 0.0" />
    <axis xyz="0.0 0.0 1.0" />
    <parent link="link_6" />
    <child link="link_7" />
    <limit effort="0.0" velocity="0.1" />
  </joint>
  <joint name="tip_link_joint" type="fixed">
    <origin xyz="0.0 0.0 0.6" rpy="0.0 0.0 0.0" />
    <parent link="link_7" />
    <child link="tip_link" />
  </joint>
</robot>
