<?xml version="1.0"?>
<robot name="table">
  <link name="base">
    <inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <visual><geometry><mesh filename="meshes/table.obj"/></geometry><material name="base-colour"><color rgba="0.55 0.38 0.22 1"/></material></visual>
    <collision><origin xyz="0 0 0.73"/><geometry><box size="1.2 0.8 0.04"/></geometry></collision>
    <collision><origin xyz="-0.55 -0.35 0.355"/><geometry><box size="0.05 0.05 0.71"/></geometry></collision>
    <collision><origin xyz="-0.55 0.35 0.355"/><geometry><box size="0.05 0.05 0.71"/></geometry></collision>
    <collision><origin xyz="0.55 -0.35 0.355"/><geometry><box size="0.05 0.05 0.71"/></geometry></collision>
    <collision><origin xyz="0.55 0.35 0.355"/><geometry><box size="0.05 0.05 0.71"/></geometry></collision>
  </link>
</robot>
