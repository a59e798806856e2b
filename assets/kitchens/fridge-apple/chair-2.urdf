<?xml version="1.0"?>
<robot name="chair-2">
  <link name="base">
    <inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <visual><geometry><mesh filename="meshes/chair-2.obj"/></geometry><material name="base-colour"><color rgba="0.45 0.3 0.18 1"/></material></visual>
    <collision><origin xyz="0 0 0.45"/><geometry><box size="0.45 0.45 0.04"/></geometry></collision>
    <collision><origin xyz="0 -0.205 0.675"/><geometry><box size="0.45 0.04 0.45"/></geometry></collision>
    <collision><origin xyz="-0.185 -0.185 0.225"/><geometry><box size="0.04 0.04 0.45"/></geometry></collision>
    <collision><origin xyz="-0.185 0.185 0.225"/><geometry><box size="0.04 0.04 0.45"/></geometry></collision>
    <collision><origin xyz="0.185 -0.185 0.225"/><geometry><box size="0.04 0.04 0.45"/></geometry></collision>
    <collision><origin xyz="0.185 0.185 0.225"/><geometry><box size="0.04 0.04 0.45"/></geometry></collision>
  </link>
</robot>
