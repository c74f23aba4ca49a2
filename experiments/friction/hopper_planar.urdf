<?xml version="1.0"?>
<!-- A planar hopper (x-z plane): a body (2 kg) free in x and z, a leg on a hip joint (revolute about y,
     motor-driven) with a prismatic knee (motor-driven; its coordinate is the foot's offset along the leg,
     negative below the hip).  The foot is the lower leg's origin.  For experiments/friction/hopper_forward.yaml. -->
<robot name="hopper_planar">
  <link name="world"/>
  <link name="slider">
    <inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
  </link>
  <joint name="x" type="prismatic">
    <parent link="world"/><child link="slider"/><axis xyz="1 0 0"/>
    <limit lower="-10" upper="10" effort="0" velocity="100"/>
  </joint>
  <link name="body">
    <inertial><mass value="2.0"/><inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>
  </link>
  <joint name="z" type="prismatic">
    <parent link="slider"/><child link="body"/><axis xyz="0 0 1"/>
    <limit lower="-10" upper="10" effort="0" velocity="100"/>
  </joint>
  <link name="thigh">
    <inertial><mass value="0.1"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <joint name="hip" type="revolute">
    <parent link="body"/><child link="thigh"/><axis xyz="0 1 0"/>
    <limit lower="-1.2" upper="1.2" effort="40" velocity="30"/>
  </joint>
  <link name="shank">
    <inertial><mass value="0.3"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <joint name="knee" type="prismatic">
    <parent link="thigh"/><child link="shank"/><axis xyz="0 0 1"/>
    <limit lower="-0.45" upper="-0.15" effort="200" velocity="20"/>
  </joint>
  <link name="foot"/>
  <joint name="foot_joint" type="fixed"><parent link="shank"/><child link="foot"/></joint>
</robot>
