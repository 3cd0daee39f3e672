<?xml version="1.0"?>
<!--
  A five-link planar walker with a torso, in RABBIT's parameters (C. Chevallereau et al.,
  "RABBIT: a testbed for advanced control theory", IEEE Control Systems Magazine 23(5), 2003,
  Table 1): torso 12 kg, 0.625 m, its centre of mass 0.2 m above the hip, 1.33 kg m^2; thigh
  6.8 kg, 0.4 m, centre of mass 0.163 m below the hip, 0.47 kg m^2; shank 3.2 kg, 0.4 m,
  centre of mass 0.128 m below the knee, 0.2 kg m^2 (inertias about the centres of mass);
  point feet; 32 kg in all. Four 150 N m motors: each hip between the torso and its thigh,
  each knee.

  Conventions as in kneed_walker.urdf (ROS REP 103: z up, x forward, SI units): the hip
  position is two prismatic joints (hip_x, hip_z) on a massless hip link that does not turn;
  torso is the torso's angle from the upward vertical about +y (axis 0 1 0: positive leans it
  forward); hip_i is thigh i's angle from the downward vertical about -y (positive puts the
  knee forward of the hip), so the angle between torso and thigh, which a hip motor drives, is
  hip_i + torso; knee_i is the shank's angle relative to its thigh, 0 straight, negative
  flexed, with its stop at 0 (no hyperextension).
-->
<robot name="five_link_walker" xmlns:hybridkit="https://github.com/hybridkit/hybridkit/urdf">

  <link name="world"/>
  <link name="hip_slider"/>
  <link name="hip"/>

  <link name="torso_link">
    <inertial>
      <origin xyz="0 0 0.2"/>
      <mass value="12"/>
      <inertia ixx="1.33" ixy="0" ixz="0" iyy="1.33" iyz="0" izz="1.33"/>
    </inertial>
  </link>
  <link name="head"/>

  <joint name="hip_x" type="prismatic">
    <parent link="world"/>
    <child link="hip_slider"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1000" upper="1000" effort="0" velocity="100"/>
  </joint>
  <joint name="hip_z" type="prismatic">
    <parent link="hip_slider"/>
    <child link="hip"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1000" upper="1000" effort="0" velocity="100"/>
  </joint>
  <joint name="torso" type="revolute">
    <parent link="hip"/>
    <child link="torso_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14" upper="3.14" effort="0" velocity="100"/>
  </joint>
  <joint name="head_joint" type="fixed">
    <origin xyz="0 0 0.625"/>
    <parent link="torso_link"/>
    <child link="head"/>
  </joint>

  <link name="thigh_1">
    <inertial>
      <origin xyz="0 0 -0.163"/>
      <mass value="6.8"/>
      <inertia ixx="0.47" ixy="0" ixz="0" iyy="0.47" iyz="0" izz="0.47"/>
    </inertial>
  </link>
  <link name="shank_1">
    <inertial>
      <origin xyz="0 0 -0.128"/>
      <mass value="3.2"/>
      <inertia ixx="0.2" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.2"/>
    </inertial>
  </link>
  <link name="foot_1"/>
  <joint name="hip_1" type="revolute">
    <parent link="hip"/>
    <child link="thigh_1"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.14" upper="3.14" effort="0" velocity="100"/>
  </joint>
  <joint name="knee_1" type="revolute">
    <origin xyz="0 0 -0.4"/>
    <parent link="thigh_1"/>
    <child link="shank_1"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.5" upper="0" effort="0" velocity="100"/>
  </joint>
  <joint name="foot_1_joint" type="fixed">
    <origin xyz="0 0 -0.4"/>
    <parent link="shank_1"/>
    <child link="foot_1"/>
  </joint>

  <link name="thigh_2">
    <inertial>
      <origin xyz="0 0 -0.163"/>
      <mass value="6.8"/>
      <inertia ixx="0.47" ixy="0" ixz="0" iyy="0.47" iyz="0" izz="0.47"/>
    </inertial>
  </link>
  <link name="shank_2">
    <inertial>
      <origin xyz="0 0 -0.128"/>
      <mass value="3.2"/>
      <inertia ixx="0.2" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.2"/>
    </inertial>
  </link>
  <link name="foot_2"/>
  <joint name="hip_2" type="revolute">
    <parent link="hip"/>
    <child link="thigh_2"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.14" upper="3.14" effort="0" velocity="100"/>
  </joint>
  <joint name="knee_2" type="revolute">
    <origin xyz="0 0 -0.4"/>
    <parent link="thigh_2"/>
    <child link="shank_2"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.5" upper="0" effort="0" velocity="100"/>
  </joint>
  <joint name="foot_2_joint" type="fixed">
    <origin xyz="0 0 -0.4"/>
    <parent link="shank_2"/>
    <child link="foot_2"/>
  </joint>

  <hybridkit:motor name="hip_1_motor" effort="150" label="hip 1, torso to thigh 1 (hip_1 + torso)">
    <hybridkit:term joint="hip_1" coefficient="1"/>
    <hybridkit:term joint="torso" coefficient="1"/>
  </hybridkit:motor>
  <hybridkit:motor name="knee_1_motor" effort="150" label="knee 1 (knee_1)">
    <hybridkit:term joint="knee_1" coefficient="1"/>
  </hybridkit:motor>
  <hybridkit:motor name="hip_2_motor" effort="150" label="hip 2, torso to thigh 2 (hip_2 + torso)">
    <hybridkit:term joint="hip_2" coefficient="1"/>
    <hybridkit:term joint="torso" coefficient="1"/>
  </hybridkit:motor>
  <hybridkit:motor name="knee_2_motor" effort="150" label="knee 2 (knee_2)">
    <hybridkit:term joint="knee_2" coefficient="1"/>
  </hybridkit:motor>
</robot>
