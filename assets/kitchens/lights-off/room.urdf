<?xml version="1.0"?>
<robot name="room">
  <link name="base">
    <inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <visual><geometry><mesh filename="meshes/room.obj"/></geometry><material name="base-colour"><color rgba="0.9 0.88 0.84 1"/></material></visual>
    <collision><origin xyz="4.75 3.25 -0.05"/><geometry><box size="9.7 6.7 0.1"/></geometry></collision>
    <collision><origin xyz="4.75 -0.05 1.25"/><geometry><box size="9.7 0.1 2.5"/></geometry></collision>
    <collision><origin xyz="9.55 3.25 1.25"/><geometry><box size="0.1 6.7 2.5"/></geometry></collision>
    <collision><origin xyz="4.75 6.55 1.25"/><geometry><box size="9.7 0.1 2.5"/></geometry></collision>
    <collision><origin xyz="-0.05 3.25 1.25"/><geometry><box size="0.1 6.7 2.5"/></geometry></collision>
  </link>
</robot>
