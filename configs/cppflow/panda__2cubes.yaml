# CppFlow's panda__2cubes (Morgan et al., ICRA 2024; jstmn/cppflow at 2b6ad30, transcribed in
# ../../README.md "CppFlow's Panda problems"): a held pose along a 0.9 m line past two 0.15 m cubes,
# 200 waypoints, one redundant DOF. CppFlow leaves the start free; here it is found by IK
# (q0: ik, the rule of redundancy.model.ik: the most clear of the collision-free IK solutions
# from 64 random seeds inside the limits).
name: panda__2cubes
description: "CppFlow's panda__2cubes: hold the pose along a 0.9 m line past two cubes"
robot:
  example_robot_data: panda                   # its meshes as convex hulls, as CppFlow checks meshes
  locked_joints: [panda_finger_joint1, panda_finger_joint2]
  end_effector: panda_hand
  task: [x, y, z, rx, ry, rz]
  q0: ik
  ik: {seeds: 64, seed: 0}
obstacles:
  - {name: cube_low, shape: box, center: [0.2, 0.3, 0.4], size: [0.15, 0.15, 0.15]}
  - {name: cube_high, shape: box, center: [-0.25, 0.3, 0.75], size: [0.15, 0.15, 0.15]}
limits: {margin: 0.01}           # and the Panda's speed, acceleration and 7 deg step limits
path:
  type: line
  start: [0.45, 0.54, 0.79]
  start_orientation: [1.0, 0.0, 0.0, 0.0]
  end: [-0.45, 0.54, 0.79]
  segments: 199
  duration: 10.0
scheme:
  name: global-costate
  clearance_target: 0.02
  # for `--scheme dp` only (the oracle's default is 360): its grid refines itself to 1.75 deg,
  # and 36 values meet CppFlow's criteria (BENCHMARKS.md, CppFlow's Panda problems)
  dp: {resolution: 36}
