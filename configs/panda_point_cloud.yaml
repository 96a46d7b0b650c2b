# The Panda (panda_collision: capsules) moves its hand 0.4 m along +y in 2 s (panda_line_sphere's
# path) past a post given as a point cloud: 2000 points sampled on the surface of a cylinder of
# radius 5 cm, 0.8 m tall, standing on the floor at (0.127, 0.321) (scenes/post.npy, made by
# scenes/make_scene_files.py), queried as an octree of 3 cm cells (shape: points). Least norm
# swings links 5 and 6 through the post: about 0.1 m into the solid cylinder, which the octree
# reads as a clearance of about -0.023 m (a cloud of a surface is a shell of cells, so an octree's
# penetration is at most about a cell deep; exit 7). The global scheme with only a clearance
# target keeps every link clear of the cells and passes every check (min clearance about
# +0.037 m; the solve about 15 s on one core, 8 s in `redundancy run` racing on two: an octree
# query costs more than a primitive's).
name: panda_point_cloud
robot:
  example_robot_data: panda_collision
  locked_joints: [panda_finger_joint1, panda_finger_joint2]
  end_effector: panda_hand_tcp
  task: [x, y, z]
  q0: [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
obstacles:
  - {name: post, shape: points, file: scenes/post.npy, resolution: 0.03, center: [0.127, 0.321, 0.0]}
path:
  type: line
  end: [0.307, 0.4, 0.487]   # from the hand's start (0.307, 0.0, 0.487)
  segments: 100
  duration: 2.0
scheme: {name: global-costate, clearance_target: 0.02}
