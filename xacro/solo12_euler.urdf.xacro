<?xml version="1.0"?>
<!--
  Solo-12 of example-robot-data (solo_description/robots/solo12.urdf, included unchanged) on the same base of
  six one-coordinate joints as anymal_euler.urdf.xacro: x, y, z (m), then z-y-x Euler angles yaw, pitch, roll
  (rad), through five massless links, so nq = nv = 18.  Joints FL_, FR_, HL_, HR_ (HAA, HFE, KFE); feet
  FL_FOOT, FR_FOOT, HL_FOOT, HR_FOOT.
-->
<robot name="solo12_euler" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:include filename="$(find example-robot-data)/robots/solo_description/robots/solo12.urdf"/>

  <link name="world"/>
  <xacro:macro name="base_joint" params="name type axis parent child">
    <joint name="${name}" type="${type}">
      <parent link="${parent}"/><child link="${child}"/>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <axis xyz="${axis}"/>
      <limit lower="-100" upper="100" effort="0" velocity="1000"/>
    </joint>
  </xacro:macro>
  <link name="base_x"/>
  <link name="base_xy"/>
  <link name="base_xyz"/>
  <link name="base_yaw"/>
  <link name="base_pitch"/>
  <xacro:base_joint name="x" type="prismatic" axis="1 0 0" parent="world" child="base_x"/>
  <xacro:base_joint name="y" type="prismatic" axis="0 1 0" parent="base_x" child="base_xy"/>
  <xacro:base_joint name="z" type="prismatic" axis="0 0 1" parent="base_xy" child="base_xyz"/>
  <xacro:base_joint name="yaw" type="revolute" axis="0 0 1" parent="base_xyz" child="base_yaw"/>
  <xacro:base_joint name="pitch" type="revolute" axis="0 1 0" parent="base_yaw" child="base_pitch"/>
  <xacro:base_joint name="roll" type="revolute" axis="1 0 0" parent="base_pitch" child="base_link"/>
</robot>
