<?xml version="1.0"?>
<robot name="room">
  <link name="base">
    <inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <visual><geometry><mesh filename="meshes/room.obj"/></geometry><material name="base-colour"><color rgba="0.9 0.88 0.84 1"/></material></visual>
    <collision><origin xyz="3.5 2.75 -0.05"/><geometry><box size="7.2 5.7 0.1"/></geometry></collision>
    <collision><origin xyz="3.5 -0.05 1.25"/><geometry><box size="7.2 0.1 2.5"/></geometry></collision>
    <collision><origin xyz="7.05 2.75 1.25"/><geometry><box size="0.1 5.7 2.5"/></geometry></collision>
    <collision><origin xyz="3.5 5.55 1.25"/><geometry><box size="7.2 0.1 2.5"/></geometry></collision>
    <collision><origin xyz="-0.05 2.75 1.25"/><geometry><box size="0.1 5.7 2.5"/></geometry></collision>
  </link>
</robot>
