<?xml version="1.0"?>
<!--
  The kneed biped of "Stable active running of a planar biped robot using Poincare map
  control" (Table 1): a point-mass hip and two legs, each a thigh and a shank with mass and
  inertia (centre of mass at mid-length), torsion springs parallel to three motors.

  Conventions (ROS REP 103): z up, x forward, SI units. The robot moves in the x-z plane; its
  revolute joints turn about -y (axis 0 -1 0) so that a positive angle puts the foot forward
  of the hip, as in the paper. The paper's y axis is this file's z axis.

  Joints: hip_x, hip_z (the hip's position, prismatic), hip_1/knee_1 (leg 1: q1, q2),
  hip_2/knee_2 (leg 2: q3, q4). Angles of thighs are absolute from the downward vertical
  (the base does not rotate); knee angles are relative to their thigh.

  The hybridkit:* elements annotate springs and motors; plain URDF parsers ignore them. Each
  acts on a linear combination sum_i c_i q_i of joint coordinates.
-->
<robot name="kneed_biped" xmlns:hybridkit="https://github.com/hybridkit/hybridkit/urdf">

  <link name="world"/>
  <link name="hip_slider"/>

  <link name="hip">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="50"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>

  <link name="thigh_1">
    <inertial>
      <origin xyz="0 0 -0.225"/>
      <mass value="8"/>
      <inertia ixx="0.135" ixy="0" ixz="0" iyy="0.135" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="shank_1">
    <inertial>
      <origin xyz="0 0 -0.25"/>
      <mass value="7"/>
      <inertia ixx="0.146" ixy="0" ixz="0" iyy="0.146" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="foot_1"/>

  <link name="thigh_2">
    <inertial>
      <origin xyz="0 0 -0.225"/>
      <mass value="8"/>
      <inertia ixx="0.135" ixy="0" ixz="0" iyy="0.135" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="shank_2">
    <inertial>
      <origin xyz="0 0 -0.25"/>
      <mass value="7"/>
      <inertia ixx="0.146" ixy="0" ixz="0" iyy="0.146" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="foot_2"/>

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

  <joint name="hip_1" type="revolute">
    <parent link="hip"/>
    <child link="thigh_1"/>
    <origin xyz="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.1416" upper="3.1416" effort="500" velocity="50"/>
  </joint>
  <joint name="knee_1" type="revolute">
    <parent link="thigh_1"/>
    <child link="shank_1"/>
    <origin xyz="0 0 -0.45"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.1416" upper="3.1416" effort="500" velocity="50"/>
  </joint>
  <joint name="foot_1_joint" type="fixed">
    <parent link="shank_1"/>
    <child link="foot_1"/>
    <origin xyz="0 0 -0.5"/>
  </joint>

  <joint name="hip_2" type="revolute">
    <parent link="hip"/>
    <child link="thigh_2"/>
    <origin xyz="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.1416" upper="3.1416" effort="500" velocity="50"/>
  </joint>
  <joint name="knee_2" type="revolute">
    <parent link="thigh_2"/>
    <child link="shank_2"/>
    <origin xyz="0 0 -0.45"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.1416" upper="3.1416" effort="500" velocity="50"/>
  </joint>
  <joint name="foot_2_joint" type="fixed">
    <parent link="shank_2"/>
    <child link="foot_2"/>
    <origin xyz="0 0 -0.5"/>
  </joint>

  <!-- Springs: torque -K (sum_i c_i q_i - rest) along the combination (N m/rad, rad).
       The knee stiffness here is a default; mode graphs schedule it per mode. -->
  <hybridkit:spring name="hip_spring" stiffness="200" rest="0">
    <hybridkit:term joint="hip_2" coefficient="1"/>
    <hybridkit:term joint="hip_1" coefficient="-1"/>
  </hybridkit:spring>
  <hybridkit:spring name="knee_1_spring" stiffness="1000" rest="-0.7853981633974483">
    <hybridkit:term joint="knee_1" coefficient="1"/>
  </hybridkit:spring>
  <hybridkit:spring name="knee_2_spring" stiffness="500" rest="-0.7853981633974483">
    <hybridkit:term joint="knee_2" coefficient="1"/>
  </hybridkit:spring>

  <!-- Motors: generalised force u * c_i on each joint coordinate q_i (N m); the label is
       the motor's legend text in figures (the paper's names). -->
  <hybridkit:motor name="hip_motor" effort="500" label="u1 hip (q3 - q1)">
    <hybridkit:term joint="hip_2" coefficient="1"/>
    <hybridkit:term joint="hip_1" coefficient="-1"/>
  </hybridkit:motor>
  <hybridkit:motor name="knee_1_motor" effort="500" label="u2 knee B (q2)">
    <hybridkit:term joint="knee_1" coefficient="1"/>
  </hybridkit:motor>
  <hybridkit:motor name="knee_2_motor" effort="500" label="u3 knee C (q4)">
    <hybridkit:term joint="knee_2" coefficient="1"/>
  </hybridkit:motor>
</robot>
