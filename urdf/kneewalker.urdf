<?xml version="1.0"?>
<!--
  kneewalker default body: a planar biped with knees and rolling circular feet.

  Average adult, total mass M = 75 kg, height H = 1.75 m.
  Segment data from Winter's anthropometric table (D. A. Winter, "Biomechanics
  and Motor Control of Human Movement", table 4.1, after Dempster):
    thigh:      mass 0.100 M = 7.50 kg, length 0.245 H = 0.429 m,
                COM 0.433 L = 0.186 m from the hip,
                radius of gyration about the COM 0.323 L -> I = 0.144 kg m^2
    leg + foot: mass 0.061 M = 4.575 kg, fractions taken on the knee-ankle
                length 0.246 H = 0.43 m: COM 0.606 x 0.43 = 0.261 m below
                the knee, gyration 0.416 x 0.43 -> I = 0.147 kg m^2;
                knee height 0.285 H = 0.499 m (knee to sole)
    HAT (head, arms, trunk): 0.678 M = 50.85 kg, a point mass at the hip.
  Hip height 0.530 H = 0.928 m (= thigh + knee height).
  Foot: a circular arc of radius R = 0.20 x leg length = 0.186 m
  (T. McGeer, "Passive walking with knees", 1990), its centre on the shank
  axis 0.313 m below the knee (R above the sole).

  Conventions (see the README): sagittal plane x-z, x forward, z up, every
  joint rotates about +y.  The chain runs foot A -> knee A -> hip -> knee B ->
  foot B; at all joint angles zero the walker stands with both legs straight
  and together.  Each foot is a collision cylinder whose origin is the foot
  arc centre, whose axis is along y and whose radius is R: the rolling-foot
  constraint is read from it.  Leg A is blue, leg B orange.
-->
<robot name="kneewalker">
  <material name="leg_a"><color rgba="0.12 0.38 0.85 1"/></material>
  <material name="leg_b"><color rgba="0.95 0.50 0.08 1"/></material>
  <material name="hat"><color rgba="0.25 0.25 0.25 1"/></material>

  <!-- Leg A shank with foot (root link).  Frame at the knee, shank along -z. -->
  <link name="shank_a">
    <inertial>
      <origin xyz="0 0 -0.261" rpy="0 0 0"/>
      <mass value="4.575"/>
      <inertia ixx="0.147" ixy="0" ixz="0" iyy="0.147" iyz="0" izz="0.002"/>
    </inertial>
    <visual>
      <origin xyz="0 0.06 -0.1565" rpy="0 0 0"/>
      <geometry><box size="0.05 0.04 0.313"/></geometry>
      <material name="leg_a"/>
    </visual>
    <visual>
      <origin xyz="0 0.06 -0.313" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.186" length="0.03"/></geometry>
      <material name="leg_a"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.313" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.186" length="0.05"/></geometry>
    </collision>
  </link>

  <!-- Leg A thigh.  Frame at the knee, thigh along +z up to the hip. -->
  <link name="thigh_a">
    <inertial>
      <origin xyz="0 0 0.243" rpy="0 0 0"/>
      <mass value="7.5"/>
      <inertia ixx="0.144" ixy="0" ixz="0" iyy="0.144" iyz="0" izz="0.004"/>
    </inertial>
    <visual>
      <origin xyz="0 0.06 0.2145" rpy="0 0 0"/>
      <geometry><box size="0.07 0.04 0.429"/></geometry>
      <material name="leg_a"/>
    </visual>
  </link>

  <!-- HAT: point mass at the hip, rigidly on thigh A. -->
  <link name="hat">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="50.85"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
      <material name="hat"/>
    </visual>
  </link>

  <!-- Leg B thigh.  Frame at the hip, thigh along -z down to the knee. -->
  <link name="thigh_b">
    <inertial>
      <origin xyz="0 0 -0.186" rpy="0 0 0"/>
      <mass value="7.5"/>
      <inertia ixx="0.144" ixy="0" ixz="0" iyy="0.144" iyz="0" izz="0.004"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.06 -0.2145" rpy="0 0 0"/>
      <geometry><box size="0.07 0.04 0.429"/></geometry>
      <material name="leg_b"/>
    </visual>
  </link>

  <!-- Leg B shank with foot.  Frame at the knee, shank along -z. -->
  <link name="shank_b">
    <inertial>
      <origin xyz="0 0 -0.261" rpy="0 0 0"/>
      <mass value="4.575"/>
      <inertia ixx="0.147" ixy="0" ixz="0" iyy="0.147" iyz="0" izz="0.002"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.06 -0.1565" rpy="0 0 0"/>
      <geometry><box size="0.05 0.04 0.313"/></geometry>
      <material name="leg_b"/>
    </visual>
    <visual>
      <origin xyz="0 -0.06 -0.313" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.186" length="0.03"/></geometry>
      <material name="leg_b"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.313" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.186" length="0.05"/></geometry>
    </collision>
  </link>

  <!-- Relative joint angles, all about +y.  Knee flexion (human way) is
       -q for knee_a (chain runs upward) and +q for knee_b. -->
  <joint name="knee_a" type="revolute">
    <parent link="shank_a"/>
    <child link="thigh_a"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14159" upper="3.14159" effort="400" velocity="30"/>
  </joint>

  <joint name="hat_mount" type="fixed">
    <parent link="thigh_a"/>
    <child link="hat"/>
    <origin xyz="0 0 0.429" rpy="0 0 0"/>
  </joint>

  <joint name="hip" type="revolute">
    <parent link="thigh_a"/>
    <child link="thigh_b"/>
    <origin xyz="0 0 0.429" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14159" upper="3.14159" effort="400" velocity="30"/>
  </joint>

  <joint name="knee_b" type="revolute">
    <parent link="thigh_b"/>
    <child link="shank_b"/>
    <origin xyz="0 0 -0.429" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14159" upper="3.14159" effort="400" velocity="30"/>
  </joint>
</robot>
