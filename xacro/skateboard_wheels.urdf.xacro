<?xml version="1.0"?>
<!--
  The skateboard of skateboard.urdf.xacro (included unchanged: the paper's model, its arguments and ranges)
  with its wheels as bodies: two wheel sets (front and back, each the pair on one axle), each a solid
  cylinder of mass m_w and radius r turning on its axle, so that they carry mass and inertia and roll
  (issue 25: a contact with a radius on a wheel's centre frame, `radius` in the schedule's points).

  q = (x, y, phi, theta, wheel_back, wheel_front): the paper's four, then the wheels' angles (rad, about -y
  like phi).  The frames front_wheel and back_wheel are the wheels' centres, on the wheel links (they turn
  with the wheels); the axle frames front_axle and back_axle are the same points on the board.  m_w (kg) is added to the board's
  m_b: a board of m_b + 2 m_w.
-->
<robot name="skateboard_wheels" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="m_w" default="0.1"/>      <!-- mass of one wheel set (two wheels on one axle, kg) -->

  <xacro:include filename="$(dirname)/skateboard.urdf.xacro"/>

  <ollie:ranges xmlns:ollie="https://github.com/ollie-mb/xacro-ranges">
    <ollie:range arg="m_w" gt="0" unit="kg"/>
  </ollie:ranges>

  <xacro:property name="m_w" value="$(arg m_w)"/>
  <!-- a solid cylinder about its axle; the other axes get the same value (the motion is planar) -->
  <xacro:property name="I_w" value="${m_w*r**2/2}"/>

  <xacro:macro name="wheel_set" params="name px">
    <joint name="wheel_${name}" type="revolute">
      <parent link="board"/><child link="${name}_wheel"/>
      <origin xyz="${px} 0 ${-axle_drop}"/>
      <axis xyz="0 -1 0"/>
      <limit lower="-10000" upper="10000" effort="0" velocity="10000"/>
    </joint>
    <link name="${name}_wheel">
      <inertial>
        <origin xyz="0 0 0"/>
        <mass value="${m_w}"/>
        <inertia ixx="${I_w}" ixy="0" ixz="0" iyy="${I_w}" iyz="0" izz="${I_w}"/>
      </inertial>
    </link>
  </xacro:macro>
  <xacro:wheel_set name="front" px="${L/2}"/>
  <xacro:wheel_set name="back" px="${-L/2}"/>
</robot>
