"""The broad phase: a lower bound on a pair's clearance at one step, from bounding volumes placed by the kinematics.

Every geometry is held by two simple volumes in its own frame (model units):

* a *rounded segment* (a segment a-b grown by a radius r): a sphere's centre and radius, a
  capsule's axis and radius, a cylinder's axis and radius, a box's longest axis grown by the
  half diagonal of the other two; any other shape (a convex, a mesh, an octree) the longest
  axis of its local AABB grown the same way;
* a *rounded box* (a box of half extents h about a centre, grown by a radius rho): a sphere is a
  point grown by its radius, a capsule its axis grown by its radius, any other shape its local
  AABB (a cylinder's is (R, R, L/2)).

Two spheres or capsules are apart by the distance between their segments less both radii
(closed form: :func:`segment_distances`): their clearance itself. For any other pair one side is
sampled, K points p_k evenly spaced on its segment (spacing |ab| / (K - 1)), and measured against
the other side's box in that box's frame, ``dist(p, box) = |max(|p - c| - h, 0)|``. Along the
segment that distance is 1-Lipschitz in arc length, so

    lower = min_k dist(p_k, box) - r - rho - |ab| / (2 (K - 1))

bounds the distance between the volumes, and so between the shapes, from below wherever it is
positive (the volumes are then apart; a value <= 0 bounds nothing and is never used to leave a
pair out). The side sampled is the one whose segment loses less (a sphere's nothing). A pair of
several geometry pairs (an obstacle's pieces) takes the least bound over them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

__all__ = ["BroadPhase", "SAMPLES", "Volumes", "volumes", "segment_distances"]

#: points sampled on each segment: the lower bound loses at most |ab| / (2 (SAMPLES - 1))
SAMPLES = 9
_ZERO = np.zeros(3)


@dataclass
class Volumes:
    """A geometry's bounding volumes in its frame (the module docstring)."""

    a: np.ndarray  #: the segment's ends
    b: np.ndarray
    radius: float  #: r, the segment's radius
    center: np.ndarray  #: the box's centre
    half: np.ndarray  #: h, its half extents
    rho: float = 0.0  #: its radius
    thickness: float = 0.0  #: how far the shape itself reaches about the segment (a sphere's, capsule's radius)
    bounded: bool = True  #: False for a shape with no finite AABB (a half space): its pairs always stay

    @property
    def sampling_loss(self) -> float:
        """What sampling this segment costs a lower bound, beyond the shape's own thickness."""
        return float(np.linalg.norm(self.b - self.a)) / (2 * (SAMPLES - 1)) + self.radius - self.thickness


def volumes(geometry: coal.CollisionGeometry) -> Volumes:
    """The bounding volumes of a coal shape, in its frame."""
    if isinstance(geometry, coal.Sphere):
        r = float(geometry.radius)
        return Volumes(_ZERO, _ZERO, r, _ZERO, _ZERO, r, r)
    if isinstance(geometry, coal.Capsule):
        r, axis = float(geometry.radius), np.array([0.0, 0.0, float(geometry.halfLength)])
        return Volumes(-axis, axis, r, _ZERO, axis, r, r)
    if isinstance(geometry, coal.Cylinder):
        r, hl = float(geometry.radius), float(geometry.halfLength)
        axis = np.array([0.0, 0.0, hl])
        return Volumes(-axis, axis, r, _ZERO, np.array([r, r, hl]))
    if isinstance(geometry, coal.Box):
        return _box_volumes(_ZERO, np.asarray(geometry.halfSide, dtype=float))
    geometry.computeLocalAABB()
    low, high = np.asarray(geometry.aabb_local.min_, dtype=float), np.asarray(geometry.aabb_local.max_, dtype=float)
    if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high)) and np.all(np.abs(high - low) < 1e300)):
        return Volumes(_ZERO, _ZERO, 0.0, _ZERO, _ZERO, bounded=False)
    return _box_volumes(0.5 * (low + high), 0.5 * (high - low))


def _box_volumes(center: np.ndarray, half: np.ndarray) -> Volumes:
    """A box's volumes: its longest axis grown by the half diagonal of the others; itself."""
    longest = int(np.argmax(half))
    axis = np.zeros(3)
    axis[longest] = half[longest]
    return Volumes(center - axis, center + axis, float(np.linalg.norm(np.delete(half, longest))), center, half)


