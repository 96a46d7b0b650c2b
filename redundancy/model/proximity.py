"""Collidable points: (collidable link, obstacle) pairs and self pairs through coal distance queries.

For each pair, coal gives the robot-side witness point x_k (the point of the link closest to the
obstacle: the thesis' collidable point, eqs. 12-15), the clearance (signed distance from the
link's geometry to the obstacle's surface, < 0 in penetration) and the unit normal from the
robot to the obstacle. Pinocchio gives J_k, the Jacobian of the body-fixed point of the link
that coincides with x_k (thesis eq. 15). The clearance decreases at the rate
``d clearance / dq = -normal^T J_k``.

A link with several collision geometries uses, at each instant, the one nearest the obstacle,
and an obstacle of several pieces (a decomposed mesh) its piece nearest the link: a pair is the
nearest of its geometry pairs. Obstacles of any shape (sphere, box, capsule, cylinder, mesh,
octree) give their witness points through coal (an octree's come swapped: put back, see
:func:`redundancy.compat.octree_distance_swapped`); the snapshot's ``center`` stays the
obstacle's centre c(t), the point the thesis cost measures from. A moving obstacle is placed at
c(t) for the time t of each query.

A self pair (link a, link b) (:attr:`RobotModel.self_pairs`, after the obstacle pairs) is the
same query between two links: a's witness point x_a, b's x_b, the normal from a to b, and the
relative Jacobian ``J_a(x_a) - J_b(x_b)`` of the two body-fixed points, so that
``d clearance / dq = -normal^T (J_a - J_b)`` and every formula written for obstacle pairs holds;
the snapshot's ``center`` of a self pair is x_b (``witness - center = x_a - x_b``).

Pairs that no configuration brings within a margin (``reach_margin``) are left out when the
proximity is built (:mod:`redundancy.model.reach`): obstacles the arm cannot reach cost nothing
per step. Within reach, the queries run where their caller needs them
(:mod:`redundancy.model.distance_queries`): :meth:`Proximity.compute` with ``beyond`` (a local
scheme's influence distance) takes witness points and Jacobians only of the pairs nearer than
that, and :meth:`Proximity.clearances` (the verdict, the active set's watch) no witness points at
all; costly pairs (meshes' triangles, octrees, many pieces) left out by the broad phase read
their lower bound. An impossible answer of coal (its EPA fails on a cylinder) is queried again.

With radius-0 links and a sphere of radius R the thesis' state constraint (eq. 16) is
``G = R^2 - |x_k - c|^2 = R^2 - (clearance + R)^2``: G < 0 exactly when clearance > 0.
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from ..compat import octree_distance_swapped
from ..errors import ModelError
from ..tolerances import TOLERANCES
from .distance_queries import DistanceQueries
from .obstacles import Obstacle
from .reach import out_of_reach
from .robot import RobotModel

__all__ = ["Pair", "Proximity", "ProximitySnapshot", "clearance_gradients", "distance_request", "FEW_LEFT_OUT"]

#: with fewer pairs than this beyond a caller's use, :meth:`Proximity.compute` takes every pair's
#: witness points (sorting them out costs more than it saves)
FEW_LEFT_OUT = 8


def distance_request() -> coal.DistanceRequest:
    """A coal distance request with GJK and EPA at :attr:`Tolerances.distance` (coal's default
    1e-6 is noise at the scale of finite differences and of the shooting)."""
    request = coal.DistanceRequest()
    request.gjk_tolerance = request.epa_tolerance = TOLERANCES.distance
    return request


@dataclass(frozen=True)
class Pair:
    """One (collidable link, obstacle) pair, or one self pair (link a, link b), and the geometry
    pairs that make it up."""

    link: str  #: the collidable link; of a self pair, link a
    obstacle: str  #: the obstacle's name; of a self pair, link b
    obstacle_index: int  #: index into the obstacles; -1 for a self pair
    #: indices into the geometry model's collision pairs, one per pair of geometries
    collision_pairs: tuple[int, ...]
    kind: str = "obstacle"  #: "obstacle" or "self"
    #: of a link with several collision geometries, which one (its k-th): each is a pair of its own
    part: int | None = None

    @property
    def robot_side(self) -> str:
        """The link, or ``link#k`` for the k-th geometry of a link with several."""
        return self.link if self.part is None else f"{self.link}#{self.part}"

    @property
    def label(self) -> str:
        return f"{self.robot_side}-{self.obstacle}"


