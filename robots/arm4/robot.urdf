<?xml version="1.0"?>
<!-- arm4: articulated desktop arm (base yaw, shoulder, elbow, wrist pitch) with a downward suction tool.
     Link sizes are in the class of a desktop arm such as the Dobot Magician; see README.md.
     Zero pose: upper arm vertical, forearm horizontal along +x, tool pointing down. -->
<robot name="arm4">
  <material name="base_grey"><color rgba="0.25 0.27 0.30 1"/></material>
  <material name="arm_white"><color rgba="0.92 0.92 0.90 1"/></material>
  <material name="joint_dark"><color rgba="0.15 0.15 0.17 1"/></material>
  <material name="tool_orange"><color rgba="0.95 0.55 0.10 1"/></material>

  <link name="base_link">
    <visual><origin xyz="0 0 0.03"/><geometry><cylinder radius="0.075" length="0.06"/></geometry><material name="base_grey"/></visual>
    <inertial><origin xyz="0 0 0.03"/><mass value="2.0"/><inertia ixx="0.003" iyy="0.003" izz="0.005" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>

  <joint name="base_yaw" type="revolute">
    <parent link="base_link"/><child link="turret"/>
    <origin xyz="0 0 0.06"/><axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" velocity="2.0" effort="10"/>
  </joint>
  <link name="turret">
    <visual><origin xyz="0 0 0.035"/><geometry><cylinder radius="0.055" length="0.07"/></geometry><material name="arm_white"/></visual>
    <visual><origin xyz="0 0 0.08" rpy="1.5708 0 0"/><geometry><cylinder radius="0.03" length="0.09"/></geometry><material name="joint_dark"/></visual>
    <inertial><origin xyz="0 0 0.04"/><mass value="1.0"/><inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>

  <joint name="shoulder" type="revolute">
    <parent link="turret"/><child link="upper_arm"/>
    <origin xyz="0 0 0.08"/><axis xyz="0 1 0"/>
    <limit lower="-0.6" upper="1.45" velocity="2.0" effort="10"/>
  </joint>
  <link name="upper_arm">
    <visual><origin xyz="0 0 0.08"/><geometry><box size="0.036 0.05 0.16"/></geometry><material name="arm_white"/></visual>
    <visual><origin xyz="0 0 0.16" rpy="1.5708 0 0"/><geometry><cylinder radius="0.024" length="0.06"/></geometry><material name="joint_dark"/></visual>
    <inertial><origin xyz="0 0 0.08"/><mass value="0.4"/><inertia ixx="0.001" iyy="0.001" izz="0.0002" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>

  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/><child link="forearm"/>
    <origin xyz="0 0 0.16"/><axis xyz="0 1 0"/>
    <limit lower="-1.0" upper="1.7" velocity="2.0" effort="10"/>
  </joint>
  <link name="forearm">
    <visual><origin xyz="0.09 0 0"/><geometry><box size="0.18 0.04 0.032"/></geometry><material name="arm_white"/></visual>
    <visual><origin xyz="0.18 0 0" rpy="1.5708 0 0"/><geometry><cylinder radius="0.018" length="0.05"/></geometry><material name="joint_dark"/></visual>
    <inertial><origin xyz="0.09 0 0"/><mass value="0.3"/><inertia ixx="0.0002" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>

  <joint name="wrist_pitch" type="revolute">
    <parent link="forearm"/><child link="wrist"/>
    <origin xyz="0.18 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="1.4" velocity="3.0" effort="5"/>
  </joint>
  <link name="wrist">
    <visual><origin xyz="0.02 0 -0.01"/><geometry><box size="0.05 0.034 0.03"/></geometry><material name="joint_dark"/></visual>
    <visual><origin xyz="0.03 0 -0.04"/><geometry><cylinder radius="0.008" length="0.05"/></geometry><material name="arm_white"/></visual>
    <visual><origin xyz="0.03 0 -0.0675"/><geometry><cylinder radius="0.012" length="0.005"/></geometry><material name="tool_orange"/></visual>
    <inertial><origin xyz="0.02 0 -0.02"/><mass value="0.1"/><inertia ixx="0.00005" iyy="0.00005" izz="0.00005" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>

  <!-- Tool centre point: the suction cup's lip. Its z axis points out of the tool (down at a pick). -->
  <joint name="tool_mount" type="fixed">
    <parent link="wrist"/><child link="tool"/>
    <origin xyz="0.03 0 -0.07" rpy="3.14159265358979 0 0"/>
  </joint>
  <link name="tool"/>
</robot>
