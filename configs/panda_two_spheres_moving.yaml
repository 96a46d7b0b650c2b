# Two spheres cross the Panda's workspace at 0.2 m/s, one falling and one rising, beside the
# forearm and wrist while the hand moves 0.4 m along +y in 2 s (the path of panda_line_sphere).
# Least norm runs links 5 and 6 into both (min clearance about -0.067 m); the global costate
# scheme, whose costate integrates Q (x_k - c(t)) against the spheres' future positions, keeps
# every link clear of both along the whole path (about +0.11 m).
name: panda_two_spheres_moving
robot:
  example_robot_data: panda_collision
  locked_joints: [panda_finger_joint1, panda_finger_joint2]
  end_effector: panda_hand_tcp
  task: [x, y, z]
  q0: [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
  collidable_links: [panda_link5, panda_link6, panda_link7]
obstacles:
  - {name: falling, shape: sphere, center: [0.127, 0.321, 0.872], radius: 0.05,
     motion: {type: linear, velocity: [0.0, 0.0, -0.2]}}
  - {name: rising, shape: sphere, center: [0.127, 0.321, 0.412], radius: 0.05,
     motion: {type: linear, velocity: [0.0, 0.0, 0.2]}}
path:
  type: line
  end: [0.307, 0.4, 0.487]
  segments: 100
  duration: 2.0
scheme:
  name: global-costate
  Q: [2, 2, 2]
  shooting: {method: newton, tol: 1.0e-10, max_iterations: 30}
