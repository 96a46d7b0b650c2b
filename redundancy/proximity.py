"""Collidable points: (collidable link, obstacle) pairs through coal distance queries.

For each pair, coal gives the robot-side witness point x_k (the point of the link closest to the
obstacle: the thesis' collidable point, eqs. 12-15), the clearance (signed distance from the
link's geometry to the obstacle's surface, < 0 in penetration) and the unit normal from the
robot to the obstacle. Pinocchio gives J_k, the Jacobian of the body-fixed point of the link
that coincides with x_k (thesis eq. 15). The clearance decreases at the rate
``d clearance / dq = -normal^T J_k``.

A link with several collision geometries uses, at each instant, the one nearest the obstacle.
Obstacles of any shape (sphere, box, capsule, cylinder) give their witness points through coal;
the snapshot's ``center`` stays the obstacle's centre c(t), the point the thesis cost measures
from. A moving obstacle is placed at c(t) for the time t of each query.

``activation_distance`` (optional, model units) marks a pair *active* while its clearance is
below it: ``ProximitySnapshot.active``. Every pair is still evaluated and keeps its costate
block; the mask is for cost models that switch far pairs off (the thesis' cost does not).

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
    #: (P,) bool: clearance below the activation distance (all True without one)
    active: np.ndarray | None = None


class Proximity:
    """Builds the robot-obstacle collision pairs once and evaluates them per step."""

    def __init__(self, robot: RobotModel, obstacles: Sequence[Obstacle], *,
                 links: Sequence[str] | None = None,
                 activation_distance: float | None = None) -> None:
        self.robot = robot
        self.activation_distance = activation_distance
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
        self.pair_obstacles = np.array([p.obstacle_index for p in pairs], dtype=int)
        self.geometry_model = gm
        self.geometry_data = pin.GeometryData(gm)
        #: (geometry id, obstacle) of the obstacles that move: placed at c(t) per query
        self._moving = [(gid, ob) for gid, ob in zip(self._obstacle_geometry_ids, self.obstacles)
                        if ob.moving]
        self._joints = sorted(set(joints))
        self._pair_joint_list = [int(j) for j in joints]

    @property
    def size(self) -> int:
        return len(self.pairs)

    def compute(self, t: float = 0.0) -> ProximitySnapshot:
        """Distances, witness points, normals and point Jacobians at time t (s), after
        ``robot.update(q)``."""
        robot, gm, gd = self.robot, self.geometry_model, self.geometry_data
        model, data = robot.model, robot.data
        pin.updateGeometryPlacements(model, data, gm, gd)
        for gid, obstacle in self._moving:
            gd.oMg[gid] = obstacle.placement(t)
        pin.computeDistances(gm, gd)
        P = len(self.pairs)
        clearance = np.empty(P)
        witness = np.empty((P, 3))
        obstacle_witness = np.empty((P, 3))
        normal = np.empty((P, 3))
        jacobian = np.empty((P, 3, robot.nv))
        centers = np.array([ob.center_at(t) for ob in self.obstacles]).reshape(-1, 3)
        frames = {j: (pin.getJointJacobian(model, data, j, pin.LOCAL_WORLD_ALIGNED),
                      data.oMi[j].translation) for j in self._joints}
        results = gd.distanceResults
        for i, pair in enumerate(self.pairs):
            indices = pair.collision_pairs
            if len(indices) == 1:
                res = results[indices[0]]
            else:
                res = min((results[c] for c in indices), key=_min_distance)
            clearance[i] = res.min_distance
            witness[i] = p = res.getNearestPoint1()
            obstacle_witness[i] = res.getNearestPoint2()
            normal[i] = res.normal
            J, origin = frames[self._pair_joint_list[i]]
            # J_k = J_lin - skew(p - o_j) J_ang = J_lin + J_ang x (p - o_j), column-wise
            jacobian[i] = J[:3] + np.cross(J[3:].T, p - origin).T
        active = (clearance < self.activation_distance if self.activation_distance is not None
                  else np.ones(P, dtype=bool))
        return ProximitySnapshot(clearance, witness, obstacle_witness, normal,
                                 centers[self.pair_obstacles], jacobian, self.pair_joints, active)


def _min_distance(result) -> float:
    return result.min_distance
