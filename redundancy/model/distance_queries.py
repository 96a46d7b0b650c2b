"""The distance queries of a scene's pairs, each run only where its caller needs it.

A pair (a link geometry with an obstacle's pieces, or the geometries of two links) is a group of
coal geometry pairs of one Pinocchio GeometryData; its clearance is the least over them. Coal
answers a query between primitives or convex shapes in about a microsecond or less (closed
forms, GJK): those run all at once (``pinocchio.computeDistances``), every step, and a caller
takes from them only the witness points it needs (:class:`~.proximity.Proximity`). A query
against a mesh's triangles (a BVH) or a point cloud's octree costs coal tens to hundreds of
microseconds, and a decomposed mesh of many pieces one per piece: such *costly* pairs (estimated
cost COSTLY_COST or more, in convex queries: a BVH or octree side counts BVH_COST, any other
geometry pair 1) stay switched off in the data and run one by one, and where the caller says
what it needs (``beyond``: below this clearance it needs every value exactly; ``groups``: of
these pairs it needs only the least), only where the broad phase
(:mod:`redundancy.model.broad_phase`) cannot rule them out: least lower bound first, a costly
pair whose bound exceeds, by the margin, 0, ``beyond`` and the least clearance found so far in
its group (its cheap pairs' exact values, then the costly ones queried) is not queried and reads
that bound. So every value below ``beyond`` and every group's least is exact. The broad phase
is built only where the costly pairs' estimate reaches BROAD_PHASE_COST (its own cost per step,
in the same units). A costly pair left out keeps the
GJK warm start of its last query, so its later answers can move in their last digits (within
coal's tolerance); the cheap pairs' answers never change.

Coal's EPA can fail on a cylinder: a capsule deep inside one, near its axis, at an EPA tolerance
of 1e-9, where every face of the EPA polytope is dropped (the origin projects outside each by
more than the tolerance) and coal reports -DBL_MAX, with witness points +-DBL_MAX / 2 and a
cached GJK guess of that size. An answer below minus the two shapes' bounding radii (no
penetration is deeper: :func:`redundancy.compat.deepest_penetration`) or not finite is queried
again with the cached guess reset, at the looser EPA_FALLBACK tolerances in turn.
"""

from __future__ import annotations

from collections.abc import Sequence

import coal
import numpy as np
import pinocchio as pin

from ..compat import EPA_FALLBACK, deepest_penetration
from ..errors import SolveError
from .broad_phase import BroadPhase

__all__ = ["DistanceQueries", "BVH_COST", "COSTLY_COST", "BROAD_PHASE_COST"]

#: what a query against a BVH mesh or an octree costs coal, in convex queries (about 1 us each)
BVH_COST = 20
#: the estimated cost from which a pair is queried alone, where needed
COSTLY_COST = 8
#: the costly pairs' estimated cost from which the broad phase pays for its bounds
BROAD_PHASE_COST = 40


def _is_bvh(geometry) -> bool:
    return isinstance(geometry, (coal.BVHModelBase, coal.OcTree, coal.HeightFieldOBBRSS, coal.HeightFieldAABB))


