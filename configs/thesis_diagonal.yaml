# Khadem (1988), tables 5-6 and figures 13-14: the tip moves 0.5 at 135 degrees per segment
# (0.5 / sqrt(2) left and up), 11 segments.
name: thesis_diagonal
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
  step: [-0.35355339059327373, 0.35355339059327373, 0.0]
  segments: 11
  dt: 0.0018
scheme:
  name: global-costate
  Q: [920, 920]
  R: [1, 1, 1]
  integrator: one-step           # the program's one-step closed loop (tables 1-6)
  shooting: {method: influence, tol: 1.0e-10, max_iterations: 300}
