<?xml version="1.0"?>
<robot name="sink-faucet">
  <link name="base">
    <inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <visual><geometry><mesh filename="meshes/sink-faucet.obj"/></geometry><material name="base-colour"><color rgba="0.7 0.7 0.75 1"/></material></visual>
    <collision><origin xyz="0 0 0.125"/><geometry><box size="0.06 0.06 0.25"/></geometry></collision>
  </link>
</robot>