@dataclass(frozen=True)
class ProximitySnapshot:
    """The pairs at one configuration and time; arrays indexed by pair. For a self pair (a, b)
    the robot-side entries are link a's, the obstacle-side ones link b's: ``center`` is b's
    witness point and ``jacobian`` the relative J_a(x_a) - J_b(x_b), so that
    ``d clearance / dq = -normal^T jacobian`` for both kinds."""

    clearance: np.ndarray  #: (P,) model units, < 0 in penetration
    witness: np.ndarray  #: (P, 3) robot-side witness points x_k, world
    obstacle_witness: np.ndarray  #: (P, 3) obstacle-side witness points, world
    normal: np.ndarray  #: (P, 3) unit normals from the robot to the obstacle (from a to b)
    center: np.ndarray  #: (P, 3) obstacle centres c(t); of a self pair, b's witness point
    jacobian: np.ndarray  #: (P, 3, nv) Jacobians of the body-fixed points at x_k (self: relative)
    joint: np.ndarray  #: (P,) joint whose body carries the witness point
    geometry: np.ndarray  #: (P,) index of the link geometry nearest the obstacle
    #: (P,) joint whose body carries the obstacle-side witness point: 0 (the world) for obstacles
    other_joint: np.ndarray | None = None
    #: (P,) geometry index of the obstacle-side witness point (the obstacle's, or link b's)
    other_geometry: np.ndarray | None = None


def clearance_gradients(snapshot: ProximitySnapshot) -> np.ndarray:
    """``g_j = d d_j / dq = -n_j^T J_kj`` for every pair, (P, nv) model units per rad."""
    return -np.einsum("pi,pij->pj", snapshot.normal, snapshot.jacobian)


