<?xml version="1.0"?>
<robot name="fork">
  <link name="base">
    <inertial><mass value="0.2"/><inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0002"/></inertial>
    <visual><geometry><mesh filename="meshes/fork.obj"/></geometry><material name="base-colour"><color rgba="0.75 0.75 0.8 1"/></material></visual>
    <collision><origin xyz="0 0 0"/><geometry><box size="0.18 0.03 0.02"/></geometry></collision>
  </link>
</robot>
