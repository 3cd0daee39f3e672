<?xml version="1.0"?>
<!--
  A body on a stiff leg spring: the regression robot of missed events (issue 15). A 20 kg body
  on a planar base (x, z) carries a prismatic leg (axis down, 10 kN/m spring, rest 0) ending in
  a 1 kg foot 0.5 m below the body at rest. In flight with zero horizontal speed the body and
  the foot move along z only: the centre of mass falls ballistically and the leg oscillates
  at w = sqrt(k / mu), mu = m_body m_foot / (m_body + m_foot) (tests/test_event_location.py).
-->
<robot name="spring_foot" xmlns:hybridkit="https://github.com/hybridkit/hybridkit/urdf">
  <link name="world"/>
  <link name="slider"/>
  <link name="body">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="20"/>
      <inertia ixx="0.2" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.2"/>
    </inertial>
  </link>
  <link name="foot">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
    </inertial>
  </link>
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
  <joint name="leg" type="prismatic">
    <parent link="body"/>
    <child link="foot"/>
    <origin xyz="0 0 -0.5"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.4" upper="0.4" effort="0" velocity="100"/>
  </joint>
  <hybridkit:spring name="leg_spring" stiffness="10000" rest="0">
    <hybridkit:term joint="leg" coefficient="1"/>
  </hybridkit:spring>
</robot>
