# The Panda (panda_collision: capsules) at a table reaches into a shelf standing on it. The shelf
# (scenes/shelf.obj, made by scenes/make_scene_files.py) is one triangle mesh: two sides, a bottom,
# a middle board (0.30-0.32 m), a top (0.74-0.76 m) and a back, 0.8 m wide and 0.35 m deep, its
# front at x = 0.55 m. It is concave: its convex hull (mode: convex) fills the compartments, the
# path's end lies inside it and every motion collides (least norm about -0.20 m, the hand in the
# hull). So it is loaded as CoACD's convex decomposition (mode: decomposed): 14 pieces, cached
# beside the file (scenes/shelf.obj.coacd.npz), whose distances fall short of the boards' by at
# most about 2 cm, never exceed them. The hand moves 0.44 m along +x in 2 s into the upper
# compartment. Least norm tilts the hand forward by about 40 degrees on the way in, not enough:
# link 7 runs into the top board (min clearance about -0.048 m, exit 7). The global scheme with
# only a clearance target tilts it by about 63 degrees and passes every check (min clearance about
# +0.068 m, to the raw triangles too; the solve about 2.5 s on one core, 1.3 s in `redundancy run`
# racing on two).
name: panda_table_shelf
robot:
  example_robot_data: panda_collision
  locked_joints: [panda_finger_joint1, panda_finger_joint2]
  end_effector: panda_hand_tcp
  task: [x, y, z]
  q0: [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]           # the Panda's ready pose
obstacles:
  - {name: table, shape: box, center: [0.75, 0.0, -0.02], size: [0.9, 1.2, 0.04]}   # top at z = 0
  - {name: shelf, shape: mesh, file: scenes/shelf.obj, mode: decomposed, center: [0.55, 0.0, 0.0]}
path:
  type: line
  end: [0.75, 0.0, 0.487]   # from the hand's start (0.307, 0.0, 0.487): 0.2 m into the shelf
  segments: 100
  duration: 2.0
scheme: {name: global-costate, clearance_target: 0.02}
