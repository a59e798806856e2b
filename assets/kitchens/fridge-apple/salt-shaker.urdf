<?xml version="1.0"?>
<robot name="salt-shaker">
  <link name="base">
    <inertial><mass value="0.2"/><inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0002"/></inertial>
    <visual><geometry><mesh filename="meshes/salt-shaker.obj"/></geometry><material name="base-colour"><color rgba="0.95 0.95 0.95 1"/></material></visual>
    <collision><origin xyz="0 0 0"/><geometry><cylinder radius="0.02" length="0.1"/></geometry></collision>
  </link>
</robot>
