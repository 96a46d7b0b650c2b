# CppFlow's panda__1cube (Morgan et al., ICRA 2024; jstmn/cppflow at 2b6ad30, transcribed in
# ../../README.md "CppFlow's Panda problems"): a held pose along a 0.9 m line past a 0.25 m cube,
# 200 waypoints, one redundant DOF. CppFlow leaves the start free; here it is found by IK
# (q0: ik, the rule of redundancy.model.ik: the most clear of the collision-free IK solutions
# from 64 random seeds inside the limits).
name: panda__1cube
description: "CppFlow's panda__1cube: hold the pose along a 0.9 m line past a cube"
robot:
  example_robot_data: panda                   # its meshes as convex hulls, as CppFlow checks meshes
  locked_joints: [panda_finger_joint1, panda_finger_joint2]
  end_effector: panda_hand
  task: [x, y, z, rx, ry, rz]
  q0: ik
  ik: {seeds: 64, seed: 0}
obstacles:
  - {name: cube, shape: box, center: [0.0, 0.2, 0.7], size: [0.25, 0.25, 0.25]}
limits: {margin: 0.01}           # and the Panda's speed, acceleration and 7 deg step limits
path:
  type: line
  start: [0.45, 0.5421984559194368, 0.7885155964931997]
  start_orientation: [1.0, 0.0, 0.0, 0.0]
  end: [-0.45, 0.5421984559194368, 0.7885155964931997]
  segments: 199
  duration: 10.0
scheme:
  name: global-costate
  clearance_target: 0.02
  # for `--scheme dp` only (the oracle's default is 360): its grid refines itself to 1.75 deg,
  # and 36 values meet CppFlow's criteria (BENCHMARKS.md, CppFlow's Panda problems)
  dp: {resolution: 36}
