<?xml version="1.0"?>
<!--
  OpenMaster console arm: PiPER joints 1-6 plus the 2-DoF direct-drive wrist module.

  One file for both console arms. Left/right differences (wrist joint signs, motor IDs, gravity
  scale factors) live in config/, never in copied URDFs.

  Source of every number: reference hardware-protocols.md section 2.3 (joint origins, axes,
  limits, link inertials; all inertial rpy = 0) and section 2.4 (link6 -> link_1dof).
  Units: m, rad, kg, kg*m^2, N*m, rad/s.

  Chain (8 moving joints, parent -> child):
    dummy_link -(fixed base_to_dummy)-> base_link
    base_link -joint1-> link1 -joint2-> link2 -joint3-> link3 -joint4-> link4 -joint5-> link5
      -joint6-> link6 -(fixed link6_to_link_1dof)-> link_1dof
      -link_1dof_2dof_joint (q7, axis -1 0 0)-> link_1dof_2dof
      -link_2dof_joint (q8, axis 0 1 0)-> link_2dof
    link_2dof -gear_1_joint-> link_gear_1, link_2dof -gear_2_joint-> link_gear_2
  The two grasp gear joints are declared revolute so the file describes the mechanism; the
  OpenMaster loader locks them at 0 (ChainOptions::locked_joints = {gear_1_joint, gear_2_joint}),
  which folds both gears into link_2dof.

  Module mass: the wrist inertials sum to 0.202998 kg; the assembled module was weighed at 207 g.
  The loader scales the module links (link_1dof, link_1dof_2dof, link_2dof, link_gear_1,
  link_gear_2) by ChainOptions::mass_scale (config default 1.0; 207/203 = 1.0197 to use the
  weighed mass). This file keeps the tabulated values.

  Tool point T (the handle point): a fixed frame in link_2dof at xyz = (0, 0.072154, 0), rpy = 0.
  It lies on the q8 axis (the link_2dof y axis through its origin) at the point closest to the q7
  axis (which passes 1.702 mm away, at y = 0.072154, z = -0.001702 in link_2dof at q = 0), i.e.
  the wrist gimbal centre. Turning the wrist therefore moves T by at most 1.7 mm, so wrist
  rotation barely leaks into commanded translation. It is not a URDF link (so the chain stays a
  single path); it is configured as X_tip_tool in the model config (default above).

  Geometry: primitive visual shapes only, for display; there is no collision geometry. MuJoCo
  discards visuals when it loads this file (discardvisual), so the MuJoCo model is pure dynamics.
