<?xml version="1.0"?>
<!--
  Planar skateboard with a rider who jumps: a point-mass rider (the hip) with two legs to two feet that
  stand on the board, after Heinen, Brockie, ten Broek, van der Kruk & Moore, "Maximizing ollie height by
  optimizing control strategy and skateboard geometry using direct collocation", Sports Engineering 2024
  (their code: github.com/mechmotum/ollie-optimization; their Table of the base board below).

  Conventions (docs/model.md):
  - The motion is in the URDF x-z plane, x from tail to nose, z up; gravity -9.81 along z.
  - The board: joints "x", "z" (prismatic, world axes) and "phi" (revolute about -y: nose-up positive)
    through massless links; the board link's origin is its centre of mass, d_com below the deck line.
  - The rider: joints "rider_x", "rider_z" (prismatic, world axes) to the hip, a point mass m_h.
  - Each leg is a Cartesian actuator from the hip to its foot (the hip does not turn, so its axes are the
    world's): "<leg>_x" (prismatic along x: the foot's horizontal offset from the hip) and "<leg>_l"
    (prismatic along -z: the leg's length, hip to foot, vertically, as Heinen et al. measure it).  Their
    efforts are the leg's horizontal force and its vertical push (N, on the foot; the hip feels the
    opposite).  The foot is a mass m_f, 1 kg (a foot is 1.4 % of the body, Dempster; Heinen et al.'s are
    massless): lighter feet make the re-simulation of a sliding foot stiff (experiments/rider/README.md).
  - Frames the schedule uses: "deck" (the deck line's middle, board axes: the front foot's plane, normal
    +z), "tail_surface" (the back pocket, turned by the tail angle: the tail's top is its x-y plane, the
    back foot's), "tail_tip", "nose_tip", "front_axle", "back_axle" (the axles: the wheels touch r_w below),
    "ollie_point" (the middle of the wheels' ground-contact points with the board level: Heinen's ollie
    height), "back_foot", "front_foot", "hip".

  Lengths in m, masses in kg.  The board's mass follows its geometry as far as the wheelbase goes: the deck
  (m_deck, its pitch inertia I_deck about its own centre of mass) and two truck assemblies of m_truck each
  (truck, axle and wheel pair, at the axles) make Heinen et al.'s base board at l_wb = 0.444 m (2.3773 kg,
  0.12196 kg m^2 about its centre of mass, d_com below the deck line: their segment model), and moving the
  trucks moves their mass: at l_wb = 0.35 m the pitch inertia is 0.1035 kg m^2 (theirs: 0.104).  The deck's
  own centre of mass sits where it keeps the board's at the origin.
