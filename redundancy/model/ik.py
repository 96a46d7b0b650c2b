"""Start postures by inverse kinematics: ``q0: ik`` in a config, for scenes (CppFlow's) that give
the path's first pose instead of a configuration, and ``q0: free``, where the solve chooses among
several (redundancy.schemes.free_start).

The rule, from ``seeds`` random postures drawn uniformly inside the joint limits (numpy's
generator with ``seed``, so the start is reproducible):

1. damped least squares on the task rows, ``dq = J_e^T (J_e J_e^T + mu^2 I)^-1 e`` with
   ``mu = 1e-3 x reach``, each iterate clamped ``margin`` inside the limits, until
   ``|e| <= TOLERANCES.projection x reach`` (positions; rotation rows in rad);
2. keep the converged postures that are ``margin`` inside the limits, clear every obstacle
   (clearance > 0 on every collidable pair) and clear of the robot itself (its self pairs);
3. of those, the one with the largest minimum clearance (ties: the first drawn): ``q0: ik``'s
   start (:func:`start_by_ik`). ``q0: free``'s starts (:func:`starts_by_ik`) are all of them in
   that order, each kept only if it differs from every start before it by more than DISTINCT
   in some joint (modulo 2 pi on a joint whose limits span a full turn; the others are
   neighbours on the same self-motion, which lead a solve much as the clearer one does), at most
   ``count``; the first is ``q0: ik``'s.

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

__all__ = ["IKStart", "IKStarts", "start_by_ik", "starts_by_ik", "DISTINCT"]

DAMPING = 1e-3  #: mu of the damped least squares, x reach
MAX_ITERATIONS = 200
#: rad (m for prismatic joints): ``q0: free``'s starts differ from each other by more than this in some joint
DISTINCT = 0.5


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
        return {
            "seed_index": self.seed_index,
            "clearance": self.clearance,
            "converged": self.converged,
            "admissible": self.admissible,
            "seeds": self.seeds,
        }


@dataclass(frozen=True)
class IKStarts:
    """``q0: free``'s starts, in the order they are tried, and how they were found."""

    q0s: tuple[np.ndarray, ...]  #: rad (m for prismatic joints), the clearest first
    seed_indices: tuple[int, ...]  #: which random posture each came from
    clearances: tuple[float, ...]  #: each one's minimum clearance, model units (inf without obstacles)
    converged: int  #: seeds whose DLS reached the pose
    admissible: int  #: of those, inside the limits and collision-free (before DISTINCT and ``count``)
    seeds: int


def _admissible(
    robot: RobotModel,
    proximity: Proximity,
    position: np.ndarray,
    rotation: np.ndarray | None,
    *,
    seeds: int,
    seed: int,
    margin: float,
    self_collision: bool,
) -> tuple[list[tuple], int]:
    """Steps 1 and 2 of the module's rule: ([(q, clearance, seed index)] in the order drawn, converged)."""
    rng = np.random.default_rng(seed)
    own = Proximity(robot, (), links=(), self_pairs=robot.self_pairs) if self_collision and robot.self_pairs else None
    lower, upper = robot.lower_limits + margin, robot.upper_limits - margin
    if np.any(lower > upper):
        raise ConfigError(f"a joint range is narrower than twice the margin {margin}", field="robot.q0")
    state = KinematicState(robot)
    tol = TOLERANCES.projection * robot.reach
    mu2 = (DAMPING * robot.reach) ** 2
    target = np.asarray(position, dtype=float)
    found, converged = [], 0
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
        found.append((q.copy(), float(clearance.min()), index))
    if not found:
        raise ConfigError(
            f"no collision-free start inside the limits found by IK from {seeds} random "
            f"seeds ({converged} reached the pose)",
            field="robot.q0",
        )
    return found, converged


def start_by_ik(
    robot: RobotModel,
    proximity: Proximity,
    position: np.ndarray,
    rotation: np.ndarray | None = None,
    *,
    seeds: int = 64,
    seed: int = 0,
    margin: float = 0.01,
    self_collision: bool = True,
) -> IKStart:
    """The start posture whose end-effector is at ``position`` (task position rows, model
    units) with ``rotation`` (3 x 3, pose tasks), by the rule of this module's docstring
    (``self_collision``: refuse postures where the robot's self pairs overlap)."""
    found, converged = _admissible(
        robot, proximity, position, rotation, seeds=seeds, seed=seed, margin=margin, self_collision=self_collision
    )
    best = max(found, key=lambda item: item[1])  # the first of the clearest
    return IKStart(best[0], best[2], best[1], converged, len(found), seeds)


def starts_by_ik(
    robot: RobotModel,
    proximity: Proximity,
    position: np.ndarray,
    rotation: np.ndarray | None = None,
    *,
    count: int,
    seeds: int = 64,
    seed: int = 0,
    margin: float = 0.01,
    self_collision: bool = True,
) -> IKStarts:
    """Up to ``count`` distinct start postures at the pose of :func:`start_by_ik`, the clearest
    first (ties: the first drawn), each more than DISTINCT from those before it in some joint
    (the module's rule); the first is :func:`start_by_ik`'s."""
    found, converged = _admissible(
        robot, proximity, position, rotation, seeds=seeds, seed=seed, margin=margin, self_collision=self_collision
    )
    turn = 2.0 * np.pi
    circular = robot.upper_limits - robot.lower_limits >= turn - 1e-9  # a full turn or more: angles mod 2 pi

    def apart(a: np.ndarray, b: np.ndarray) -> float:
        d = a - b
        d[circular] = (d[circular] + np.pi) % turn - np.pi
        return float(np.abs(d).max())

    kept: list[tuple] = []
    for item in sorted(found, key=lambda item: (-item[1], item[2])):
        if len(kept) < count and all(apart(item[0], other[0]) > DISTINCT for other in kept):
            kept.append(item)
    return IKStarts(
        tuple(q for q, _, _ in kept),
        tuple(i for _, _, i in kept),
        tuple(c for _, c, _ in kept),
        converged,
        len(found),
        seeds,
    )
