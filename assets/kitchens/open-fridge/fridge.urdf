<?xml version="1.0"?>
<robot name="fridge">
  <link name="base">
    <inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <visual><geometry><mesh filename="meshes/fridge.obj"/></geometry><material name="base-colour"><color rgba="0.92 0.92 0.95 1"/></material></visual>
    <collision><origin xyz="0 -0.33 0.9"/><geometry><box size="0.8 0.04 1.8"/></geometry></collision>
    <collision><origin xyz="-0.38 0.02 0.9"/><geometry><box size="0.04 0.66 1.8"/></geometry></collision>
    <collision><origin xyz="0.38 0.02 0.9"/><geometry><box size="0.04 0.66 1.8"/></geometry></collision>
    <collision><origin xyz="0 0.02 0.02"/><geometry><box size="0.72 0.66 0.04"/></geometry></collision>
    <collision><origin xyz="0 0.02 1.78"/><geometry><box size="0.72 0.66 0.04"/></geometry></collision>
    <collision><origin xyz="0 0 0.81"/><geometry><box size="0.72 0.66 0.04"/></geometry></collision>
  </link>
  <link name="door">
    <inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <visual><geometry><mesh filename="meshes/fridge-door.obj"/></geometry><material name="door-colour"><color rgba="0.8556 0.8556 0.8835 1"/></material></visual>
    <collision><origin xyz="-0.4 0 0.89"/><geometry><box size="0.8 0.04 1.78"/></geometry></collision>
  </link>
  <joint name="door" type="revolute"><parent link="base"/><child link="door"/><origin xyz="0.4 0.375 0.02"/><axis xyz="0 0 -1"/><limit lower="0" upper="1.5708" effort="10" velocity="1"/></joint>
</robot>
