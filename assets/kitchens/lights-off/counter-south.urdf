<?xml version="1.0"?>
<robot name="counter-south">
  <link name="base">
    <inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <visual><geometry><mesh filename="meshes/counter-south.obj"/></geometry><material name="base-colour"><color rgba="0.82 0.78 0.7 1"/></material></visual>
    <collision><origin xyz="0 0 0.45"/><geometry><box size="2 0.6 0.9"/></geometry></collision>
  </link>
</robot>
