<?xml version="1.0"?>
<robot name="coffee-machine">
  <link name="base">
    <inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <visual><geometry><mesh filename="meshes/coffee-machine.obj"/></geometry><material name="base-colour"><color rgba="0.15 0.15 0.15 1"/></material></visual>
    <collision><origin xyz="0 0 0.175"/><geometry><box size="0.25 0.25 0.35"/></geometry></collision>
  </link>
</robot>
