<?xml version="1.0"?>
<!--
  Planar skateboard with a point-mass rider on a motor-driven pole.

  Conventions (see README "The model"):
  - The motion is in the URDF x-z plane: URDF x = paper x (tail -> nose),
    URDF z = paper y (up). Gravity is Pinocchio's default, -9.81 along z.
  - q = (x, y, phi, theta): joints "x" (prismatic along x), "y" (prismatic
    along z), "phi" (revolute about -y: nose-up positive), "theta" (revolute
    about -y at the board CoM: the pole angle from the board's nose direction;
    pi/2 is upright). The three base links are massless.
  - The board's origin is its centre of mass; the named frames front_axle,
    back_axle, tail_tip and nose_tip are the contact points of the schedule.

  Every length is in metres, every mass in kilograms. Change the geometry by
  passing xacro arguments (ollie-mb model set m_r=55 ...) or by editing the
  defaults below, then regenerate urdf/skateboard.urdf with `ollie-mb model`.
-->
<robot name="skateboard" xmlns:xacro="http://www.ros.org/wiki/xacro">

  <!-- Table 1 of the paper -->
  <xacro:arg name="m_r" default="65.0"/>     <!-- rider mass (kg) -->
  <xacro:arg name="m_b" default="5.0"/>      <!-- board mass (kg) -->
  <xacro:arg name="L" default="0.50"/>       <!-- wheelbase, axle to axle (m) -->
  <xacro:arg name="w" default="0.16"/>       <!-- tail / nose length beyond the axle (m) -->
  <xacro:arg name="H" default="0.85"/>       <!-- pole length, pivot to rider (m) -->
  <xacro:arg name="d" default="0.10"/>       <!-- board CoM height when resting flat (m) -->
  <xacro:arg name="r" default="0.0275"/>     <!-- wheel radius (m) -->
  <!-- Appearance only: no effect on the dynamics -->
  <xacro:arg name="deck_width" default="0.21"/>   <!-- (m) -->
  <xacro:arg name="rider_radius" default="0.12"/> <!-- sphere drawn at the point mass (m) -->

  <!-- The arguments' ranges: ollie-mb refuses a value outside them (exit 2) before using the model.
       xacro passes this element through; URDF readers ignore it. -->
  <ollie:ranges xmlns:ollie="https://github.com/ollie-mb/xacro-ranges">
    <ollie:range arg="m_r" gt="0" unit="kg"/>
    <ollie:range arg="m_b" gt="0" unit="kg"/>
    <ollie:range arg="L" gt="0" unit="m"/>
    <ollie:range arg="w" ge="0" unit="m"/>
    <ollie:range arg="H" gt="0" unit="m"/>
    <ollie:range arg="d" gt="0" unit="m"/>
    <ollie:range arg="r" gt="0" unit="m"/>
    <ollie:range arg="deck_width" gt="0" unit="m"/>
    <ollie:range arg="rider_radius" gt="0" unit="m"/>
  </ollie:ranges>

  <xacro:property name="m_r" value="$(arg m_r)"/>
  <xacro:property name="m_b" value="$(arg m_b)"/>
  <xacro:property name="L" value="$(arg L)"/>
  <xacro:property name="w" value="$(arg w)"/>
  <xacro:property name="H" value="$(arg H)"/>
  <xacro:property name="d" value="$(arg d)"/>
  <xacro:property name="r" value="$(arg r)"/>
  <xacro:property name="deck_width" value="$(arg deck_width)"/>
  <xacro:property name="rider_radius" value="$(arg rider_radius)"/>

  <xacro:property name="deck_length" value="${L + 2*w}"/>
  <xacro:property name="deck_thickness" value="0.012"/>
  <!-- Thin rod of the deck's full length about its CoM (MODEL.md) -->
  <xacro:property name="I_b" value="${m_b*deck_length**2/12}"/>
  <xacro:property name="I_roll" value="${m_b*deck_width**2/12}"/>
  <xacro:property name="axle_drop" value="${d - r}"/>
  <xacro:property name="track" value="${deck_width/2 - 0.02}"/>

  <material name="deck_red"><color rgba="0.80 0.16 0.10 1"/></material>
  <material name="truck_grey"><color rgba="0.55 0.57 0.60 1"/></material>
  <material name="wheel_cream"><color rgba="0.97 0.89 0.55 1"/></material>
  <material name="pole_black"><color rgba="0.12 0.12 0.12 1"/></material>
  <material name="rider_blue"><color rgba="0.13 0.40 0.85 1"/></material>

  <!-- Planar base: three joints through massless links, so q = (x, y, phi, theta). -->
  <link name="world"/>
  <link name="slider_x"/>
  <link name="slider_y"/>

  <joint name="x" type="prismatic">
    <parent link="world"/>
    <child link="slider_x"/>
    <axis xyz="1 0 0"/>
    <limit lower="-100" upper="100" effort="0" velocity="100"/>
  </joint>
  <joint name="y" type="prismatic">
    <parent link="slider_x"/>
    <child link="slider_y"/>
    <axis xyz="0 0 1"/>
    <limit lower="-100" upper="100" effort="0" velocity="100"/>
  </joint>
  <joint name="phi" type="revolute">
    <parent link="slider_y"/>
    <child link="board"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-6.2832" upper="6.2832" effort="0" velocity="100"/>
  </joint>

  <!-- The board: origin at its CoM, x toward the nose. -->
  <link name="board">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="${m_b}"/>
      <inertia ixx="${I_roll}" ixy="0" ixz="0" iyy="${I_b}" iyz="0" izz="${I_b + I_roll}"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0"/>
      <geometry><box size="${L} ${deck_width} ${deck_thickness}"/></geometry>
      <material name="deck_red"/>
    </visual>
    <!-- kicked-up tail and nose drawn flat: the model's tips lie on the deck line -->
    <visual>
      <origin xyz="${-(L/2 + w/2)} 0 0"/>
      <geometry><box size="${w} ${deck_width*0.9} ${deck_thickness}"/></geometry>
      <material name="deck_red"/>
    </visual>
    <visual>
      <origin xyz="${L/2 + w/2} 0 0"/>
      <geometry><box size="${w} ${deck_width*0.9} ${deck_thickness}"/></geometry>
      <material name="deck_red"/>
    </visual>
    <!-- trucks -->
    <visual>
      <origin xyz="${L/2} 0 ${-axle_drop/2}"/>
      <geometry><box size="0.05 0.08 ${axle_drop}"/></geometry>
      <material name="truck_grey"/>
    </visual>
    <visual>
      <origin xyz="${-L/2} 0 ${-axle_drop/2}"/>
      <geometry><box size="0.05 0.08 ${axle_drop}"/></geometry>
      <material name="truck_grey"/>
    </visual>
    <visual>
      <origin xyz="${L/2} 0 ${-axle_drop}" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.008" length="${2*track}"/></geometry>
      <material name="truck_grey"/>
    </visual>
    <visual>
      <origin xyz="${-L/2} 0 ${-axle_drop}" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.008" length="${2*track}"/></geometry>
      <material name="truck_grey"/>
    </visual>
    <!-- four wheels: cylinders about the y axis -->
    <xacro:macro name="wheel" params="px py">
      <visual>
        <origin xyz="${px} ${py} ${-axle_drop}" rpy="1.5708 0 0"/>
        <geometry><cylinder radius="${r}" length="0.035"/></geometry>
        <material name="wheel_cream"/>
      </visual>
    </xacro:macro>
    <xacro:wheel px="${L/2}" py="${track}"/>
    <xacro:wheel px="${L/2}" py="${-track}"/>
    <xacro:wheel px="${-L/2}" py="${track}"/>
    <xacro:wheel px="${-L/2}" py="${-track}"/>
  </link>

  <!-- Contact points on the board (board frame; MODEL.md's table) -->
  <link name="front_axle"/>
  <link name="back_axle"/>
  <link name="tail_tip"/>
  <link name="nose_tip"/>
  <joint name="front_axle_joint" type="fixed">
    <parent link="board"/><child link="front_axle"/>
    <origin xyz="${L/2} 0 ${-axle_drop}"/>
  </joint>
  <joint name="back_axle_joint" type="fixed">
    <parent link="board"/><child link="back_axle"/>
    <origin xyz="${-L/2} 0 ${-axle_drop}"/>
  </joint>
  <joint name="tail_tip_joint" type="fixed">
    <parent link="board"/><child link="tail_tip"/>
    <origin xyz="${-(L/2 + w)} 0 0"/>
  </joint>
  <joint name="nose_tip_joint" type="fixed">
    <parent link="board"/><child link="nose_tip"/>
    <origin xyz="${L/2 + w} 0 0"/>
  </joint>

  <!-- The rider: a massless pole from the board CoM, driven by an ideal motor;
       the point mass sits at its end. theta is measured from board +x. -->
  <joint name="theta" type="revolute">
    <parent link="board"/>
    <child link="pole"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="3.141592653589793" effort="10000" velocity="100"/>
  </joint>
  <link name="pole">
    <visual>
      <origin xyz="${H/2} 0 0" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.015" length="${H}"/></geometry>
      <material name="pole_black"/>
    </visual>
  </link>
  <joint name="rider_joint" type="fixed">
    <parent link="pole"/>
    <child link="rider"/>
    <origin xyz="${H} 0 0"/>
  </joint>
  <link name="rider">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="${m_r}"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <geometry><sphere radius="${rider_radius}"/></geometry>
      <material name="rider_blue"/>
    </visual>
  </link>
</robot>
