"""``dp``: the exhaustive oracle for one redundant DOF (a planar 3R arm's position task, a
7-DOF arm's pose task), in one place.

* :mod:`.oracle`: the grid over the self-motion at every path point and the maximin search
  over it (:func:`solve_dp`), the robot's side;
* :mod:`.graph`: the robot-free search: joint spaces, step costs, the maximin path;
* :mod:`.continuation`: the self-motion layers by continuation from path point 0;
* :mod:`.ik`: the held-joint inverse kinematics the continuation solves;
* :mod:`.scheme`: ``dp`` as a scheme (:class:`DynamicProgramming`).
"""

from .oracle import DPSolution, node_clearance, planar_geometry, solve_dp
from .scheme import DynamicProgramming

__all__ = ["DynamicProgramming", "DPSolution", "solve_dp", "node_clearance", "planar_geometry"]
