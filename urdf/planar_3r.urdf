<?xml version="1.0"?>
<!--
  The planar three-link arm of Khadem (1988), chapter IV: three revolute joints about z,
  links of length 6 (model units), the end-effector frame `tip` at the end of link 3.
  Collision geometry: one zero-radius cylinder per link along its axis; the robot model loads
  cylinders as capsules (as example-robot-data's panda_collision does), so each link is a
  segment and its closest point to an obstacle lies on its centre line, as in the thesis.
  Limits are +-720 degrees: the thesis' theta2 reaches 385 degrees.
-->
<robot name="planar_3r">
  <material name="grey"><color rgba="0.6 0.6 0.65 1"/></material>

  <link name="base">
    <visual><geometry><sphere radius="0.4"/></geometry><material name="grey"/></visual>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base"/><child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-12.566370614359172" upper="12.566370614359172" effort="100" velocity="10"/>
  </joint>
  <link name="link1">
    <inertial><origin xyz="3 0 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="3" iyz="0" izz="3"/></inertial>
    <visual><origin xyz="3 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.15" length="6"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="3 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0" length="6"/></geometry></collision>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="6 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-12.566370614359172" upper="12.566370614359172" effort="100" velocity="10"/>
  </joint>
  <link name="link2">
    <inertial><origin xyz="3 0 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="3" iyz="0" izz="3"/></inertial>
    <visual><origin xyz="3 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.15" length="6"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="3 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0" length="6"/></geometry></collision>
  </link>

  <joint name="joint3" type="revolute">
    <parent link="link2"/><child link="link3"/>
    <origin xyz="6 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-12.566370614359172" upper="12.566370614359172" effort="100" velocity="10"/>
  </joint>
  <link name="link3">
    <inertial><origin xyz="3 0 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="3" iyz="0" izz="3"/></inertial>
    <visual><origin xyz="3 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.15" length="6"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="3 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0" length="6"/></geometry></collision>
  </link>

  <joint name="tip_joint" type="fixed">
    <parent link="link3"/><child link="tip"/>
    <origin xyz="6 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tip"/>
</robot>
