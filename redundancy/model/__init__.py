"""The problem's parts: the robot (loaded from a URDF), obstacles, the collidable pairs and
their distances, the end-effector path, and the problem that bundles them."""
