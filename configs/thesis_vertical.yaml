# Khadem (1988), tables 3-4 and figures 11-12: the tip moves 0.5 upwards per segment, 7 segments.
name: thesis_vertical
robot:
  urdf: ../urdf/planar_3r.urdf
  end_effector: tip
  task: [x, y]
  q0_deg: [35, 320, 90]
  collidable_links: [link2]
obstacles:
  - {name: ball, shape: sphere, center: [6.0, 5.5, 0.0], radius: 1.5}
limits: off                      # the thesis' pseudo-time (0.5 per ms): no joint limit applies
path:
  type: line
  step: [0.0, 0.5, 0.0]
  segments: 7
  dt: 0.0027
scheme:
  name: global-costate
  Q: [950, 950]
  R: [1, 1, 1]
  integrator: one-step           # the program's one-step closed loop (tables 1-6)
  shooting: {method: influence, tol: 1.0e-10, max_iterations: 300}
