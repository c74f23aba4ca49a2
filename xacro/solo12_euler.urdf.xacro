<?xml version="1.0"?>
<!--
  Solo-12 of example-robot-data (solo_description/robots/solo12.urdf, included unchanged) on the same base of
  six one-coordinate joints as anymal_euler.urdf.xacro: x, y, z (m), then z-y-x Euler angles yaw, pitch, roll
  (rad), through five massless links, so nq = nv = 18.  Joints FL_, FR_, HL_, HR_ (HAA, HFE, KFE); feet
  FL_FOOT, FR_FOOT, HL_FOOT, HR_FOOT.
-->
<robot name="solo12_euler" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:include filename="$(find example-robot-data)/robots/solo_description/robots/solo12.urdf"/>

  <xacro:include filename="$(dirname)/euler_base.xacro"/>
  <xacro:euler_base root="base_link"/>
</robot>
