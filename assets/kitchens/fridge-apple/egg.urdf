<?xml version="1.0"?>
<robot name="egg">
  <link name="base">
    <inertial><mass value="0.2"/><inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0002"/></inertial>
    <visual><geometry><mesh filename="meshes/egg.obj"/></geometry><material name="base-colour"><color rgba="0.95 0.92 0.85 1"/></material></visual>
    <collision><origin xyz="0 0 0"/><geometry><sphere radius="0.025"/></geometry></collision>
  </link>
</robot>
