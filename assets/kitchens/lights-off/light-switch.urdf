<?xml version="1.0"?>
<robot name="light-switch">
  <link name="base">
    <inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <visual><geometry><mesh filename="meshes/light-switch.obj"/></geometry><material name="base-colour"><color rgba="0.95 0.95 0.9 1"/></material></visual>
    <collision><origin xyz="0 0.01 0"/><geometry><box size="0.08 0.02 0.12"/></geometry></collision>
  </link>
</robot>
