<?xml version="1.0"?>
<robot name="apple">
  <link name="base">
    <inertial><mass value="0.2"/><inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0002"/></inertial>
    <visual><geometry><mesh filename="meshes/apple.obj"/></geometry><material name="base-colour"><color rgba="0.85 0.1 0.1 1"/></material></visual>
    <collision><origin xyz="0 0 0"/><geometry><sphere radius="0.04"/></geometry></collision>
  </link>
</robot>
