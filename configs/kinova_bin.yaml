# A 7-DOF Kinova Gen3 (urdf/kinova_gen3_7dof.urdf, as in kinova_shelf) in a work cell given as a
# URDF (world: scenes/bin_cell.urdf, made by scenes/make_scene_files.py): a table and, on it, a
# bin of a floor and four walls 0.28 m tall, every link fixed, each box an obstacle named by its
# link. The hand starts level, pointing along +x, above the bin's near wall, and moves 0.32 m
# down into the bin (to 0.12 m above the table) in 2 s. Least norm turns the hand down by about
# 38 degrees and lowers the wrist onto the near wall (spherical_wrist_1_link, min clearance about
# -0.033 m, exit 7). The global scheme with only a clearance target turns it down by about 63
# degrees, the wrist over the wall, and passes every check (min clearance about +0.033 m, to the
# near wall; the solve about 2.6 s on one core, 1.7 s in `redundancy run` racing on two).
name: kinova_bin
robot:
  urdf: ../urdf/kinova_gen3_7dof.urdf
  end_effector: end_effector_link
  task: [x, y, z]
  q0_deg: [0, 15, 180, -130, 0, 55, 90]   # the hand at (0.457, 0.0, 0.434), pointing along +x
world: {urdf: scenes/bin_cell.urdf}      # obstacles: table, bin_floor, bin_wall_near/far/left/right
path:
  type: line
  end: [0.5, 0.0, 0.12]                   # inside the bin: its walls 0.28 m tall, at x 0.32-0.68 m
  segments: 100
  duration: 2.0
scheme: {name: global-costate, clearance_target: 0.02}
