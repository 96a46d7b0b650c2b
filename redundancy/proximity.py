"""Collidable points: (collidable link, obstacle) pairs through coal distance queries.

For each pair, coal gives the robot-side witness point x_k (the point of the link closest to the
obstacle: the thesis' collidable point, eqs. 12-15), the clearance (signed distance from the
link's geometry to the obstacle's surface, < 0 in penetration) and the unit normal from the
robot to the obstacle. Pinocchio gives J_k, the Jacobian of the body-fixed point of the link
that coincides with x_k (thesis eq. 15). The clearance decreases at the rate
``d clearance / dq = -normal^T J_k``.

A link with several collision geometries uses, at each instant, the one nearest the obstacle.
With radius-0 links and a sphere of radius R the thesis' state constraint (eq. 16) is
``G = R^2 - |x_k - c|^2 = R^2 - (clearance + R)^2``: G < 0 exactly when clearance > 0.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .errors import ModelError
from .obstacles import Obstacle
from .robot import RobotModel

__all__ = ["Pair", "Proximity", "ProximitySnapshot"]


@dataclass(frozen=True)
class Pair:
    """One (collidable link, obstacle) pair and the geometry pairs that make it up."""

    link: str
    obstacle: str
    obstacle_index: int
    #: indices into the geometry model's collision pairs, one per collision geometry of the link
    collision_pairs: tuple[int, ...]

    @property
    def label(self) -> str:
        return f"{self.link}-{self.obstacle}"


@dataclass(frozen=True)
class ProximitySnapshot:
    """The pairs at one configuration and time; arrays indexed by pair."""

    clearance: np.ndarray  #: (P,) model units, < 0 in penetration
    witness: np.ndarray  #: (P, 3) robot-side witness points x_k, world
    obstacle_witness: np.ndarray  #: (P, 3) obstacle-side witness points, world
    normal: np.ndarray  #: (P, 3) unit normals from the robot to the obstacle
    center: np.ndarray  #: (P, 3) obstacle centres c(t)
    jacobian: np.ndarray  #: (P, 3, nv) Jacobians of the body-fixed points at x_k
    joint: np.ndarray  #: (P,) joint whose body carries the witness point
    geometry: np.ndarray  #: (P,) index of the link geometry nearest the obstacle


class Proximity:
    """Builds the robot-obstacle collision pairs once and evaluates them per step."""

    def __init__(self, robot: RobotModel, obstacles: Sequence[Obstacle], *,
                 links: Sequence[str] | None = None) -> None:
        self.robot = robot
        self.obstacles = tuple(obstacles)
        available = robot.collision_links
        if links is None:
            links = available
        for i, link in enumerate(links):
            if link not in available:
                hint = (f"links with collision geometry: {', '.join(available)}" if available
                        else "the model has no collision geometry")
                raise ModelError(f"unknown or geometry-less link {link!r}; {hint}",
                                 field=f"robot.collidable_links[{i}]")
        self.links = tuple(links)

        # The geometry model: the robot's collision geometry plus the obstacles, fixed to the
        # universe. GeometryData must be created after every pair is added (see notes).
        gm = robot.collision_model.copy()
        self._obstacle_geometry_ids = []
        for obstacle in self.obstacles:
            if gm.existGeometryName(obstacle.name):
                raise ModelError(f"obstacle name {obstacle.name!r} is also a robot geometry name",
                                 field="obstacles")
            geom = pin.GeometryObject(obstacle.name, 0, 0, obstacle.placement(0.0), obstacle.geometry)
            self._obstacle_geometry_ids.append(gm.addGeometryObject(geom))
        robot_geometry = {link: [] for link in self.links}
        for gid, geom in enumerate(robot.collision_model.geometryObjects):
            link = robot.model.frames[geom.parentFrame].name
            if link in robot_geometry:
                robot_geometry[link].append((gid, geom.parentJoint))
        pairs, joints = [], []
        for link in self.links:
            for oi, (obstacle, oid) in enumerate(zip(self.obstacles, self._obstacle_geometry_ids)):
                indices = []
                for gid, joint in robot_geometry[link]:
                    gm.addCollisionPair(pin.CollisionPair(gid, oid))  # robot first: p1 on the robot
                    indices.append(len(gm.collisionPairs) - 1)
                pairs.append(Pair(link, obstacle.name, oi, tuple(indices)))
                joints.append(robot_geometry[link][0][1])
        self.pairs = tuple(pairs)
        self.pair_joints = np.array(joints, dtype=int)
        self.geometry_model = gm
        self.geometry_data = pin.GeometryData(gm)
        self._static = True  # obstacles do not move yet

    @property
    def size(self) -> int:
        return len(self.pairs)

    def compute(self, t: float = 0.0) -> ProximitySnapshot:
        """Distances, witness points, normals and point Jacobians, after ``robot.update(q)``."""
        robot, gm, gd = self.robot, self.geometry_model, self.geometry_data
        pin.updateGeometryPlacements(robot.model, robot.data, gm, gd)
        pin.computeDistances(gm, gd)
        P = len(self.pairs)
        clearance = np.empty(P)
        witness = np.empty((P, 3))
        obstacle_witness = np.empty((P, 3))
        normal = np.empty((P, 3))
        center = np.empty((P, 3))
        jacobian = np.empty((P, 3, robot.nv))
        geometry = np.empty(P, dtype=int)
        results = gd.distanceResults
        for i, pair in enumerate(self.pairs):
            best = min(pair.collision_pairs, key=lambda c: results[c].min_distance)
            res = results[best]
            geometry[i] = gm.collisionPairs[best].first
            clearance[i] = res.min_distance
            witness[i] = res.getNearestPoint1()
            obstacle_witness[i] = res.getNearestPoint2()
            normal[i] = res.normal
            center[i] = self.obstacles[pair.obstacle_index].center_at(t)
            jacobian[i] = robot.point_jacobian(int(self.pair_joints[i]), witness[i])
        return ProximitySnapshot(clearance, witness, obstacle_witness, normal, center, jacobian,
                                 self.pair_joints, geometry)
