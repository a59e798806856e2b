<?xml version="1.0"?>
<robot name="room">
  <link name="base">
    <inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <visual><geometry><mesh filename="meshes/room.obj"/></geometry><material name="base-colour"><color rgba="0.9 0.88 0.84 1"/></material></visual>
    <collision><origin xyz="1.625 5.5 -0.05"/><geometry><box size="3.45 11.2 0.1"/></geometry></collision>
    <collision><origin xyz="1.625 -0.05 1.25"/><geometry><box size="3.45 0.1 2.5"/></geometry></collision>
    <collision><origin xyz="3.3 5.5 1.25"/><geometry><box size="0.1 11.2 2.5"/></geometry></collision>
    <collision><origin xyz="1.625 11.05 1.25"/><geometry><box size="3.45 0.1 2.5"/></geometry></collision>
    <collision><origin xyz="-0.05 5.5 1.25"/><geometry><box size="0.1 11.2 2.5"/></geometry></collision>
  </link>
</robot>
