# Khadem (1988), tables 1-2 and figures 9-10: the planar 3R arm moves its tip 0.5 to the left
# per segment, 19 segments; a ball of radius 1.5 at (6, 5.5); link 2 is the collidable link.
name: thesis_horizontal
robot:
  urdf: ../urdf/planar_3r.urdf
  end_effector: tip
  task: [x, y]
  q0_deg: [35, 325, 68]
  collidable_links: [link2]
obstacles:
  - {name: ball, shape: sphere, center: [6.0, 5.5, 0.0], radius: 1.5}
limits: off                      # the thesis' pseudo-time (0.5 per ms): no joint limit applies
path:
  type: line
  step: [-0.5, 0.0, 0.0]
  segments: 19
  dt: 0.001
scheme:
  name: global-costate
  Q: [650, 650]
  R: [1, 1, 1]
  integrator: one-step           # the program's one-step closed loop (tables 1-6)
  shooting: {method: influence, tol: 1.0e-10, max_iterations: 300}