class Proximity:
    """Builds the robot-obstacle and self collision pairs once and evaluates them per step."""

    def __init__(
        self,
        robot: RobotModel,
        obstacles: Sequence[Obstacle],
        *,
        links: Sequence[str] | None = None,
        only: Sequence[str] | None = None,
        self_pairs: Sequence[tuple[str, str]] | None = None,
        reach_margin: float | None = None,
        broad_phase: bool = True,
    ) -> None:
        """Pairs of every link in ``links`` (default: all with collision geometry) with every
        obstacle, in that order, then the ``self_pairs`` (link a, link b) (default:
        ``robot.self_pairs``; ``()`` for none); with ``only``, just the pairs with these labels
        ("link-obstacle", "a-b"); with ``reach_margin`` (model units), without the link-obstacle
        pairs whose clearance exceeds it at every configuration (:mod:`redundancy.model.reach`);
        ``broad_phase`` False: every costly pair is queried at every step (module docstring)."""
        self.robot = robot
        self.obstacles = tuple(obstacles)
        self.links = tuple(self._checked_links(robot, links))
        self.reach_margin = reach_margin
        self.broad_phase = broad_phase
        #: labels of the link-obstacle pairs left out: out of reach by more than reach_margin
        self.out_of_reach: tuple[str, ...] = ()
        self._far = set() if reach_margin is None else out_of_reach(robot, self.obstacles, self.links, reach_margin)
        wanted = robot.self_pairs if self_pairs is None else self_pairs
        self.self_pairs = tuple(
            p for p in self._checked_self_pairs(robot, wanted) if only is None or f"{p[0]}-{p[1]}" in only
        )
        # The geometry model: the robot's collision geometry plus the obstacles, fixed to the
        # universe. GeometryData must be created after every pair is added (see notes).
        gm = robot.collision_model.copy()
        #: per obstacle, the geometry ids of its pieces in :attr:`geometry_model`
        self.obstacle_geometry_ids = [self._add_obstacle(gm, ob) for ob in self.obstacles]
        geometry = {}
        for gid, geom in enumerate(robot.collision_model.geometryObjects):
            geometry.setdefault(robot.model.frames[geom.parentFrame].name, []).append((gid, geom.parentJoint))
        pairs, joints, other_joints = self._obstacle_pairs(gm, geometry, only)
        self.obstacle_count = len(pairs)
        for a, b in self.self_pairs:
            indices = []
            for (ga, _), (gb, _) in itertools.product(geometry[a], geometry[b]):
                gm.addCollisionPair(pin.CollisionPair(ga, gb))  # a first: p1 on a, normal a -> b
                indices.append(len(gm.collisionPairs) - 1)
            pairs.append(Pair(a, b, -1, tuple(indices), kind="self"))
            joints.append(geometry[a][0][1])
            other_joints.append(geometry[b][0][1])
        self.pairs = tuple(pairs)
        labels = [p.label for p in pairs]
        if len(set(labels)) < len(labels):
            twice = next(label for label in labels if labels.count(label) > 1)
            raise ModelError(
                f"pair label {twice!r} is both an obstacle pair and a self pair: an obstacle is named like a link",
                field="obstacles",
            )
        self.pair_joints = np.array(joints, dtype=int)
        self.pair_other_joints = np.array(other_joints, dtype=int)
        self.pair_obstacles = np.array([p.obstacle_index for p in pairs], dtype=int)
        #: which pairs are robot-obstacle pairs (the first obstacle_count) and which self pairs
        self.obstacle_mask = np.arange(len(pairs)) < self.obstacle_count
        self.self_mask = ~self.obstacle_mask
        self.geometry_model = gm
        self.geometry_data = pin.GeometryData(gm)
        for request in self.geometry_data.distanceRequests:  # see distance_request()
            request.gjk_tolerance = request.epa_tolerance = TOLERANCES.distance
        self._prepare_evaluation()
        #: a request for one-off queries at the same tolerance (redundancy.kinematics.derivatives)
        self.request = distance_request()

    @staticmethod
    def _checked_links(robot: RobotModel, links: Sequence[str] | None) -> Sequence[str]:
        available = robot.collision_links
        if links is None:
            return available
        for i, link in enumerate(links):
            if link not in available:
                hint = (
                    f"links with collision geometry: {', '.join(available)}"
                    if available
                    else "the model has no collision geometry"
                )
                raise ModelError(
                    f"unknown or geometry-less link {link!r}; {hint}", field=f"robot.collidable_links[{i}]"
                )
        return links

    @staticmethod
    def _checked_self_pairs(robot: RobotModel, pairs) -> list[tuple[str, str]]:
        available = robot.collision_links
        out = []
        for i, pair in enumerate(pairs):
            a, b = pair
            if a == b or a not in available or b not in available:
                raise ModelError(
                    f"self pair ({a!r}, {b!r}) must name two different links with "
                    f"collision geometry: {', '.join(available)}",
                    field=f"self_pairs[{i}]",
                )
            out.append((a, b))
        return out

    @staticmethod
    def _add_obstacle(gm: pin.GeometryModel, obstacle: Obstacle) -> tuple[int, ...]:
        """The obstacle's pieces fixed to the universe: named as the obstacle, or
        ``name/piece<k>`` for several."""
        pieces = obstacle.pieces
        names = [obstacle.name] if len(pieces) == 1 else [f"{obstacle.name}/piece{k}" for k in range(len(pieces))]
        ids = []
        for name, piece in zip(names, pieces):
            if gm.existGeometryName(name):
                raise ModelError(f"obstacle name {name!r} is also a robot geometry name", field="obstacles")
            ids.append(gm.addGeometryObject(pin.GeometryObject(name, 0, 0, obstacle.placement(0.0), piece)))
        return tuple(ids)

    def _obstacle_pairs(self, gm, geometry, only):
        """(pairs, joints, other joints) of every (link geometry, obstacle), link-major: a link
        with several collision geometries makes one pair of each (``part``), so that no pair's
        witness point jumps from one geometry to another (its push would jump with it: a kink
        in the motion); an obstacle of several pieces (a decomposed mesh) stays one pair, its
        nearest piece taken."""
        pairs, joints = [], []
        for link in self.links:
            parts = geometry[link]
            for k, (gid, joint) in enumerate(parts):
                part = k if len(parts) > 1 else None
                for oi, (obstacle, oids) in enumerate(zip(self.obstacles, self.obstacle_geometry_ids)):
                    pair = Pair(link, obstacle.name, oi, (), part=part)
                    if only is not None and pair.label not in only:
                        continue
                    if (link, obstacle.name) in self._far:
                        self.out_of_reach += (pair.label,)
                        continue
                    indices = []
                    for oid in oids:
                        gm.addCollisionPair(pin.CollisionPair(gid, oid))  # robot first: p1 on the robot
                        indices.append(len(gm.collisionPairs) - 1)
                    pairs.append(dataclasses.replace(pair, collision_pairs=tuple(indices)))
                    joints.append(joint)
        return pairs, joints, [0] * len(pairs)

    def _support_masks(self, joints) -> np.ndarray:
        """(len(joints), nv): 1 on the velocity columns of the joints supporting each joint's body."""
        model = self.robot.model
        masks = np.zeros((len(joints), self.robot.nv))
        for i, j in enumerate(joints):
            for s in model.supports[int(j)]:
                if s > 0:
                    v = model.idx_vs[s]
                    masks[i, v : v + model.nvs[s]] = 1.0
        return masks

    def _prepare_evaluation(self) -> None:
        """The constant arrays of :meth:`compute`."""
        n, gm = self.obstacle_count, self.geometry_model
        #: (geometry id, obstacle index) of every piece of the obstacles that move: placed at c(t) per query
        self._moving = [
            (gid, i)
            for i, (ids, ob) in enumerate(zip(self.obstacle_geometry_ids, self.obstacles))
            if ob.moving
            for gid in ids
        ]
        #: per pair, 1 on the velocity columns of the joints supporting its link, else 0
        self._pair_masks = self._support_masks(self.pair_joints)
        self._row_masks = self._pair_masks[:, None, :]  # (P, 1, nv), for the (P, 3, nv) J_k
        #: the same for link b of the self pairs, (S, 1, nv)
        self._other_row_masks = self._support_masks(self.pair_other_joints[n:])[:, None, :]
        # J_ang x p row by row: row r = J[a_r] p[b_r] - J[c_r] p[d_r] (rows 3-5 of J: wx, wy, wz)
        self._cross_rows = (np.array([4, 5, 3]), np.array([5, 3, 4]))
        self._cross_second, self._cross_first = np.array([2, 0, 1]), np.array([1, 2, 0])
        self._static_centers = np.array([ob.center_at(0.0) for ob in self.obstacles]).reshape(-1, 3)[
            self.pair_obstacles[:n]
        ]
        self._pair_indices = [p.collision_pairs for p in self.pairs]
        self._first_pairs = np.array([ix[0] for ix in self._pair_indices], dtype=int)
        self._queries = DistanceQueries(
            gm,
            self.geometry_data,
            self._pair_indices,
            moving=[g for g, _ in self._moving],
            margin=TOLERANCES.broad_phase * self.robot.reach,
            broad_phase=self.broad_phase,
        )
        #: the distance results, one per collision pair: coal rewrites them in place per query
        self._results = self._queries.results
        #: per pair, the obstacle it is with, or one group past the obstacles for every self pair
        self.groups = np.where(self.obstacle_mask, self.pair_obstacles, len(self.obstacles))
        self._robot_geometry = np.array([cp.first for cp in gm.collisionPairs], dtype=int)
        self._other_geometry = np.array([cp.second for cp in gm.collisionPairs], dtype=int)
        #: per collision pair: coal gives its points and normal octree first (put back in compute)
        swaps = octree_distance_swapped()
        self._swapped = np.array(
            [swaps and isinstance(gm.geometryObjects[cp.second].geometry, coal.OcTree) for cp in gm.collisionPairs],
            dtype=bool,
        )
        self._any_swapped = bool(self._swapped.any())

    @property
    def size(self) -> int:
        return len(self.pairs)

    def restricted(self, labels: Sequence[str]) -> Proximity:
        """The same scene with only the pairs labelled ``labels`` (in this one's order)."""
        return Proximity(
            self.robot,
            self.obstacles,
            links=self.links,
            only=tuple(labels),
            self_pairs=self.self_pairs,
            reach_margin=self.reach_margin,
            broad_phase=self.broad_phase,
        )

    def compute(self, state, t: float = 0.0, *, beyond: float | np.ndarray | None = None) -> ProximitySnapshot:
        """Distances, witness points, normals and point Jacobians at the configuration of
        ``state`` (a :class:`~redundancy.kinematics.state.KinematicState`, updated) and time t (s).
        ``beyond`` (model units; one, or one per pair): the caller has no use for a pair at or
        above this clearance (a local scheme's influence distance): such a pair's clearance is
        exact, or a lower bound above it for a costly pair the broad phase left out, and its
        witness points are NaN, its normal and Jacobian 0 (it pushes nothing)."""
        robot, data = self.robot, state.data  # data.J from state.update (computeJointJacobians)
        centers = self._place(state, t)
        P, n = len(self.pairs), self.obstacle_count
        if P == 0:
            empty = np.empty((0, 3))
            none = np.empty(0, dtype=int)
            return ProximitySnapshot(
                np.empty(0),
                empty,
                empty,
                empty,
                empty,
                np.empty((0, 3, robot.nv)),
                self.pair_joints,
                none,
                self.pair_other_joints,
                none,
            )
        clearance, nearest, _ = self._queries.run(beyond=beyond)
        near = None if beyond is None else np.flatnonzero(clearance < beyond)
        if near is not None and P - near.size < FEW_LEFT_OUT:  # taking every pair's points costs less
            near = None
        best_pairs = nearest if near is None else [nearest[p] for p in near]
        results = self._results
        chosen = [results[c] for c in best_pairs]  # per pair, the distance result of its geometry pair nearest
        witness = np.array([res.getNearestPoint1() for res in chosen])
        obstacle_witness = np.array([res.getNearestPoint2() for res in chosen])
        normal = np.array([res.normal for res in chosen])
        if self._any_swapped and (swapped := self._swapped[best_pairs]).any():
            witness[swapped], obstacle_witness[swapped] = obstacle_witness[swapped], witness[swapped].copy()
            normal[swapped] *= -1.0
        if self._moving:
            center = np.array(centers).reshape(-1, 3)[self.pair_obstacles[:n]]
        else:
            center = self._static_centers.copy()
        if near is None:
            jacobian = self._point_jacobians(data.J, witness, self._row_masks)
            if n < P:  # self pairs: centre at b's witness point, J_a(x_a) - J_b(x_b)
                jacobian[n:] -= self._point_jacobians(data.J, obstacle_witness[n:], self._other_row_masks)
        else:  # the pairs beyond: no points, no push
            witness, obstacle_witness, normal, jacobian, best_pairs = self._only(
                near, witness, obstacle_witness, normal, best_pairs, data.J
            )
        if n < P:
            center = np.concatenate([center, obstacle_witness[n:]])
        geometry = self._robot_geometry[best_pairs]
        other_geometry = self._other_geometry[best_pairs]  # the obstacle's nearest piece, or link b's
        return ProximitySnapshot(
            clearance,
            witness,
            obstacle_witness,
            normal,
            center,
            jacobian,
            self.pair_joints,
            geometry,
            self.pair_other_joints,
            other_geometry,
        )

    def _only(self, near: np.ndarray, witness, obstacle_witness, normal, best_pairs, Jw):
        """The snapshot's arrays over every pair from those of the pairs ``near`` (the others: NaN
        points, zero normal and Jacobian, their first collision pair)."""
        P, n = len(self.pairs), self.obstacle_count
        shape = (P, 3)
        witness = _scattered(np.full(shape, np.nan), near, witness.reshape(-1, 3))
        obstacle_witness = _scattered(np.full(shape, np.nan), near, obstacle_witness.reshape(-1, 3))
        normal = _scattered(np.zeros(shape), near, normal.reshape(-1, 3))
        jacobian = np.zeros((P, 3, self.robot.nv))
        if near.size:
            jacobian[near] = self._point_jacobians(Jw, witness[near], self._row_masks[near])
            own = near[near >= n]  # self pairs: J_a(x_a) - J_b(x_b)
            if own.size:
                jacobian[own] -= self._point_jacobians(Jw, obstacle_witness[own], self._other_row_masks[own - n])
        best = _scattered(self._first_pairs.copy(), near, np.asarray(best_pairs, dtype=int))
        return witness, obstacle_witness, normal, jacobian, best

    def clearances(
        self, state, t: float = 0.0, *, beyond: float | np.ndarray | None = None, groups: np.ndarray | None = None
    ) -> np.ndarray:
        """(P,) the clearance of every pair at the configuration of ``state`` and time t (s), model
        units, as :meth:`compute` gives it, without witness points or Jacobians. With ``beyond``
        (one, or one per pair: below it every value is exact) or ``groups`` ((P,) int labels, e.g.
        :attr:`groups`: each obstacle's pairs, the self pairs: each group's least value is exact),
        a costly pair the broad phase rules out reads its lower bound
        (:mod:`redundancy.model.distance_queries`)."""
        self._place(state, t)
        if not self.pairs:
            return np.empty(0)
        return self._queries.run(beyond=beyond, groups=groups)[0]

    def _place(self, state, t: float) -> list | None:
        """The geometry placements at ``state`` and time t; the obstacle centres c(t) if any moves."""
        gm, gd = self.geometry_model, self.geometry_data
        pin.updateGeometryPlacements(self.robot.model, state.data, gm, gd)
        if not self._moving:
            return None
        centers = [ob.center_at(t) for ob in self.obstacles]  # c(t) once per obstacle
        for gid, i in self._moving:
            gd.oMg[gid] = pin.SE3(self.obstacles[i].rotation, centers[i])  # = placement(t)
        return centers

    def _point_jacobians(self, Jw: np.ndarray, points: np.ndarray, row_masks: np.ndarray) -> np.ndarray:
        """(len(points), 3, nv): the world Jacobian data.J (spatial velocity at the world origin)
        moved to each point, J_lin + J_ang x p column by column, on the columns of the joints
        that move its body: rows (x, y, z) of J_lin + (wy pz - wz py, wz px - wx pz, wx py - wy px)."""
        first, second = self._cross_rows
        p_first = points.take(self._cross_second, axis=1)[:, :, None]
        p_second = points.take(self._cross_first, axis=1)[:, :, None]
        return (Jw[:3] + (Jw.take(first, axis=0) * p_first - Jw.take(second, axis=0) * p_second)) * row_masks


def _scattered(into: np.ndarray, rows, values: np.ndarray) -> np.ndarray:
    """``into`` with ``values`` at ``rows`` (``into`` is written)."""
    into[rows] = values
    return into
