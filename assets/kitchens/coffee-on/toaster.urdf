<?xml version="1.0"?>
<robot name="toaster">
  <link name="base">
    <inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <visual><geometry><mesh filename="meshes/toaster.obj"/></geometry><material name="base-colour"><color rgba="0.7 0.2 0.2 1"/></material></visual>
    <collision><origin xyz="0 0 0.1"/><geometry><box size="0.28 0.18 0.2"/></geometry></collision>
  </link>
</robot>
