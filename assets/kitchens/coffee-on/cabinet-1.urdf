<?xml version="1.0"?>
<robot name="cabinet-1">
  <link name="base">
    <inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <visual><geometry><mesh filename="meshes/cabinet-1.obj"/></geometry><material name="base-colour"><color rgba="0.55 0.4 0.25 1"/></material></visual>
    <collision><origin xyz="0 -0.23 0.45"/><geometry><box size="0.6 0.04 0.9"/></geometry></collision>
    <collision><origin xyz="-0.28 0.02 0.45"/><geometry><box size="0.04 0.46 0.9"/></geometry></collision>
    <collision><origin xyz="0.28 0.02 0.45"/><geometry><box size="0.04 0.46 0.9"/></geometry></collision>
    <collision><origin xyz="0 0.02 0.02"/><geometry><box size="0.52 0.46 0.04"/></geometry></collision>
    <collision><origin xyz="0 0.02 0.88"/><geometry><box size="0.52 0.46 0.04"/></geometry></collision>
  </link>
  <link name="door">
    <inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <visual><geometry><mesh filename="meshes/cabinet-1-door.obj"/></geometry><material name="door-colour"><color rgba="0.5115 0.372 0.2325 1"/></material></visual>
    <collision><origin xyz="0.3 0 0.44"/><geometry><box size="0.6 0.04 0.88"/></geometry></collision>
  </link>
  <joint name="door" type="revolute"><parent link="base"/><child link="door"/><origin xyz="-0.3 0.275 0.02"/><axis xyz="0 0 1"/><limit lower="0" upper="1.5708" effort="10" velocity="1"/></joint>
</robot>
