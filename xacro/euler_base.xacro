<?xml version="1.0"?>
<!--
  A floating base of six one-coordinate joints for a model whose root link is `root`: the base's position
  x, y, z (m, world axes), then z-y-x Euler angles yaw, pitch, roll (rad, R = Rz(yaw) Ry(pitch) Rx(roll)),
  through five massless links from a link `world`: TOWR's parametrisation of a floating base, singular only at
  pitch = +-pi/2, so nq = nv.  Included by anymal_euler.urdf.xacro and solo12_euler.urdf.xacro, which call
  <xacro:euler_base root="..."/> after including their robot.
-->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="euler_base_joint" params="name type axis parent child">
    <joint name="${name}" type="${type}">
      <parent link="${parent}"/><child link="${child}"/>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <axis xyz="${axis}"/>
      <limit lower="-100" upper="100" effort="0" velocity="1000"/>
    </joint>
  </xacro:macro>

  <xacro:macro name="euler_base" params="root">
    <link name="world"/>
    <link name="base_x"/>
    <link name="base_xy"/>
    <link name="base_xyz"/>
    <link name="base_yaw"/>
    <link name="base_pitch"/>
    <xacro:euler_base_joint name="x" type="prismatic" axis="1 0 0" parent="world" child="base_x"/>
    <xacro:euler_base_joint name="y" type="prismatic" axis="0 1 0" parent="base_x" child="base_xy"/>
    <xacro:euler_base_joint name="z" type="prismatic" axis="0 0 1" parent="base_xy" child="base_xyz"/>
    <xacro:euler_base_joint name="yaw" type="revolute" axis="0 0 1" parent="base_xyz" child="base_yaw"/>
    <xacro:euler_base_joint name="pitch" type="revolute" axis="0 1 0" parent="base_yaw" child="base_pitch"/>
    <xacro:euler_base_joint name="roll" type="revolute" axis="1 0 0" parent="base_pitch" child="${root}"/>
  </xacro:macro>
</robot>
