# A 7-DOF Kinova Gen3 (urdf/kinova_gen3_7dof.urdf: Kinova's kinematics, one capsule per link)
# reaches along a shelf built of boxes: its hand moves 0.35 m along +y between the two boards,
# in 2 s, past a post standing on the lower board at the shelf's front. Least norm runs the
# forearm into the post (min clearance about -0.037 m) and clears both boards. The thesis cost
# measures from each box's centre, and the boards' centres are far away: their push drives the
# forearm into the post (about -0.038 m). The bounded cost acts on the surfaces, within 0.15 m,
# and keeps the arm clear of the post and both boards (about +0.012 m from the post).
name: kinova_shelf
robot:
  urdf: ../urdf/kinova_gen3_7dof.urdf
  end_effector: end_effector_link
  task: [x, y, z]
  q0_deg: [0, 15, 180, -130, 0, 55, 90]
  collidable_links: [half_arm_2_link, forearm_link]
obstacles:
  - {name: lower_board, shape: box, center: [0.45, 0.15, 0.25], size: [0.6, 0.9, 0.02]}
  - {name: upper_board, shape: box, center: [0.45, 0.15, 0.81], size: [0.6, 0.9, 0.02]}
  - {name: post, shape: box, center: [0.2, 0.14, 0.43], size: [0.04, 0.04, 0.36]}
path:
  type: line
  step: [0.0, 0.0035, 0.0]
  segments: 100
  duration: 2.0
scheme:
  name: global-costate
  cost: bounded
  influence_distance: 0.15
  Q: [20, 20, 20]
  shooting: {method: newton, tol: 1.0e-10, max_iterations: 30}
