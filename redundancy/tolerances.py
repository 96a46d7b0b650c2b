"""Every numerical tolerance of the solver in one place (relative ones scale with the reach).

``reach`` is the length of the kinematic chain from the world origin to the end-effector
(model units; :attr:`redundancy.model.robot.RobotModel.reach`).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Tolerances", "TOLERANCES"]


@dataclass(frozen=True, kw_only=True)
class Tolerances:
    #: Newton onto a path point (integrator exact) stops at |error| <= this x reach
    projection: float = 1e-12
    #: ... or after this many iterations
    projection_iterations: int = 50
    #: a path point counts as reached (exact integrator) within this x reach
    path_followed: float = 1e-9
    #: J_e singular values below this x reach (per rad) switch damping on (kinematics.linalg)
    singular_threshold: float = 1e-3
    #: the damping mu reached at a singular J_e, x reach
    max_damping: float = 1e-2
    #: singular directions of J_e below this fraction of the largest are dropped from N
    rank: float = 1e-10
    #: coal's GJK and EPA tolerance in every distance query (model units): at coal's default
    #: 1e-6 distance noise reaches finite differences and shooting at 1e-3 relative
    distance: float = 1e-9
    #: the broad phase leaves a pair unqueried only where its lower bound clears what its caller
    #: needs by this x reach (coal's distances carry its tolerance)
    broad_phase: float = 1e-6
    #: a configuration counts as inside its joint limits within this (rad or m)
    joint_limit: float = 1e-12
    #: a path point counts as within reach up to this fraction of the reach
    reach: float = 1e-9


#: the tolerances in force
TOLERANCES = Tolerances()
