<?xml version="1.0"?>
<!--
  Kinova Gen3, 7 DOF (no gripper): the joint origins, axes and limits of Kinova's published
  description of the arm (kortex_description, gen3 7dof). The collision geometry is not
  Kinova's meshes: one capsule per link (written as a URDF cylinder, which the robot model loads
  as a capsule of the same length), fitted by hand along the segment between the link's joints,
  radius 4.5-5 cm. Joints 1, 3, 5, 7 are continuous (the model loads them as revolute, +-2 pi).
  The end-effector frame `end_effector_link` is 6.15 cm past the bracelet, on its axis.
-->
<robot name="kinova_gen3_7dof">
  <material name="grey"><color rgba="0.75 0.75 0.78 1"/></material>
  <link name="base_link">
    <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0 0 0.08" rpy="-0 0 0"/><geometry><cylinder radius="0.05" length="0.1"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0.08" rpy="-0 0 0"/><geometry><cylinder radius="0.05" length="0.1"/></geometry></collision>
  </link>
  <link name="shoulder_link">
    <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0 0.0025 -0.07" rpy="-0.0499584 3.14159 0"/><geometry><cylinder radius="0.05" length="0.100125"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0.0025 -0.07" rpy="-0.0499584 3.14159 0"/><geometry><cylinder radius="0.05" length="0.100125"/></geometry></collision>
  </link>
  <link name="half_arm_1_link">
    <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0 -0.11 -0.003" rpy="1.53748 3.14159 0"/><geometry><cylinder radius="0.05" length="0.1801"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 -0.11 -0.003" rpy="1.53748 3.14159 0"/><geometry><cylinder radius="0.05" length="0.1801"/></geometry></collision>
  </link>
  <link name="half_arm_2_link">
    <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0 0.003 -0.11" rpy="-0.033321 3.14159 0"/><geometry><cylinder radius="0.05" length="0.1801"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0.003 -0.11" rpy="-0.033321 3.14159 0"/><geometry><cylinder radius="0.05" length="0.1801"/></geometry></collision>
  </link>
  <link name="forearm_link">
    <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0 -0.11 -0.003" rpy="1.53748 3.14159 0"/><geometry><cylinder radius="0.045" length="0.1801"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 -0.11 -0.003" rpy="1.53748 3.14159 0"/><geometry><cylinder radius="0.045" length="0.1801"/></geometry></collision>
  </link>
  <link name="spherical_wrist_1_link">
    <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0 0 -0.06" rpy="-0 3.14159 0"/><geometry><cylinder radius="0.045" length="0.08"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 -0.06" rpy="-0 3.14159 0"/><geometry><cylinder radius="0.045" length="0.08"/></geometry></collision>
  </link>
  <link name="spherical_wrist_2_link">
    <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0 -0.06 0" rpy="1.5708 0 0"/><geometry><cylinder radius="0.045" length="0.08"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 -0.06 0" rpy="1.5708 0 0"/><geometry><cylinder radius="0.045" length="0.08"/></geometry></collision>
  </link>
  <link name="bracelet_link">
    <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><origin xyz="0 0 -0.03" rpy="-0 3.14159 0"/><geometry><cylinder radius="0.045" length="0.04"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 -0.03" rpy="-0 3.14159 0"/><geometry><cylinder radius="0.045" length="0.04"/></geometry></collision>
  </link>
  <joint name="joint_1" type="continuous">
    <parent link="base_link"/><child link="shoulder_link"/>
    <origin xyz="0 0 0.15643" rpy="3.14159 0 0"/><axis xyz="0 0 1"/>
    <limit effort="39" velocity="1.39"/>
  </joint>
  <joint name="joint_2" type="revolute">
    <parent link="shoulder_link"/><child link="half_arm_1_link"/>
    <origin xyz="0 0.005375 -0.12838" rpy="1.5708 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.41" upper="2.41" effort="39" velocity="1.39"/>
  </joint>
  <joint name="joint_3" type="continuous">
    <parent link="half_arm_1_link"/><child link="half_arm_2_link"/>
    <origin xyz="0 -0.21038 -0.006375" rpy="-1.5708 0 0"/><axis xyz="0 0 1"/>
    <limit effort="39" velocity="1.39"/>
  </joint>
  <joint name="joint_4" type="revolute">
    <parent link="half_arm_2_link"/><child link="forearm_link"/>
    <origin xyz="0 0.006375 -0.21038" rpy="1.5708 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.66" upper="2.66" effort="39" velocity="1.39"/>
  </joint>
  <joint name="joint_5" type="continuous">
    <parent link="forearm_link"/><child link="spherical_wrist_1_link"/>
    <origin xyz="0 -0.20843 -0.006375" rpy="-1.5708 0 0"/><axis xyz="0 0 1"/>
    <limit effort="39" velocity="1.39"/>
  </joint>
  <joint name="joint_6" type="revolute">
    <parent link="spherical_wrist_1_link"/><child link="spherical_wrist_2_link"/>
    <origin xyz="0 0.00017505 -0.10593" rpy="1.5708 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.23" upper="2.23" effort="39" velocity="1.39"/>
  </joint>
  <joint name="joint_7" type="continuous">
    <parent link="spherical_wrist_2_link"/><child link="bracelet_link"/>
    <origin xyz="0 -0.10593 -0.00017505" rpy="-1.5708 0 0"/><axis xyz="0 0 1"/>
    <limit effort="39" velocity="1.39"/>
  </joint>
  <link name="end_effector_link"/>
  <joint name="end_effector" type="fixed">
    <parent link="bracelet_link"/><child link="end_effector_link"/>
    <origin xyz="0 0 -0.061525" rpy="3.14159265358979 0 0"/>
  </joint>
</robot>
