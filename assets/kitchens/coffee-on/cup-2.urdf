<?xml version="1.0"?>
<robot name="cup-2">
  <link name="base">
    <inertial><mass value="0.2"/><inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0002"/></inertial>
    <visual><geometry><mesh filename="meshes/cup-2.obj"/></geometry><material name="base-colour"><color rgba="0.2 0.5 0.9 1"/></material></visual>
    <collision><origin xyz="0 0 0"/><geometry><cylinder radius="0.04" length="0.1"/></geometry></collision>
  </link>
</robot>