-->
<robot name="openmaster_console_arm">

  <mujoco>
    <compiler angle="radian" fusestatic="false" discardvisual="true" inertiafromgeom="false"
              balanceinertia="false" strippath="true"/>
  </mujoco>

  <material name="grey"><color rgba="0.6 0.6 0.62 1"/></material>
  <material name="dark"><color rgba="0.2 0.2 0.22 1"/></material>
  <material name="blue"><color rgba="0.25 0.4 0.8 1"/></material>

  <!-- Root without inertia (the base inertia lives in base_link). -->
  <link name="dummy_link"/>

  <joint name="base_to_dummy" type="fixed">
    <parent link="dummy_link"/>
    <child link="base_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <link name="base_link">
    <inertial>
      <origin xyz="-0.004736 2.57e-5 0.041452" rpy="0 0 0"/>
      <mass value="1.02"/>
      <inertia ixx="0.00267433" ixy="-7.3e-7" ixz="-0.00017389" iyy="0.00282612" iyz="4e-7" izz="0.00089624"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0575" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.115"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0.123" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.618" upper="2.618" effort="100" velocity="5"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0.0001215 0.0001046 -0.0043860" rpy="0 0 0"/>
      <mass value="0.71"/>
      <inertia ixx="0.00048916" ixy="-3.6e-7" ixz="-2.24e-6" iyy="0.00040472" iyz="-2.42e-6" izz="0.00043982"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.07"/></geometry>
      <material name="dark"/>
    </visual>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0" rpy="1.5708 -0.1359 -3.1416"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="3.14" effort="100" velocity="5"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.198666 -0.010927 0.001421" rpy="0 0 0"/>
      <mass value="1.17"/>
      <inertia ixx="0.00116918" ixy="-0.00180037" ixz="0.00025146" iyy="0.06785384" iyz="-4.55e-6" izz="0.06774489"/>
    </inertial>
    <visual>
      <origin xyz="0.1425 0 0" rpy="0 0 0"/>
      <geometry><box size="0.285 0.05 0.05"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.28503 0 0" rpy="0 0 -1.7939"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967" upper="0" effort="100" velocity="5"/>
  </joint>

  <link name="link3">
    <inertial>
      <origin xyz="-0.020274 -0.133915 -0.000459" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.01361711" ixy="0.00165794" ixz="-4.8e-7" iyy="0.00045024" iyz="-4.5e-7" izz="0.01380322"/>
    </inertial>
    <visual>
      <origin xyz="-0.011 -0.125 0" rpy="0 0 0"/>
      <geometry><box size="0.04 0.25 0.04"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="-0.021984 -0.25075 0" rpy="1.5708 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.745" upper="1.745" effort="100" velocity="5"/>
  </joint>

  <link name="link4">
    <inertial>
      <origin xyz="-9.666e-5 0.000876 -0.004969" rpy="0 0 0"/>
      <mass value="0.38"/>
      <inertia ixx="0.00018501" ixy="5.4e-7" ixz="1.2e-6" iyy="0.00018965" iyz="-8.41e-6" izz="0.00015484"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.05"/></geometry>
      <material name="dark"/>
    </visual>
  </link>

  <joint name="joint5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0 0 0" rpy="-1.5708 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.22" upper="1.22" effort="100" velocity="5"/>
  </joint>

  <link name="link5">
    <inertial>
      <origin xyz="-4.106e-5 -0.056649 -0.003721" rpy="0 0 0"/>
      <mass value="0.383"/>
      <inertia ixx="0.00166169" ixy="6e-8" ixz="-7e-8" iyy="0.0001851" iyz="1.026e-5" izz="0.00164321"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.0455 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.028" length="0.091"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <joint name="joint6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="8.8259e-5 -0.091 0" rpy="1.5708 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0944" upper="2.0944" effort="100" velocity="3"/>
  </joint>

  <!-- Table value "~0" products of inertia are written as 0. -->
  <link name="link6">
    <inertial>
      <origin xyz="-8.826e-5 9.06e-6 -0.002" rpy="0 0 0"/>
      <mass value="0.007"/>
      <inertia ixx="5.73e-7" ixy="0" ixz="0" iyy="5.73e-7" iyz="0" izz="1.067e-6"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.005" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.01"/></geometry>
      <material name="dark"/>
    </visual>
  </link>

  <!-- Wrist module, turned 180 deg about link6 z (rotation Rz(pi), 10 mm along link6 +z). -->
  <joint name="link6_to_link_1dof" type="fixed">
    <parent link="link6"/>
    <child link="link_1dof"/>
    <origin xyz="-5.71791e-5 2.50444e-5 0.0099998" rpy="0 0 3.14159265"/>
  </joint>

  <link name="link_1dof">
    <inertial>
      <origin xyz="0.060619 0.000301 0.037996" rpy="0 0 0"/>
      <mass value="0.068677"/>
      <inertia ixx="9.1311e-5" ixy="3.37e-7" ixz="-5.4662e-5" iyy="1.78047e-4" iyz="6.12e-7" izz="1.10979e-4"/>
    </inertial>
    <visual>
      <origin xyz="0.045 0 0.005" rpy="0 0 0"/>
      <geometry><box size="0.09 0.03 0.01"/></geometry>
      <material name="blue"/>
    </visual>
    <visual>
      <origin xyz="0.085 0 0.05" rpy="0 0 0"/>
      <geometry><box size="0.01 0.03 0.09"/></geometry>
      <material name="blue"/>
    </visual>
  </link>

  <!-- q7: wrist roll motor (LK MF4005). -->
  <joint name="link_1dof_2dof_joint" type="revolute">
    <parent link="link_1dof"/>
    <child link="link_1dof_2dof"/>
    <origin xyz="0.084758 0.000154 0.093298" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-1.5708" upper="1.5708" effort="5" velocity="3"/>
    <dynamics damping="0.01" friction="0.01"/>
  </joint>

  <link name="link_1dof_2dof">
    <inertial>
      <origin xyz="-0.036597 -0.056690 0.001262" rpy="0 0 0"/>
      <mass value="0.079274"/>
      <inertia ixx="1.1471e-4" ixy="-5.126e-5" ixz="-1.44e-7" iyy="9.1651e-5" iyz="5.58e-7" izz="1.74044e-4"/>
    </inertial>
    <visual>
      <origin xyz="-0.042 0 0" rpy="0 0 0"/>
      <geometry><box size="0.084 0.02 0.02"/></geometry>
      <material name="blue"/>
    </visual>
    <visual>
      <origin xyz="-0.084 -0.036 0" rpy="0 0 0"/>
      <geometry><box size="0.02 0.072 0.02"/></geometry>
      <material name="blue"/>
    </visual>
  </link>

  <!-- q8: wrist yaw motor (LK MF4005). -->
  <joint name="link_2dof_joint" type="revolute">
    <parent link="link_1dof_2dof"/>
    <child link="link_2dof"/>
    <origin xyz="-0.084454 -0.072154 0.001702" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5708" upper="1.5708" effort="5" velocity="3"/>
    <dynamics damping="0.01" friction="0.01"/>
  </joint>

  <link name="link_2dof">
    <inertial>
      <origin xyz="-0.006523 0.044519 -0.000353" rpy="0 0 0"/>
      <mass value="0.050085"/>
      <inertia ixx="5.12e-5" ixy="1.5699e-5" ixz="-6.31e-7" iyy="5.7901e-5" iyz="3.0e-7" izz="8.7467e-5"/>
    </inertial>
    <visual>
      <origin xyz="-0.02 0.045 0" rpy="0 0 0"/>
      <geometry><box size="0.06 0.05 0.025"/></geometry>
      <material name="dark"/>
    </visual>
  </link>

  <!-- Grasp gears: declared, locked at 0 by the loader. -->
  <joint name="gear_1_joint" type="revolute">
    <parent link="link_2dof"/>
    <child link="link_gear_1"/>
    <origin xyz="-0.053913 0.065516 -0.011163" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-0.5236" upper="0.5236" effort="2" velocity="3"/>
  </joint>

  <link name="link_gear_1">
    <inertial>
      <origin xyz="0.010063 -0.020209 0.000565" rpy="0 0 0"/>
      <mass value="0.002480"/>
      <inertia ixx="7.31e-7" ixy="1.88e-7" ixz="-6e-9" iyy="2.14e-7" iyz="1.9e-8" izz="9.06e-7"/>
    </inertial>
    <visual>
      <origin xyz="0.01 -0.02 0" rpy="0 0 0"/>
      <geometry><box size="0.01 0.04 0.004"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <joint name="gear_2_joint" type="revolute">
    <parent link="link_2dof"/>
    <child link="link_gear_2"/>
    <origin xyz="-0.054149 0.065669 0.007325" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-0.5236" upper="0.5236" effort="2" velocity="3"/>
  </joint>

  <link name="link_gear_2">
    <inertial>
      <origin xyz="0.010372 -0.020072 -0.000025" rpy="0 0 0"/>
      <mass value="0.002482"/>
      <inertia ixx="7.26e-7" ixy="1.96e-7" ixz="1e-9" iyy="2.19e-7" iyz="-1e-9" izz="9.07e-7"/>
    </inertial>
    <visual>
      <origin xyz="0.01 -0.02 0" rpy="0 0 0"/>
      <geometry><box size="0.01 0.04 0.004"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

</robot>
