<?xml version="1.0"?>
<!-- kitchen_sim mobile base: a 0.2 m radius footprint, a camera mast, and a camera at 1.2 m.
     The origin is on the floor at the centre of the footprint; x is forward. The base hovers 5 mm
     so that the floor never counts as a collision. -->
<robot name="kitchen_sim_robot">
  <link name="base">
    <inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <visual><origin xyz="0 0 0.155"/><geometry><cylinder radius="0.2" length="0.3"/></geometry>
      <material name="body"><color rgba="0.2 0.45 0.75 1"/></material></visual>
    <visual><origin xyz="0.14 0 0.31"/><geometry><box size="0.08 0.12 0.02"/></geometry>
      <material name="nose"><color rgba="0.95 0.75 0.1 1"/></material></visual>
    <visual><origin xyz="0 0 0.755"/><geometry><cylinder radius="0.03" length="0.89"/></geometry>
      <material name="mast"><color rgba="0.3 0.3 0.3 1"/></material></visual>
    <visual><origin xyz="0.02 0 1.2"/><geometry><box size="0.06 0.1 0.06"/></geometry>
      <material name="camera"><color rgba="0.1 0.1 0.1 1"/></material></visual>
    <collision><origin xyz="0 0 0.155"/><geometry><cylinder radius="0.2" length="0.3"/></geometry></collision>
    <collision><origin xyz="0 0 0.755"/><geometry><cylinder radius="0.03" length="0.89"/></geometry></collision>
    <collision><origin xyz="0 0 1.2"/><geometry><sphere radius="0.04"/></geometry></collision>
  </link>
</robot>
