# The thesis' planar 3R arm on its horizontal path (thesis_horizontal) with a second obstacle:
# a box at (4, 4) that least-norm's link 2 sweeps through besides the thesis' ball. Links 2 and
# 3 are collidable, each with a costate block per obstacle (4 blocks, 8 costates).
name: planar_3r_two_obstacles
robot:
  urdf: ../urdf/planar_3r.urdf
  end_effector: tip
  task: [x, y]
  q0_deg: [35, 325, 68]
  collidable_links: [link2, link3]
obstacles:
  - {name: ball, shape: sphere, center: [6.0, 5.5, 0.0], radius: 1.5}
  - {name: block, shape: box, center: [4.0, 4.0, 0.0], size: [1.0, 1.0, 1.0]}
limits: off                      # the thesis' pseudo-time (0.5 per ms): no joint limit applies
path:
  type: line
  step: [-0.5, 0.0, 0.0]
  segments: 19
  dt: 0.001
scheme:
  name: global-costate
  Q: [300, 300]
  R: [1, 1, 1]
  integrator: exact
  shooting: {method: newton, tol: 1.0e-10, max_iterations: 30}
