<?xml version="1.0"?>
<!--
  ANYmal B of example-robot-data (anymal_b_simple_description, included unchanged: its links, inertias,
  joint limits and meshes) on a base of six one-coordinate joints instead of a free-flyer: the base's
  position x, y, z (m, world axes) and its orientation as z-y-x Euler angles yaw, pitch, roll (rad,
  R = Rz(yaw) Ry(pitch) Rx(roll)), through five massless links.  So q = (x, y, z, yaw, pitch, roll,
  LF_HAA, LF_HFE, LF_KFE, RF_..., LH_..., RH_...) and v = dq/dt (nq = nv = 18), the base's rates being
  Euler rates: TOWR's parametrisation of a floating base.  It is singular only at pitch = +-pi/2, far
  from a jump.  (A free-flyer root with a unit quaternion, nq = nv + 1, is not yet supported by the
  transcription.)  The feet are the frames LF_FOOT, RF_FOOT, LH_FOOT, RH_FOOT, the centres of spheres of
  radius 0.031 m.
-->
<robot name="anymal_euler" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:include filename="$(find example-robot-data)/robots/anymal_b_simple_description/robots/anymal.urdf"/>

  <xacro:include filename="$(dirname)/euler_base.xacro"/>
  <xacro:euler_base root="base"/>
</robot>