-->
<robot name="skateboard_rider" xmlns:xacro="http://www.ros.org/wiki/xacro">

  <xacro:arg name="m_h" default="78.0"/>      <!-- the rider's mass at the hip (kg): 80 kg less the feet -->
  <xacro:arg name="m_f" default="1.0"/>       <!-- one foot's mass (kg) -->
  <xacro:arg name="l_wb" default="0.444"/>    <!-- wheelbase, axle to axle (m) -->
  <xacro:arg name="l_f" default="0.57"/>      <!-- flat deck, pocket to pocket (m) -->
  <xacro:arg name="l_t" default="0.13"/>      <!-- tail (and nose) length from its pocket (m) -->
  <xacro:arg name="tail_angle" default="0.3490658503988659"/>  <!-- kick of tail and nose (rad, 20 deg) -->
  <xacro:arg name="d_tr" default="0.053"/>    <!-- truck height, axle to deck line (m) -->
  <xacro:arg name="r_w" default="0.0245"/>    <!-- wheel radius (m) -->
  <xacro:arg name="m_deck" default="1.3881"/>  <!-- the deck's mass (kg): Heinen et al.'s 2.3773 kg less the trucks -->
  <xacro:arg name="I_deck" default="0.0707283"/> <!-- the deck's pitch inertia about its own CoM (kg m^2) -->
  <xacro:arg name="m_truck" default="0.4946"/> <!-- one truck assembly: truck 0.2847, axle 0.0813, wheels 0.1286 kg -->
  <xacro:arg name="d_com" default="0.01474"/> <!-- the board's CoM below the deck line (m) -->
  <!-- Appearance only -->
  <xacro:arg name="deck_width" default="0.21"/>
  <xacro:arg name="rider_radius" default="0.12"/>

  <ollie:ranges xmlns:ollie="https://github.com/ollie-mb/xacro-ranges">
    <ollie:range arg="m_h" gt="0" unit="kg"/>
    <ollie:range arg="m_f" gt="0" unit="kg"/>
    <ollie:range arg="l_wb" gt="0" unit="m"/>
    <ollie:range arg="l_f" gt="0" unit="m"/>
    <ollie:range arg="l_t" gt="0" unit="m"/>
    <ollie:range arg="tail_angle" ge="0" lt="1.5707963267948966" unit="rad"/>
    <ollie:range arg="d_tr" gt="0" unit="m"/>
    <ollie:range arg="r_w" gt="0" unit="m"/>
    <ollie:range arg="m_deck" gt="0" unit="kg"/>
    <ollie:range arg="I_deck" gt="0" unit="kg m^2"/>
    <ollie:range arg="m_truck" ge="0" unit="kg"/>
    <ollie:range arg="d_com" ge="0" unit="m"/>
    <ollie:range arg="deck_width" gt="0" unit="m"/>
    <ollie:range arg="rider_radius" gt="0" unit="m"/>
  </ollie:ranges>

  <xacro:property name="m_h" value="$(arg m_h)"/>
  <xacro:property name="m_f" value="$(arg m_f)"/>
  <xacro:property name="l_wb" value="$(arg l_wb)"/>
  <xacro:property name="l_f" value="$(arg l_f)"/>
  <xacro:property name="l_t" value="$(arg l_t)"/>
  <xacro:property name="ta" value="$(arg tail_angle)"/>
  <xacro:property name="d_tr" value="$(arg d_tr)"/>
  <xacro:property name="r_w" value="$(arg r_w)"/>
  <xacro:property name="m_deck" value="$(arg m_deck)"/>
  <xacro:property name="I_deck" value="$(arg I_deck)"/>
  <xacro:property name="m_truck" value="$(arg m_truck)"/>
  <xacro:property name="z_truck" value="${d_com - d_tr}"/>  <!-- the trucks' mass at the axles' height -->
  <xacro:property name="z_deck" value="${-2*m_truck*(d_com - d_tr)/m_deck}"/>  <!-- keeps the CoM at the origin -->
  <xacro:property name="d_com" value="$(arg d_com)"/>
  <xacro:property name="deck_width" value="$(arg deck_width)"/>
  <xacro:property name="rider_radius" value="$(arg rider_radius)"/>
  <xacro:property name="thick" value="0.012"/>
  <xacro:property name="I_roll" value="${m_deck*deck_width**2/12}"/>
  <xacro:property name="ct" value="${cos(ta)}"/>
  <xacro:property name="st" value="${sin(ta)}"/>

  <material name="deck_red"><color rgba="0.80 0.16 0.10 1"/></material>
  <material name="truck_grey"><color rgba="0.55 0.57 0.60 1"/></material>
  <material name="wheel_cream"><color rgba="0.97 0.89 0.55 1"/></material>
  <material name="rider_blue"><color rgba="0.13 0.40 0.85 1"/></material>
  <material name="foot_black"><color rgba="0.12 0.12 0.12 1"/></material>

  <link name="world"/>

  <!-- the board -->
  <link name="slider_x"/>
  <link name="slider_z"/>
  <joint name="x" type="prismatic">
    <parent link="world"/><child link="slider_x"/><axis xyz="1 0 0"/>
    <limit lower="-100" upper="100" effort="0" velocity="100"/>
  </joint>
  <joint name="z" type="prismatic">
    <parent link="slider_x"/><child link="slider_z"/><axis xyz="0 0 1"/>
    <limit lower="-100" upper="100" effort="0" velocity="100"/>
  </joint>
  <joint name="phi" type="revolute">
    <parent link="slider_z"/><child link="board"/><axis xyz="0 -1 0"/>
    <limit lower="-6.2832" upper="6.2832" effort="0" velocity="100"/>
  </joint>
  <link name="board">
    <inertial>
      <origin xyz="0 0 ${z_deck}"/>
      <mass value="${m_deck}"/>
      <inertia ixx="${I_roll}" ixy="0" ixz="0" iyy="${I_deck}" iyz="0" izz="${I_deck + I_roll}"/>
    </inertial>
    <visual>
      <origin xyz="0 0 ${d_com - thick/2}"/>
      <geometry><box size="${l_f} ${deck_width} ${thick}"/></geometry>
      <material name="deck_red"/>
    </visual>
    <visual>
      <origin xyz="${-(l_f/2 + l_t*ct/2)} 0 ${d_com + l_t*st/2 - thick/2}" rpy="0 ${ta} 0"/>
      <geometry><box size="${l_t} ${deck_width*0.95} ${thick}"/></geometry>
      <material name="deck_red"/>
    </visual>
    <visual>
      <origin xyz="${l_f/2 + l_t*ct/2} 0 ${d_com + l_t*st/2 - thick/2}" rpy="0 ${-ta} 0"/>
      <geometry><box size="${l_t} ${deck_width*0.95} ${thick}"/></geometry>
      <material name="deck_red"/>
    </visual>
    <xacro:macro name="truck" params="px">
      <visual>
        <origin xyz="${px} 0 ${d_com - d_tr/2}"/>
        <geometry><box size="0.04 0.07 ${d_tr}"/></geometry>
        <material name="truck_grey"/>
      </visual>
      <visual>
        <origin xyz="${px} 0.075 ${d_com - d_tr}" rpy="1.5708 0 0"/>
        <geometry><cylinder radius="${r_w}" length="0.031"/></geometry>
        <material name="wheel_cream"/>
      </visual>
      <visual>
        <origin xyz="${px} -0.075 ${d_com - d_tr}" rpy="1.5708 0 0"/>
        <geometry><cylinder radius="${r_w}" length="0.031"/></geometry>
        <material name="wheel_cream"/>
      </visual>
    </xacro:macro>
    <xacro:truck px="${l_wb/2}"/>
    <xacro:truck px="${-l_wb/2}"/>
  </link>

  <xacro:macro name="board_frame" params="name xyz rpy:='0 0 0'">
    <link name="${name}"/>
    <joint name="${name}_joint" type="fixed">
      <parent link="board"/><child link="${name}"/><origin xyz="${xyz}" rpy="${rpy}"/>
    </joint>
  </xacro:macro>
  <xacro:board_frame name="deck" xyz="0 0 ${d_com}"/>
  <xacro:board_frame name="tail_surface" xyz="${-l_f/2} 0 ${d_com}" rpy="0 ${ta} 0"/>
  <xacro:board_frame name="tail_tip" xyz="${-(l_f/2 + l_t*ct)} 0 ${d_com + l_t*st}"/>
  <xacro:board_frame name="nose_tip" xyz="${l_f/2 + l_t*ct} 0 ${d_com + l_t*st}"/>
  <xacro:board_frame name="front_axle" xyz="${l_wb/2} 0 ${d_com - d_tr}"/>
  <xacro:board_frame name="back_axle" xyz="${-l_wb/2} 0 ${d_com - d_tr}"/>
  <xacro:board_frame name="ollie_point" xyz="0 0 ${d_com - d_tr - r_w}"/>
  <!-- the truck assemblies' mass, at the axles (point masses: their own inertia is in I_deck's budget) -->
  <xacro:macro name="truck_mass" params="name px">
    <link name="${name}_truck">
      <inertial>
        <origin xyz="0 0 0"/>
        <mass value="${m_truck}"/>
        <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
      </inertial>
    </link>
    <joint name="${name}_truck_joint" type="fixed">
      <parent link="board"/><child link="${name}_truck"/><origin xyz="${px} 0 ${z_truck}"/>
    </joint>
  </xacro:macro>
  <xacro:truck_mass name="front" px="${l_wb/2}"/>
  <xacro:truck_mass name="back" px="${-l_wb/2}"/>

  <!-- the rider -->
  <link name="rider_slider"/>
  <joint name="rider_x" type="prismatic">
    <parent link="world"/><child link="rider_slider"/><axis xyz="1 0 0"/>
    <limit lower="-100" upper="100" effort="0" velocity="100"/>
  </joint>
  <joint name="rider_z" type="prismatic">
    <parent link="rider_slider"/><child link="hip"/><axis xyz="0 0 1"/>
    <limit lower="-100" upper="100" effort="0" velocity="100"/>
  </joint>
  <link name="hip">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="${m_h}"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <geometry><sphere radius="${rider_radius}"/></geometry>
      <material name="rider_blue"/>
    </visual>
  </link>

  <xacro:macro name="leg" params="name">
    <link name="${name}_leg"/>
    <joint name="${name}_leg_x" type="prismatic">
      <parent link="hip"/><child link="${name}_leg"/><axis xyz="1 0 0"/>
      <limit lower="-2" upper="2" effort="10000" velocity="100"/>
    </joint>
    <joint name="${name}_leg_l" type="prismatic">
      <parent link="${name}_leg"/><child link="${name}_foot"/><axis xyz="0 0 -1"/>
      <limit lower="0" upper="2" effort="10000" velocity="100"/>
    </joint>
    <link name="${name}_foot">
      <inertial>
        <origin xyz="0 0 0"/>
        <mass value="${m_f}"/>
        <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/>
      </inertial>
      <visual>
        <origin xyz="0 0 0.02"/>
        <geometry><box size="0.26 0.10 0.04"/></geometry>
        <material name="foot_black"/>
      </visual>
      <visual>
        <origin xyz="0 0 0.25"/>
        <geometry><cylinder radius="0.04" length="0.42"/></geometry>
        <material name="rider_blue"/>
      </visual>
    </link>
  </xacro:macro>
  <xacro:leg name="back"/>
  <xacro:leg name="front"/>
</robot>
