<?xml version="1.0"?>
<robot name="island">
  <link name="base">
    <inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <visual><geometry><mesh filename="meshes/island.obj"/></geometry><material name="base-colour"><color rgba="0.78 0.74 0.66 1"/></material></visual>
    <collision><origin xyz="0 0 0.45"/><geometry><box size="1.6 0.8 0.9"/></geometry></collision>
  </link>
</robot>
