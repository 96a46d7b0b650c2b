"""Pairs out of reach: (link, obstacle) pairs that no configuration brings near, left out of the queries.

A point p fixed on the body of the last joint of a chain j_1 ... j_n (revolute or prismatic
joints) sits at ``p = T_1 + R_1 (T_2 + R_2 (... + p_local))`` in the world, with T_i the fixed
offset of joint i in its parent's frame and R_i a rotation (a prismatic joint adds a travel
along its axis instead). Rotations keep lengths, so for every configuration

    |p - T_1| <= sum_{i >= 2} |T_i| + sum_i travel_i + |p_local|,

where travel_i = max(|lower_i|, |upper_i|) of a prismatic joint. A collision geometry of the
link therefore stays in the ball about T_1 whose radius adds its local bounding sphere
(coal's AABB sphere) to that sum, and an obstacle's piece in its own bounding sphere. Where
the two balls are more than ``margin`` apart, the pair's clearance exceeds ``margin`` at every
configuration: a cost or a scheme that acts within ``margin`` never sees it, and the verdict's
clearance check passes on it. Such pairs are dropped from the :class:`~.proximity.Proximity`,
so a cell of many obstacles the arm cannot reach costs what the reachable ones cost. Moving
obstacles are always kept (their path is not bounded here); a chain with any other joint kind
(a free flyer, a planar joint) is unbounded and keeps its pairs.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..settings import SchemeSettings
from .obstacles import Obstacle
from .robot import RobotModel

__all__ = ["geometry_balls", "obstacle_balls", "out_of_reach", "reach_margin", "MARGIN_FRACTION"]

#: the smallest margin, x the robot's reach: 3x the global scheme's widened influence distance
#: by default (2 x 8 %: redundancy.schemes.defaults) and 6x the local schemes' (8 %: schemes.local)
MARGIN_FRACTION = 0.5

#: pinocchio joint models whose motion is a rotation about the joint's origin
_ROTATIONS = (
    "JointModelR",
    "JointModelRevoluteUnaligned",
    "JointModelRUB",
    "JointModelRevoluteUnboundedUnaligned",
    "JointModelSpherical",
)


def _local_ball(geometry, placement=None) -> tuple[np.ndarray, float]:
    """Centre and radius of ``geometry``'s bounding sphere (coal's local AABB), placed."""
    geometry.computeLocalAABB()
    center = np.asarray(geometry.aabb_center, dtype=float)
    if placement is not None:
        center = placement.rotation @ center + placement.translation
    return center, float(geometry.aabb_radius)


def geometry_balls(robot: RobotModel) -> dict[int, tuple[np.ndarray, float]]:
    """Per collision geometry id of ``robot``: (centre, radius), world and model units, of a
    ball that holds the geometry at every configuration (radius inf where unbounded)."""
    model, balls = robot.model, {}
    for gid, geom in enumerate(robot.collision_model.geometryObjects):
        local, radius = _local_ball(geom.geometry, geom.placement)
        chain, joint = [], int(geom.parentJoint)
        while joint > 0:
            chain.append(joint)
            joint = int(model.parents[joint])
        chain.reverse()
        if not chain:  # fixed to the world
            balls[gid] = (local, radius)
            continue
        reach = float(np.linalg.norm(local)) + radius
        for i, j in enumerate(chain):
            kind = model.joints[j].shortname()
            if i > 0:
                reach += float(np.linalg.norm(model.jointPlacements[j].translation))
            if kind.startswith("JointModelP") and not kind.startswith("JointModelPlanar"):  # prismatic, any axis
                q = model.idx_qs[j]
                reach += max(abs(float(model.lowerPositionLimit[q])), abs(float(model.upperPositionLimit[q])))
            elif not kind.startswith(_ROTATIONS):
                reach = np.inf
        balls[gid] = (np.array(model.jointPlacements[chain[0]].translation, dtype=float), reach)
    return balls


def obstacle_balls(obstacle: Obstacle) -> list[tuple[np.ndarray, float]]:
    """(centre, radius) of each piece's bounding sphere at the obstacle's placement at t = 0."""
    placement = obstacle.placement(0.0)
    return [_local_ball(piece, placement) for piece in obstacle.pieces]


def out_of_reach(
    robot: RobotModel, obstacles: Sequence[Obstacle], links: Sequence[str], margin: float
) -> set[tuple[str, str]]:
    """The (link, obstacle name) pairs of ``links`` x static ``obstacles`` whose clearance
    exceeds ``margin`` (model units) at every configuration, by the bound of the module
    docstring over every geometry of the link and every piece of the obstacle."""
    balls = geometry_balls(robot)
    by_link: dict[str, list[int]] = {}
    for gid, geom in enumerate(robot.collision_model.geometryObjects):
        by_link.setdefault(robot.model.frames[geom.parentFrame].name, []).append(gid)
    far = set()
    for obstacle in obstacles:
        if obstacle.moving:
            continue
        pieces = obstacle_balls(obstacle)
        for link in links:
            gap = min(
                np.linalg.norm(balls[g][0] - c) - balls[g][1] - r for g in by_link.get(link, ()) for c, r in pieces
            )
            if gap > margin:
                far.add((link, obstacle.name))
    return far


def reach_margin(settings: SchemeSettings, reach: float) -> float | None:
    """The margin beyond which a problem solved with ``settings`` leaves pairs out, model units:
    None (every pair kept) with the thesis' quadratic cost, which pushes from any distance (``Q``
    given without ``cost``); else the largest of MARGIN_FRACTION x reach, 4 x each influence
    distance given (a scheme may widen it twice) and 12 x the clearance target and the stopping
    distance (the influence distances chosen from them are 3 x, widened twice)."""
    if settings.cost == "quadratic" or (settings.cost is None and settings.Q is not None):
        return None
    local = settings.local
    given = [4.0 * d for d in (settings.influence_distance, local.influence_distance) if d is not None]
    given += [12.0 * d for d in (settings.clearance_target, local.stopping_distance) if d is not None]
    return max([MARGIN_FRACTION * reach, *given])
