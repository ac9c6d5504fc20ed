<?xml version="1.0"?>
<!-- scara4: SCARA conveyor picker (shoulder yaw, elbow yaw, prismatic quill z, wrist yaw) with a suction tool.
     Sizes in the class of a 350 mm-reach table-top SCARA; see README.md.
     Zero pose: both links along +x, quill at the top of its stroke, tool pointing down. -->
<robot name="scara4">
  <material name="base_grey"><color rgba="0.25 0.27 0.30 1"/></material>
  <material name="arm_blue"><color rgba="0.20 0.40 0.75 1"/></material>
  <material name="arm_white"><color rgba="0.92 0.92 0.90 1"/></material>
  <material name="joint_dark"><color rgba="0.15 0.15 0.17 1"/></material>
  <material name="tool_orange"><color rgba="0.95 0.55 0.10 1"/></material>

  <link name="base_link">
    <visual><origin xyz="0 0 0.01"/><geometry><box size="0.16 0.16 0.02"/></geometry><material name="base_grey"/></visual>
    <visual><origin xyz="0 0 0.125"/><geometry><cylinder radius="0.05" length="0.21"/></geometry><material name="base_grey"/></visual>
    <inertial><origin xyz="0 0 0.1"/><mass value="5.0"/><inertia ixx="0.02" iyy="0.02" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>

  <joint name="shoulder_yaw" type="revolute">
    <parent link="base_link"/><child link="link1"/>
    <origin xyz="0 0 0.23"/><axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" velocity="2.5" effort="20"/>
  </joint>
  <link name="link1">
    <visual><origin xyz="0.1 0 0.0"/><geometry><box size="0.2 0.07 0.04"/></geometry><material name="arm_white"/></visual>
    <visual><origin xyz="0 0 0"/><geometry><cylinder radius="0.05" length="0.045"/></geometry><material name="arm_white"/></visual>
    <inertial><origin xyz="0.1 0 0"/><mass value="1.5"/><inertia ixx="0.001" iyy="0.005" izz="0.005" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>

  <joint name="elbow_yaw" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0.2 0 0.04"/><axis xyz="0 0 1"/>
    <limit lower="-2.4" upper="2.4" velocity="3.0" effort="10"/>
  </joint>
  <link name="link2">
    <visual><origin xyz="0.08 0 0"/><geometry><box size="0.16 0.06 0.035"/></geometry><material name="arm_blue"/></visual>
    <visual><origin xyz="0 0 0"/><geometry><cylinder radius="0.04" length="0.04"/></geometry><material name="arm_blue"/></visual>
    <visual><origin xyz="0.16 0 0.03"/><geometry><cylinder radius="0.028" length="0.09"/></geometry><material name="arm_blue"/></visual>
    <inertial><origin xyz="0.08 0 0"/><mass value="1.0"/><inertia ixx="0.0005" iyy="0.002" izz="0.002" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>

  <!-- The quill: positive travel moves the tool down. -->
  <joint name="quill_z" type="prismatic">
    <parent link="link2"/><child link="quill"/>
    <origin xyz="0.16 0 0"/><axis xyz="0 0 -1"/>
    <limit lower="0.0" upper="0.15" velocity="0.5" effort="50"/>
  </joint>
  <link name="quill">
    <visual><origin xyz="0 0 0.02"/><geometry><cylinder radius="0.01" length="0.14"/></geometry><material name="arm_white"/></visual>
    <inertial><origin xyz="0 0 -0.05"/><mass value="0.2"/><inertia ixx="0.0005" iyy="0.0005" izz="0.00001" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>

  <joint name="wrist_yaw" type="revolute">
    <parent link="quill"/><child link="wrist"/>
    <origin xyz="0 0 -0.05"/><axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" velocity="6.0" effort="2"/>
  </joint>
  <link name="wrist">
    <visual><origin xyz="0 0 -0.012"/><geometry><cylinder radius="0.02" length="0.024"/></geometry><material name="joint_dark"/></visual>
    <visual><origin xyz="0 0 -0.035"/><geometry><cylinder radius="0.007" length="0.03"/></geometry><material name="arm_white"/></visual>
    <visual><origin xyz="0 0 -0.0475"/><geometry><cylinder radius="0.012" length="0.005"/></geometry><material name="tool_orange"/></visual>
    <inertial><origin xyz="0 0 -0.02"/><mass value="0.1"/><inertia ixx="0.00005" iyy="0.00005" izz="0.00005" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>

  <joint name="tool_mount" type="fixed">
    <parent link="wrist"/><child link="tool"/>
    <origin xyz="0 0 -0.05" rpy="3.14159265358979 0 0"/>
  </joint>
  <link name="tool"/>
</robot>
