<?xml version="1.0"?>
<!--
  One rig leg on a fixed mount, from the rig paper's D-H table (hexapod_compliance.locomotion.kinematics):
  root joint about the body's x axis (theta1, abduction), hip about y (theta2: thigh angle below
  the forward axis), knee about y (theta3: interior angle between thigh and shank; the joint frame
  is turned by -pi so that the shank direction is theta2 + theta3 - pi). L2 = 0.103 m,
  L3 = 0.141 m, limits of Table 1, a semi-round foot of radius 0.015 m at the end of the shank.
  Joint positions equal the paper's angles, so the URDF and the Python kinematics agree.
-->
<robot name="hexapod_compliance_leg">
  <link name="base_link">
    <inertial>
      <mass value="0.5"/>
      <inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="leg_root" type="revolute">
    <parent link="base_link"/>
    <child link="leg_coxa"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.610865" upper="0.785398" effort="10.0" velocity="3.0"/>
  </joint>

  <link name="leg_coxa">
    <inertial>
      <mass value="0.05"/>
      <inertia ixx="1e-5" iyy="1e-5" izz="1e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="leg_hip" type="revolute">
    <parent link="leg_coxa"/>
    <child link="leg_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="1.291544" upper="2.932153" effort="10.0" velocity="3.0"/>
  </joint>

  <link name="leg_thigh">
    <inertial>
      <origin xyz="0.0515 0 0" rpy="0 0 0"/>
      <mass value="0.15"/>
      <inertia ixx="2e-5" iyy="1.4e-4" izz="1.4e-4" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.0515 0 0" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.01" length="0.103"/></geometry>
    </visual>
  </link>

  <joint name="leg_knee" type="revolute">
    <parent link="leg_thigh"/>
    <child link="leg_shank"/>
    <origin xyz="0.103 0 0" rpy="0 -3.141593 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.855211" upper="2.583087" effort="10.0" velocity="3.0"/>
  </joint>

  <link name="leg_shank">
    <inertial>
      <origin xyz="0.0705 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="1e-5" iyy="1.7e-4" izz="1.7e-4" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.0705 0 0" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.008" length="0.141"/></geometry>
    </visual>
  </link>

  <joint name="leg_foot_joint" type="fixed">
    <parent link="leg_shank"/>
    <child link="leg_foot"/>
    <origin xyz="0.141 0 0" rpy="0 0 0"/>
  </joint>

  <link name="leg_foot">
    <inertial>
      <mass value="0.02"/>
      <inertia ixx="2e-6" iyy="2e-6" izz="2e-6" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual><geometry><sphere radius="0.015"/></geometry></visual>
    <collision><geometry><sphere radius="0.015"/></geometry></collision>
  </link>
</robot>