class BroadPhase:
    """Lower bounds per pair at the placements of one GeometryData ``geometry_data`` of
    ``geometry_model``; ``pairs``: per pair, the indices of its collision pairs (the bound takes
    the least over them); ``moving``: the ids of geometries fixed to the world whose placement the
    caller sets per query (moving obstacles): read from the data, as the robot's are, at each
    :meth:`bounds`."""

    def __init__(
        self,
        geometry_model: pin.GeometryModel,
        geometry_data: pin.GeometryData,
        pairs: Sequence[Sequence[int]],
        *,
        moving: Sequence[int] = (),
    ) -> None:
        self.size = len(pairs)
        self._starts = np.concatenate([[0], np.cumsum([len(p) for p in pairs])[:-1]]).astype(int)
        objects = geometry_model.geometryObjects
        collision = [int(c) for p in pairs for c in p]
        first = [int(geometry_model.collisionPairs[c].first) for c in collision]
        second = [int(geometry_model.collisionPairs[c].second) for c in collision]
        ids = sorted(set(first) | set(second))
        index = {g: i for i, g in enumerate(ids)}
        shapes = [volumes(objects[g].geometry) for g in ids]
        #: per geometry of the table: its frame in the world (updated per query for the dynamic ones)
        self._frames = np.array([objects[g].placement.homogeneous for g in ids])
        dynamic = set(moving) | {g for g in ids if int(objects[g].parentJoint) > 0}
        self._dynamic = np.array([index[g] for g in ids if g in dynamic], dtype=int)
        self._views = [geometry_data.oMg[g] for g in ids if g in dynamic]  # views into the data
        #: per geometry, its segment's ends and its box's centre as homogeneous columns, its frame's
        self._points = np.array([np.column_stack([np.append(v, 1.0) for v in (s.a, s.b, s.center)]) for s in shapes])
        radius = np.array([s.radius for s in shapes])
        first_ = np.array([index[g] for g in first], dtype=int)
        second_ = np.array([index[g] for g in second], dtype=int)
        round_ = np.array([isinstance(objects[g].geometry, (coal.Sphere, coal.Capsule)) for g in ids], dtype=bool)
        both = round_[first_] & round_[second_]
        # spheres and capsules against each other: the distance between their segments, closed form
        self._round = np.flatnonzero(both)
        self._round_ids = (first_[both], second_[both])
        self._round_radius = radius[first_[both]] + radius[second_[both]]
        # any other: the side whose segment loses less sampled against the other side's box
        boxed = ~both
        self._boxed = np.flatnonzero(boxed)
        loss = np.array([s.sampling_loss for s in shapes])
        swap = loss[second_] < loss[first_]
        x, y = np.where(swap, second_, first_)[boxed], np.where(swap, first_, second_)[boxed]
        self._boxed_ids = (x, y)
        self._steps = np.linspace(0.0, 1.0, SAMPLES)
        spacing = np.linalg.norm(self._points[:, :3, 1] - self._points[:, :3, 0], axis=1) / (2 * (SAMPLES - 1))
        rho = np.array([s.rho for s in shapes])
        bounded = np.array([s.bounded for s in shapes], dtype=bool)
        self._half = np.array([s.half for s in shapes]).reshape(-1, 3)[y].T[:, :, None]  # (3, B, 1)
        self._offset = radius[x] + rho[y] + spacing[x]
        self._unbounded = self._boxed[~(bounded[x] & bounded[y])]
        self._geometry_pairs = len(first_)

    def bounds(self) -> np.ndarray:
        """(P,) model units: a lower bound on each pair's clearance at the data's current
        placements, where it is positive."""
        frames = self._frames
        if self._views:
            frames = frames.copy()
            frames[self._dynamic] = [view.homogeneous for view in self._views]
        world = (frames @ self._points)[:, :3, :].transpose(2, 1, 0)  # (3 points, 3 axes, N): a, b, box centre
        lower = np.empty(self._geometry_pairs)
        if self._round.size:
            f, g = self._round_ids
            lower[self._round] = (
                segment_distances(world[0][:, f], world[1][:, f], world[0][:, g], world[1][:, g]) - self._round_radius
            )
        if self._boxed.size:
            x, y = self._boxed_ids
            a, ab = world[0][:, x], world[1][:, x] - world[0][:, x]
            # the sampled segment in the measured box's frame: u + s v, s in [0, 1]
            u, v = np.einsum("bji,kjb->kib", frames[y, :3, :3], np.stack([a - world[2][:, y], ab]))
            outside = np.maximum(np.abs(u[:, :, None] + v[:, :, None] * self._steps) - self._half, 0.0)  # (3, B, K)
            lower[self._boxed] = np.sqrt((outside * outside).sum(axis=0)).min(axis=1) - self._offset
            if self._unbounded.size:
                lower[self._unbounded] = -np.inf
        return np.minimum.reduceat(lower, self._starts)


def segment_distances(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """The distance between segments p1-q1 and p2-q2, column by column of (3, n) arrays (a
    segment may be a point), by the closest points' parameters s, t in [0, 1] (C. Ericson,
    Real-Time Collision Detection, 2005, 5.1.9)."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e = (d1 * d1).sum(axis=0), (d2 * d2).sum(axis=0)
    b, c, f = (d1 * d2).sum(axis=0), (d1 * r).sum(axis=0), (d2 * r).sum(axis=0)
    a_, e_ = np.where(a > 0.0, a, 1.0), np.where(e > 0.0, e, 1.0)  # a point: its parameter 0
    denominator = a * e - b * b
    s = np.where(
        denominator > 0.0, np.clip((b * f - c * e) / np.where(denominator > 0.0, denominator, 1.0), 0.0, 1.0), 0.0
    )
    s = np.where(e > 0.0, s, np.clip(-c / a_, 0.0, 1.0))
    t = (b * s + f) / e_
    s = np.where(t < 0.0, np.clip(-c / a_, 0.0, 1.0), np.where(t > 1.0, np.clip((b - c) / a_, 0.0, 1.0), s))
    t = np.clip(t, 0.0, 1.0)
    gap = r + d1 * s - d2 * t
    return np.sqrt((gap * gap).sum(axis=0))