class DistanceQueries:
    """The queries of ``pairs`` (per pair, the indices of its collision pairs in
    ``geometry_model``) in ``geometry_data``, by the module docstring; ``moving``: geometry ids of
    the obstacles the caller places per query; ``margin`` (model units): how far a lower bound
    must clear what a caller needs; ``broad_phase``: False runs every query (the costly ones one
    by one still)."""

    def __init__(
        self,
        geometry_model: pin.GeometryModel,
        geometry_data: pin.GeometryData,
        pairs: Sequence[Sequence[int]],
        *,
        moving: Sequence[int] = (),
        margin: float = 0.0,
        broad_phase: bool = True,
    ) -> None:
        self.geometry_model, self.geometry_data = geometry_model, geometry_data
        self.pairs = [tuple(int(c) for c in p) for p in pairs]
        self.margin = float(margin)
        objects = geometry_model.geometryObjects
        links = [(objects[cp.first].geometry, objects[cp.second].geometry) for cp in geometry_model.collisionPairs]
        #: the results, one per collision pair: coal rewrites them in place per query
        self.results = list(geometry_data.distanceResults)
        #: per collision pair, the least clearance coal can truly answer (deepest_penetration)
        self.floors = np.array([-deepest_penetration(a, b) for a, b in links])
        cost = [sum(BVH_COST if _is_bvh(links[c][0]) or _is_bvh(links[c][1]) else 1 for c in p) for p in self.pairs]
        costly = np.array([c >= COSTLY_COST for c in cost], dtype=bool)
        #: the pairs queried one by one, where needed
        self.costly = np.flatnonzero(costly)
        self._cheap = np.flatnonzero(~costly)
        self._cheap_pairs = [c for p in self._cheap for c in self.pairs[p]]
        cheap = set(self._cheap_pairs)
        for c in range(len(links)):  # computeDistances runs the cheap pairs' queries alone
            if c not in cheap:
                geometry_data.deactivateCollisionPair(c)
        self._cheap_lists = [self.pairs[p] for p in self._cheap]
        #: per cheap pair, the least clearance any of its geometry pairs can truly have
        self._cheap_floors = np.array([self.floors[list(ix)].min() for ix in self._cheap_lists])
        self._floor_sum = float(self._cheap_floors.sum())  # no answers that all hold can sum below it
        #: every cheap pair has one geometry pair: its value is its clearance
        self._single = len(self._cheap_pairs) == len(self._cheap)
        self._firsts = [p[0] for p in self.pairs]
        self.broad = None
        if broad_phase and sum(cost[p] for p in self.costly) >= BROAD_PHASE_COST:
            self.broad = BroadPhase(geometry_model, geometry_data, [self.pairs[p] for p in self.costly], moving=moving)

    @property
    def size(self) -> int:
        return len(self.pairs)

    def run(
        self, *, beyond: float | np.ndarray | None = None, groups: np.ndarray | None = None
    ) -> tuple[np.ndarray, list, np.ndarray | None]:
        """(clearance (P,), nearest, far): every pair's clearance at the data's placements, model
        units, the collision pair nearest of each (a pair left out: its first), and which costly
        pairs were left out (None: none), whose clearance is their lower bound (module docstring:
        ``beyond`` one value or one per pair, ``groups`` (P,) int labels)."""
        if self._cheap_pairs:
            pin.computeDistances(self.geometry_model, self.geometry_data)
        values, best = self._cheap_nearest()
        if not self.costly.size:
            return values, best, None
        clearance, nearest = np.empty(self.size), list(self._firsts)
        clearance[self._cheap] = values
        for p, c in zip(self._cheap, best):
            nearest[p] = c
        if self.broad is not None and (beyond is not None or groups is not None):
            return clearance, nearest, self._bounded(clearance, nearest, beyond, groups)
        for p in self.costly:
            self._exact(p, clearance, nearest)
        return clearance, nearest, None

    def _bounded(self, clearance: np.ndarray, nearest: list, beyond, groups) -> np.ndarray | None:
        """The costly pairs queried, least lower bound first, where the bound does not clear, by
        the margin, 0, ``beyond`` and the least clearance found so far in their group (its cheap
        pairs' to begin with); the others read their bound (written into ``clearance``). (P,)
        which were left out, or None."""
        lower = self.broad.bounds()
        limit = np.zeros(self.costly.size)
        if beyond is not None:
            limit = np.maximum(np.broadcast_to(beyond, (self.size,))[self.costly], 0.0)
        least = None
        if groups is not None:
            least = np.full(int(groups.max()) + 1, np.inf)
            np.minimum.at(least, groups[self._cheap], clearance[self._cheap])
        far = np.zeros(self.size, dtype=bool)
        for i in np.argsort(lower, kind="stable"):
            p = int(self.costly[i])
            bar = limit[i] if least is None else max(limit[i], least[groups[p]])
            if lower[i] > bar + self.margin:
                far[p], clearance[p] = True, lower[i]
                continue
            self._exact(p, clearance, nearest)
            if least is not None:
                least[groups[p]] = min(least[groups[p]], clearance[p])
        return far if far.any() else None

    def least(self) -> float:
        """The least clearance over every pair (model units, exact; inf without pairs): the
        cheap pairs' through computeDistances' nearest, the costly ones least lower bound first
        until the bound clears 0 and the least found."""
        nearest = pin.computeDistances(self.geometry_model, self.geometry_data) if self._cheap_pairs else None
        least = np.inf
        if nearest is not None and nearest < len(self.results):
            least = self.results[nearest].min_distance
            if not least >= self.floors[nearest]:  # an impossible answer: every cheap one checked
                least = float(self._cheap_nearest()[0].min())
        if not self.costly.size:
            return float(least)
        lower = self.broad.bounds() if self.broad is not None else np.full(self.costly.size, -np.inf)
        for i in np.argsort(lower, kind="stable"):
            if lower[i] > max(least, 0.0) + self.margin:  # the rest lie farther
                break
            least = min(least, min(self._query(c) for c in self.pairs[int(self.costly[i])]))
        return float(least)

    def _exact(self, p: int, clearance: np.ndarray, nearest: list) -> None:
        """Costly pair ``p`` queried, geometry pair by geometry pair, into ``clearance`` and ``nearest``."""
        distances = [self._query(c) for c in self.pairs[p]]
        k = int(np.argmin(distances))
        clearance[p], nearest[p] = distances[k], self.pairs[p][k]

    def _cheap_nearest(self) -> tuple[np.ndarray, list]:
        """(clearance, collision pair nearest) of each cheap pair after computeDistances, any
        impossible answer queried again."""
        results = self.results
        if self._single:
            best = self._cheap_pairs
            found = [results[c].min_distance for c in best]
        else:
            best, found = [], []
            for indices in self._cheap_lists:
                nearest, least = indices[0], results[indices[0]].min_distance
                for c in indices[1:]:
                    distance = results[c].min_distance
                    if distance < least:
                        nearest, least = c, distance
                best.append(nearest)
                found.append(least)
        values = np.array(found)
        # not finite, or deeper than any two such shapes can be: the sum (one float sum) catches -DBL_MAX and NaN
        if not sum(found) >= self._floor_sum and not (values >= self._cheap_floors).all():
            best = list(best)
            for i in np.flatnonzero(~(values >= self._cheap_floors)):
                distances = [
                    results[c].min_distance if results[c].min_distance >= self.floors[c] else self._requery(c)
                    for c in self._cheap_lists[i]
                ]
                k = int(np.argmin(distances))
                values[i], best[i] = distances[k], self._cheap_lists[i][k]
        return values, best

    def _query(self, c: int) -> float:
        pin.computeDistance(self.geometry_model, self.geometry_data, c)
        distance = self.results[c].min_distance
        return distance if distance >= self.floors[c] else self._requery(c)

    def _requery(self, c: int) -> float:
        """Collision pair ``c`` queried again with the cached GJK guess reset, at EPA_FALLBACK
        tolerances in turn, until its answer is possible (module docstring)."""
        request, result = self.geometry_data.distanceRequests[c], self.results[c]
        kept = request.epa_tolerance
        for tolerance in EPA_FALLBACK:
            if result.min_distance >= self.floors[c]:
                break
            request.epa_tolerance = tolerance
            request.cached_gjk_guess = np.array([1.0, 0.0, 0.0])  # the failed query's is +-DBL_MAX
            request.cached_support_func_guess = np.zeros(2, dtype=np.int32)
            pin.computeDistance(self.geometry_model, self.geometry_data, c)
        request.epa_tolerance = kept
        if not result.min_distance >= self.floors[c]:
            raise SolveError(
                f"coal's distance query of collision pair {c} failed at every EPA tolerance "
                f"tried ({result.min_distance:g})"
            )
        return result.min_distance
