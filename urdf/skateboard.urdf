<?xml version="1.0" ?>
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
<robot name="skateboard">
  <!-- sphere drawn at the point mass (m) -->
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
  <material name="deck_red">
    <color rgba="0.80 0.16 0.10 1"/>
  </material>
  <material name="truck_grey">
    <color rgba="0.55 0.57 0.60 1"/>
  </material>
  <material name="wheel_cream">
    <color rgba="0.97 0.89 0.55 1"/>
  </material>
  <material name="pole_black">
    <color rgba="0.12 0.12 0.12 1"/>
  </material>
  <material name="rider_blue">
    <color rgba="0.13 0.40 0.85 1"/>
  </material>
  <!-- Planar base: three joints through massless links, so q = (x, y, phi, theta). -->
  <link name="world"/>
  <link name="slider_x"/>
  <link name="slider_y"/>
  <joint name="x" type="prismatic">
    <parent link="world"/>
    <child link="slider_x"/>
    <axis xyz="1 0 0"/>
    <limit effort="0" lower="-100" upper="100" velocity="100"/>
  </joint>
  <joint name="y" type="prismatic">
    <parent link="slider_x"/>
    <child link="slider_y"/>
    <axis xyz="0 0 1"/>
    <limit effort="0" lower="-100" upper="100" velocity="100"/>
  </joint>
  <joint name="phi" type="revolute">
    <parent link="slider_y"/>
    <child link="board"/>
    <axis xyz="0 -1 0"/>
    <limit effort="0" lower="-6.2832" upper="6.2832" velocity="100"/>
  </joint>
  <!-- The board: origin at its CoM, x toward the nose. -->
  <link name="board">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.018375" ixy="0" ixz="0" iyy="0.28016666666666673" iyz="0" izz="0.2985416666666667"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0"/>
      <geometry>
        <box size="0.5 0.21 0.012"/>
      </geometry>
      <material name="deck_red"/>
    </visual>
    <!-- kicked-up tail and nose drawn flat: the model's tips lie on the deck line -->
    <visual>
      <origin xyz="-0.33 0 0"/>
      <geometry>
        <box size="0.16 0.189 0.012"/>
      </geometry>
      <material name="deck_red"/>
    </visual>
    <visual>
      <origin xyz="0.33 0 0"/>
      <geometry>
        <box size="0.16 0.189 0.012"/>
      </geometry>
      <material name="deck_red"/>
    </visual>
    <!-- trucks -->
    <visual>
      <origin xyz="0.25 0 -0.036250000000000004"/>
      <geometry>
        <box size="0.05 0.08 0.07250000000000001"/>
      </geometry>
      <material name="truck_grey"/>
    </visual>
    <visual>
      <origin xyz="-0.25 0 -0.036250000000000004"/>
      <geometry>
        <box size="0.05 0.08 0.07250000000000001"/>
      </geometry>
      <material name="truck_grey"/>
    </visual>
    <visual>
      <origin rpy="1.5708 0 0" xyz="0.25 0 -0.07250000000000001"/>
      <geometry>
        <cylinder length="0.16999999999999998" radius="0.008"/>
      </geometry>
      <material name="truck_grey"/>
    </visual>
    <visual>
      <origin rpy="1.5708 0 0" xyz="-0.25 0 -0.07250000000000001"/>
      <geometry>
        <cylinder length="0.16999999999999998" radius="0.008"/>
      </geometry>
      <material name="truck_grey"/>
    </visual>
    <visual>
      <origin rpy="1.5708 0 0" xyz="0.25 0.08499999999999999 -0.07250000000000001"/>
      <geometry>
        <cylinder length="0.035" radius="0.0275"/>
      </geometry>
      <material name="wheel_cream"/>
    </visual>
    <visual>
      <origin rpy="1.5708 0 0" xyz="0.25 -0.08499999999999999 -0.07250000000000001"/>
      <geometry>
        <cylinder length="0.035" radius="0.0275"/>
      </geometry>
      <material name="wheel_cream"/>
    </visual>
    <visual>
      <origin rpy="1.5708 0 0" xyz="-0.25 0.08499999999999999 -0.07250000000000001"/>
      <geometry>
        <cylinder length="0.035" radius="0.0275"/>
      </geometry>
      <material name="wheel_cream"/>
    </visual>
    <visual>
      <origin rpy="1.5708 0 0" xyz="-0.25 -0.08499999999999999 -0.07250000000000001"/>
      <geometry>
        <cylinder length="0.035" radius="0.0275"/>
      </geometry>
      <material name="wheel_cream"/>
    </visual>
  </link>
  <!-- Contact points on the board (board frame; MODEL.md's table) -->
  <link name="front_axle"/>
  <link name="back_axle"/>
  <link name="tail_tip"/>
  <link name="nose_tip"/>
  <joint name="front_axle_joint" type="fixed">
    <parent link="board"/>
    <child link="front_axle"/>
    <origin xyz="0.25 0 -0.07250000000000001"/>
  </joint>
  <joint name="back_axle_joint" type="fixed">
    <parent link="board"/>
    <child link="back_axle"/>
    <origin xyz="-0.25 0 -0.07250000000000001"/>
  </joint>
  <joint name="tail_tip_joint" type="fixed">
    <parent link="board"/>
    <child link="tail_tip"/>
    <origin xyz="-0.41000000000000003 0 0"/>
  </joint>
  <joint name="nose_tip_joint" type="fixed">
    <parent link="board"/>
    <child link="nose_tip"/>
    <origin xyz="0.41000000000000003 0 0"/>
  </joint>
  <!-- The rider: a massless pole from the board CoM, driven by an ideal motor;
       the point mass sits at its end. theta is measured from board +x. -->
  <joint name="theta" type="revolute">
    <parent link="board"/>
    <child link="pole"/>
    <axis xyz="0 -1 0"/>
    <limit effort="10000" lower="0" upper="3.141592653589793" velocity="100"/>
  </joint>
  <link name="pole">
    <visual>
      <origin rpy="0 1.5708 0" xyz="0.425 0 0"/>
      <geometry>
        <cylinder length="0.85" radius="0.015"/>
      </geometry>
      <material name="pole_black"/>
    </visual>
  </link>
  <joint name="rider_joint" type="fixed">
    <parent link="pole"/>
    <child link="rider"/>
    <origin xyz="0.85 0 0"/>
  </joint>
  <link name="rider">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="65.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <geometry>
        <sphere radius="0.12"/>
      </geometry>
      <material name="rider_blue"/>
    </visual>
  </link>
</robot>
