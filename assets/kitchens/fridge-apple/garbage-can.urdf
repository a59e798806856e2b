<?xml version="1.0"?>
<robot name="garbage-can">
  <link name="base">
    <inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <visual><geometry><mesh filename="meshes/garbage-can.obj"/></geometry><material name="base-colour"><color rgba="0.3 0.35 0.3 1"/></material></visual>
    <collision><origin xyz="0 0 0.25"/><geometry><cylinder radius="0.18" length="0.5"/></geometry></collision>
  </link>
</robot>
