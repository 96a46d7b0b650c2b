"""A start posture by inverse kinematics: ``q0: ik`` in a config, for scenes (CppFlow's) that give
the path's first pose instead of a configuration.

The rule, from ``seeds`` random postures drawn uniformly inside the joint limits (numpy's
generator with ``seed``, so the start is reproducible):

1. damped least squares on the task rows, ``dq = J_e^T (J_e J_e^T + mu^2 I)^-1 e`` with
   ``mu = 1e-3 x reach``, each iterate clamped ``margin`` inside the limits, until
   ``|e| <= TOLERANCES.projection x reach`` (positions; rotation rows in rad);
2. keep the converged postures that are ``margin`` inside the limits, clear every obstacle
   (clearance > 0 on every collidable pair) and clear of the robot itself (its self pairs);
3. of those, the one with the largest minimum clearance (ties: the first drawn).

No seed meeting all three is a ConfigError naming ``robot.q0``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from ..kinematics.state import KinematicState
from ..tolerances import TOLERANCES
from .proximity import Proximity
from .robot import RobotModel

__all__ = ["IKStart", "start_by_ik"]

DAMPING = 1e-3  #: mu of the damped least squares, x reach
MAX_ITERATIONS = 200


@dataclass(frozen=True)
class IKStart:
    """The start found, and how: which seed won, how many converged and were admissible."""

    q0: np.ndarray  #: rad (m for prismatic joints)
    seed_index: int  #: which random posture it came from
    clearance: float  #: its minimum clearance, model units (inf without obstacles)
    converged: int  #: seeds whose DLS reached the pose
    admissible: int  #: of those, inside the limits and collision-free
    seeds: int

    def record(self) -> dict:
        return {"seed_index": self.seed_index, "clearance": self.clearance, "converged": self.converged,
                "admissible": self.admissible, "seeds": self.seeds}


def start_by_ik(robot: RobotModel, proximity: Proximity, position: np.ndarray,
                rotation: np.ndarray | None = None, *, seeds: int = 64, seed: int = 0,
                margin: float = 0.01, self_collision: bool = True) -> IKStart:
    """The start posture whose end-effector is at ``position`` (task position rows, model
    units) with ``rotation`` (3 x 3, pose tasks), by the rule of this module's docstring
    (``self_collision``: refuse postures where the robot's self pairs overlap)."""
    rng = np.random.default_rng(seed)
    own = Proximity(robot, (), links=(), self_pairs=robot.self_pairs) if self_collision and robot.self_pairs else None
    lower, upper = robot.lower_limits + margin, robot.upper_limits - margin
    if np.any(lower > upper):
        raise ConfigError(f"a joint range is narrower than twice the margin {margin}", field="robot.q0")
    state = KinematicState(robot)
    tol = TOLERANCES.projection * robot.reach
    mu2 = (DAMPING * robot.reach) ** 2
    target = np.asarray(position, dtype=float)
    best, converged, admissible = None, 0, 0
    for index in range(seeds):
        q = rng.uniform(lower, upper)
        for _ in range(MAX_ITERATIONS):
            error = state.update(q).task_error(target, rotation)
            if np.linalg.norm(error) <= tol:
                break
            J = state.task_jacobian()
            q = np.clip(q + J.T @ np.linalg.solve(J @ J.T + mu2 * np.eye(len(error)), error), lower, upper)
        else:
            continue
        converged += 1
        clearance = proximity.compute(state, 0.0).clearance if proximity.size else np.array([np.inf])
        if clearance.min() <= 0.0 or (own is not None and own.compute(state, 0.0).clearance.min() <= 0.0):
            continue
        admissible += 1
        if best is None or clearance.min() > best[1]:
            best = (q.copy(), float(clearance.min()), index)
    if best is None:
        raise ConfigError(f"no collision-free start inside the limits found by IK from {seeds} random "
                          f"seeds ({converged} reached the pose)", field="robot.q0")
    return IKStart(best[0], best[2], best[1], converged, admissible, seeds)
