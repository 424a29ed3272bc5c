<?xml version="1.0"?>
<!--
  D2M2 stand-in: a 5-DOF direct-drive serial arm for the reproduction of
  Liu, Moreira, Poignet (BioRob 2012). LIRMM's calibrated D2M2 parameters are
  unpublished; every number below is an assumption, explained next to it and in
  ../../README.md.

  Conventions (REP-103): SI units, world x forward, y left, z up.
  Chain: world -(fixed)- base_link -j1(z)- link1 -j2(y)- link2 -j3(y)- link3
         -j4(y)- link4 -j5(x)- link5 -(fixed)- tool_tip
  At q = 0 the arm is stretched horizontally along +x and the tool points
  straight down; the tool_tip frame's +z is the tool axis pointing out of the
  tool (so at q = 0, tool +z = world -z).

  Direct drive: no gear ratio, so no reflected rotor inertia (no armature here),
  and low viscous friction (damping, N·m·s/rad) with zero Coulomb friction.
  Masses: aluminium-like links plus the motor carried at their distal end.
  Inertias: solid box / cylinder formulas with the link mass, about the COM:
    box L(x) w(y) h(z): ixx = m(w²+h²)/12, iyy = m(L²+h²)/12, izz = m(L²+w²)/12
    cylinder r, length L along z: ixx = iyy = m(3r²+L²)/12, izz = m r²/2
-->
<robot name="d2m2">

  <!-- Root link: the fixed world frame. -->
  <link name="world"/>

  <!-- Base plate bolted to the table; fixed, so its inertia never enters the dynamics.
       Cylinder r = 0.10 m, height 0.05 m, 5 kg. -->
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.025" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="1.354e-2" iyy="1.354e-2" izz="2.5e-2" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="world_to_base" type="fixed">
    <parent link="world"/>
    <child link="base_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <!-- j1: base yaw about world z, on top of the 0.05 m base plate.
       Limits +-2.8 rad (cable wrap), 30 N·m peak direct-drive torque, 4 rad/s.
       Damping 0.05 N·m·s/rad: largest motor, largest bearing. -->
  <joint name="j1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8" upper="2.8" effort="30.0" velocity="4.0"/>
    <dynamics damping="0.05" friction="0"/>
  </joint>

  <!-- link1: yaw column, cylinder r = 0.045 m, length 0.20 m along z,
       1.8 kg (aluminium tube + shoulder motor stator), COM at mid-height. -->
  <link name="link1">
    <inertial>
      <origin xyz="0 0 0.10" rpy="0 0 0"/>
      <mass value="1.8"/>
      <inertia ixx="6.911e-3" iyy="6.911e-3" izz="1.823e-3" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <!-- j2: shoulder pitch about y, 0.20 m above j1 (0.25 m above the world origin).
       Positive angle pitches the arm down (right-hand rule about +y).
       Limits -2.0..1.2 rad, 40 N·m (carries the whole arm against gravity), 4 rad/s. -->
  <joint name="j2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0.20" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="1.2" effort="40.0" velocity="4.0"/>
    <dynamics damping="0.05" friction="0"/>
  </joint>

  <!-- link2: upper arm, box 0.30 x 0.06 x 0.04 m along x, 1.2 kg
       (aluminium profile + elbow motor), COM at mid-length. -->
  <link name="link2">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="5.2e-4" iyy="9.16e-3" izz="9.36e-3" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <!-- j3: elbow pitch about y at the end of the 0.30 m upper arm.
       Limits +-2.6 rad, 20 N·m, 4 rad/s, damping 0.03 N·m·s/rad. -->
  <joint name="j3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.30 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" effort="20.0" velocity="4.0"/>
    <dynamics damping="0.03" friction="0"/>
  </joint>

  <!-- link3: forearm, box 0.30 x 0.05 x 0.03 m along x, 0.8 kg
       (aluminium profile + wrist motor), COM at mid-length. -->
  <link name="link3">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="2.267e-4" iyy="6.06e-3" izz="6.167e-3" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <!-- j4: wrist pitch about y at the end of the 0.30 m forearm (tilts the tool in x-z).
       Limits +-2.2 rad, 6 N·m, 6 rad/s, damping 0.02 N·m·s/rad. -->
  <joint name="j4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.30 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.2" upper="2.2" effort="6.0" velocity="6.0"/>
    <dynamics damping="0.02" friction="0"/>
  </joint>

  <!-- link4: wrist body hanging 0.05 m below j4, cylinder r = 0.025 m, length 0.05 m,
       0.35 kg (housing + j5 motor), COM at mid-length. -->
  <link name="link4">
    <inertial>
      <origin xyz="0 0 -0.025" rpy="0 0 0"/>
      <mass value="0.35"/>
      <inertia ixx="1.276e-4" iyy="1.276e-4" izz="1.094e-4" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <!-- j5: wrist second axis about x, 0.05 m below j4 (tilts the tool in y-z).
       With j4 it steers the tool-axis direction (2 DOF) while j1-j3 place the tip.
       Limits +-1.6 rad, 3 N·m, 6 rad/s, damping 0.01 N·m·s/rad (smallest motor). -->
  <joint name="j5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0 0 -0.05" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.6" upper="1.6" effort="3.0" velocity="6.0"/>
    <dynamics damping="0.01" friction="0"/>
  </joint>

  <!-- link5: tool holder + 6-axis force sensor + instrument shaft, cylinder r = 0.015 m,
       length 0.15 m pointing down from j5, 0.25 kg, COM at mid-length. -->
  <link name="link5">
    <inertial>
      <origin xyz="0 0 -0.075" rpy="0 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="4.828e-4" iyy="4.828e-4" izz="2.813e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <!-- tool_tip: massless frame at the instrument tip, 0.15 m below j5. Rotated by pi
       about x so its +z is the tool axis pointing out of the tool (x stays forward). -->
  <joint name="tool_tip_joint" type="fixed">
    <parent link="link5"/>
    <child link="tool_tip"/>
    <origin xyz="0 0 -0.15" rpy="3.141592653589793 0 0"/>
  </joint>

  <link name="tool_tip"/>

</robot>
