<?xml version="1.0"?>
<!--
  The passive compass-gait walker (Goswami, Espiau and Keramane 1996; Drake's
  examples/compass_gait): a point-mass hip (10 kg) and two straight legs of length 1 m, each
  a 5 kg point mass 0.5 m below the hip. No springs, no motors: it walks down a slope on
  gravity alone.

  Conventions as in kneed_biped.urdf (ROS REP 103: z up, x forward, SI units): the robot
  moves in the x-z plane, the hip position is two prismatic joints (hip_x, hip_z), and each
  leg's angle is measured from the downward vertical about -y (axis 0 -1 0), so a positive
  angle puts the foot forward of the hip. hip_1 is leg 1 (q1), hip_2 leg 2 (q2).

  Point masses have no rotational inertia; Pinocchio accepts zero inertia tensors (the mass
  matrix stays positive definite because each leg's mass sits off its joint axis).
-->
<robot name="compass_gait">

  <link name="world"/>
  <link name="hip_slider"/>

  <link name="hip">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="10"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>

  <link name="leg_1">
    <inertial>
      <origin xyz="0 0 -0.5"/>
      <mass value="5"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="foot_1"/>

  <link name="leg_2">
    <inertial>
      <origin xyz="0 0 -0.5"/>
      <mass value="5"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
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
    <child link="leg_1"/>
    <origin xyz="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.1416" upper="3.1416" effort="0" velocity="50"/>
  </joint>
  <joint name="foot_1_joint" type="fixed">
    <parent link="leg_1"/>
    <child link="foot_1"/>
    <origin xyz="0 0 -1"/>
  </joint>

  <joint name="hip_2" type="revolute">
    <parent link="hip"/>
    <child link="leg_2"/>
    <origin xyz="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.1416" upper="3.1416" effort="0" velocity="50"/>
  </joint>
  <joint name="foot_2_joint" type="fixed">
    <parent link="leg_2"/>
    <child link="foot_2"/>
    <origin xyz="0 0 -1"/>
  </joint>
</robot>
