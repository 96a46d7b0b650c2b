# The thesis' planar 3R arm on its horizontal path (thesis_horizontal), with a second obstacle:
# a box below link 2's sweep besides the thesis' ball. Links 2 and 3 are collidable, each with
# a costate block per obstacle (4 blocks).
name: planar_3r_two_obstacles
robot:
  urdf: ../urdf/planar_3r.urdf
  end_effector: tip
  task: [x, y]
  q0_deg: [35, 325, 68]
  collidable_links: [link2, link3]
obstacles:
  - {name: ball, shape: sphere, center: [6.0, 5.5, 0.0], radius: 1.5}
  - {name: block, shape: box, center: [3.0, 9.5, 0.0], size: [1.5, 1.0, 1.0]}
path:
  type: line
  step: [-0.5, 0.0, 0.0]
  segments: 19
  dt: 0.001
scheme:
  name: global-costate
  Q: [650, 650]
  R: [1, 1, 1]
  shooting: {method: newton, tol: 1.0e-10, max_iterations: 30}
