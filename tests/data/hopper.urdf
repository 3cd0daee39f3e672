<?xml version="1.0"?>
<!--
  A one-legged hopper for the drawing tests (tests/test_figures.py, tests/test_viz.py): a
  10 kg body on a planar base (body_x, body_z prismatic), a revolute hip (axis 0 -1 0, foot
  forward positive) carrying a sleeve, and a prismatic leg (axis 0 0 -1: positive lengthens
  it) 0.3 m below the hip whose rod ends in the foot 0.4 m further down: the hip-to-foot
  length is 0.7 m + q_leg. A spring on the leg (rest 0); motors on the hip (labelled) and
  on the leg (no label: its name is its legend text).
-->
<robot name="hopper" xmlns:hybridkit="https://github.com/hybridkit/hybridkit/urdf">
  <link name="world"/>
  <link name="slider"/>
  <link name="body">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="10"/>
      <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>
    </inertial>
  </link>
  <link name="sleeve">
    <inertial>
      <origin xyz="0 0 -0.15"/>
      <mass value="1"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <link name="rod">
    <inertial>
      <origin xyz="0 0 -0.2"/>
      <mass value="0.5"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.0005"/>
    </inertial>
  </link>
  <link name="foot"/>

  <joint name="body_x" type="prismatic">
    <parent link="world"/>
    <child link="slider"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1000" upper="1000" effort="0" velocity="100"/>
  </joint>
  <joint name="body_z" type="prismatic">
    <parent link="slider"/>
    <child link="body"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1000" upper="1000" effort="0" velocity="100"/>
  </joint>
  <joint name="hip" type="revolute">
    <parent link="body"/>
    <child link="sleeve"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.1416" upper="3.1416" effort="100" velocity="50"/>
  </joint>
  <joint name="leg" type="prismatic">
    <parent link="sleeve"/>
    <child link="rod"/>
    <origin xyz="0 0 -0.3"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.2" upper="0.2" effort="500" velocity="10"/>
  </joint>
  <joint name="foot_joint" type="fixed">
    <parent link="rod"/>
    <child link="foot"/>
    <origin xyz="0 0 -0.4"/>
  </joint>

  <hybridkit:spring name="leg_spring" stiffness="4000" rest="0">
    <hybridkit:term joint="leg" coefficient="1"/>
  </hybridkit:spring>
  <hybridkit:motor name="hip_motor" effort="100" label="hip torque (N m)">
    <hybridkit:term joint="hip" coefficient="1"/>
  </hybridkit:motor>
  <hybridkit:motor name="leg_motor" effort="500">
    <hybridkit:term joint="leg" coefficient="1"/>
  </hybridkit:motor>
</robot>
