<?xml version="1.0"?>
<robot name="wall-shelf">
  <link name="base">
    <inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <visual><geometry><mesh filename="meshes/wall-shelf.obj"/></geometry><material name="base-colour"><color rgba="0.6 0.45 0.3 1"/></material></visual>
    <collision><origin xyz="0 0.15 -0.015"/><geometry><box size="0.9 0.3 0.03"/></geometry></collision>
  </link>
</robot>
