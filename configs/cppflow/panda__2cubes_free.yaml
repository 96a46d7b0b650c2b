# CppFlow's panda__2cubes with the start left free, as CppFlow leaves it (q0: free): the solve
# chooses among IK solutions of the first pose (redundancy.model.ik: up to `starts` distinct ones
# from 64 random seeds, the clearest first, each solved in turn until one passes; dp takes any
# IK solution in its graph). The scene is panda__2cubes.yaml's.
name: panda__2cubes_free
description: "CppFlow's (the start free) panda__2cubes: hold the pose along a 0.9 m line past two cubes"
robot:
  example_robot_data: panda                   # its meshes as convex hulls, as CppFlow checks meshes
  locked_joints: [panda_finger_joint1, panda_finger_joint2]
  end_effector: panda_hand
  task: [x, y, z, rx, ry, rz]
  q0: free
  ik: {seeds: 64, seed: 0, starts: 4}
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
  # and 36 values meet CppFlow's criteria (tests/test_free_start.py)
  dp: {resolution: 36}
