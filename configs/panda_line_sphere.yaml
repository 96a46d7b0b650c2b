# The Panda (example-robot-data's panda_collision, rebuilt from its URDF: capsules) moves its hand
# 0.4 m along +y in a straight line, in 2 s. A sphere sits where the least-norm motion sweeps the
# forearm and wrist through it (least-norm min clearance about -0.105 m); the global costate scheme,
# a costate per capsule of links 5-7, keeps them clear of it along the whole path (about +0.09 m),
# tracking the line to < 1e-4 m, within the Panda's limits.
name: panda_line_sphere
robot:
  example_robot_data: panda_collision
  locked_joints: [panda_finger_joint1, panda_finger_joint2]   # at 0: fingers closed
  end_effector: panda_hand_tcp
  task: [x, y, z]
  q0: [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]           # the Panda's ready pose
  collidable_links: [panda_link5, panda_link6, panda_link7]
obstacles:
  - {name: ball, shape: sphere, center: [0.127, 0.321, 0.692], radius: 0.06}
path:
  type: line
  end: [0.307, 0.4, 0.487]   # from the hand's start (0.307, 0.0, 0.487)
  segments: 100
  duration: 2.0
scheme:
  name: global-costate
  Q: [4, 4, 4]
  shooting: {method: newton, tol: 1.0e-10, max_iterations: 30}
