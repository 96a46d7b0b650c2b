<?xml version="1.0"?>
<!-- A work cell for configs/kinova_bin.yaml, made by configs/scenes/make_scene_files.py: a
     table (its top at z = 0, the robot's base on it) and a bin of a floor and four walls on
     it, every link fixed to the world (m). -->
<robot name="bin_cell">
  <link name="world"/>
  <link name="table"><collision><origin xyz="0.55 0 -0.02"/><geometry><box size="0.7 1 0.04"/></geometry></collision><visual><origin xyz="0.55 0 -0.02"/><geometry><box size="0.7 1 0.04"/></geometry></visual></link>
  <joint name="table_joint" type="fixed"><parent link="world"/><child link="table"/></joint>
  <link name="bin_floor"><collision><origin xyz="0.5 0 0.0075"/><geometry><box size="0.36 0.46 0.015"/></geometry></collision><visual><origin xyz="0.5 0 0.0075"/><geometry><box size="0.36 0.46 0.015"/></geometry></visual></link>
  <joint name="bin_floor_joint" type="fixed"><parent link="world"/><child link="bin_floor"/></joint>
  <link name="bin_wall_near"><collision><origin xyz="0.3275 0 0.14"/><geometry><box size="0.015 0.46 0.28"/></geometry></collision><visual><origin xyz="0.3275 0 0.14"/><geometry><box size="0.015 0.46 0.28"/></geometry></visual></link>
  <joint name="bin_wall_near_joint" type="fixed"><parent link="world"/><child link="bin_wall_near"/></joint>
  <link name="bin_wall_far"><collision><origin xyz="0.6725 0 0.14"/><geometry><box size="0.015 0.46 0.28"/></geometry></collision><visual><origin xyz="0.6725 0 0.14"/><geometry><box size="0.015 0.46 0.28"/></geometry></visual></link>
  <joint name="bin_wall_far_joint" type="fixed"><parent link="world"/><child link="bin_wall_far"/></joint>
  <link name="bin_wall_left"><collision><origin xyz="0.5 0.2225 0.14"/><geometry><box size="0.33 0.015 0.28"/></geometry></collision><visual><origin xyz="0.5 0.2225 0.14"/><geometry><box size="0.33 0.015 0.28"/></geometry></visual></link>
  <joint name="bin_wall_left_joint" type="fixed"><parent link="world"/><child link="bin_wall_left"/></joint>
  <link name="bin_wall_right"><collision><origin xyz="0.5 -0.2225 0.14"/><geometry><box size="0.33 0.015 0.28"/></geometry></collision><visual><origin xyz="0.5 -0.2225 0.14"/><geometry><box size="0.33 0.015 0.28"/></geometry></visual></link>
  <joint name="bin_wall_right_joint" type="fixed"><parent link="world"/><child link="bin_wall_right"/></joint>
</robot>
