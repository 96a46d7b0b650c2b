"""Clutter problems: 3-8 obstacles of mixed shapes around a line, polyline or arc path, two or
more of them hit by least norm, feasible by construction (``--scene clutter``).

Built as the one-sphere problems (redundancy.harness.generate: the start, least norm, the
witness), with these differences:

1. the hand's path is a line, a polyline of two legs (bent by 4-8 deg: a sharper corner at
   0.3 m/s asks more than the arms' accelerations) or an arc (radius 0.15-0.30 m), each 0.3 m
   long in 100 segments and 1 s; every path point stays >= 0.1 m above the base plane;
2. the obstacles are spheres, boxes, capsules and meshes (convex polyhedra written beside the
   YAML as OBJ files, loaded as their hulls), drawn in turn: ``hits`` of them (2 or 3) where
   least norm drives a collidable link 1-4 cm into them (placed as the sphere is, then moved
   along the placement direction by bisection until the penetration is the one drawn), the
   others near least norm's links (0-10 cm from one of them at a random path point) but not hit
   by it (its clearance >= 5 mm);
3. every obstacle keeps the one-sphere rules (least norm's deepest point within 15-85 % of the
   path for a hit, the start >= 3 cm and the hand's path >= 10 cm from it, above the base plane,
   least norm's links that are not collidable at the clearance target) and >= 2 cm from every
   other obstacle; the witness keeps the clearance target from all of them with every link.

Distances are coal's (the library's distance request) between the link geometry and the
obstacle's shape. The problem written is then checked through the library: least norm's
clearance to each obstacle (every link, as the verdict measures it) must agree with ours to
1e-6 m, and the witness must pass the whole verdict (redundancy.solver.checks) at the
clearance target; else it is drawn again.
"""

from __future__ import annotations

import collections
import dataclasses
import math
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
from scipy.spatial import ConvexHull

from ..io.build import load
from ..model.obstacle_files import geometry_points, mesh_obstacle
from ..model.obstacles import Obstacle, make_obstacle
from ..model.paths import arc_points, polyline_points
from ..model.proximity import distance_request
from ..schemes import make_scheme
from ..solver.checks import check_motion
from .generate import DrawnPath, GeneratedProblem, _draw_step, _ee_point, _Generator
from .robots import (
    DEPTH_RANGE,
    FLOOR_HEIGHT,
    INTERIOR,
    PATH_CLEARANCE,
    RADIUS_RANGE,
    START_CLEARANCE,
)
from .scene_text import _line_block, _num, _robot_block, _scene_text, _timing, _vec
from .witness import _null_displacement

__all__ = ["ClutterGenerator", "SHAPES"]

SHAPES = ("sphere", "box", "capsule", "mesh")
OBSTACLE_COUNT = (3, 8)  #: obstacles per problem, both ends included
HIT_COUNT = (2, 3)  #: of them hit by least norm
#: m: the penetration aimed at where a hit is placed (shallower than the sphere's DEPTH_DRAW: least
#: norm's other path points go deeper into a larger shape)
HIT_DEPTH_DRAW = (0.012, 0.025)
NEAR_DRAW = (0.0, 0.10)  #: m: a near obstacle's distance from least norm's link where it is placed
NEAR_CLEARANCE = 0.005  #: m: least norm's clearance from a near obstacle (it is not hit)
OBSTACLE_GAP = 0.02  #: m between obstacles
TAKEN = 0.06  #: m: no obstacle is placed from a point this near a placed one's bounding sphere
BOX_EDGE = (0.04, 0.14)  #: m, each full edge
CAPSULE_RADIUS = (0.02, 0.05)  #: m
CAPSULE_LENGTH = (0.06, 0.20)  #: m between the caps' centres
MESH_SEMI_AXES = (0.03, 0.07)  #: m: the ellipsoid the mesh's 14 vertices are drawn on
MESH_VERTICES = 14
BEND_DEG = (4.0, 8.0)  #: a polyline's turn at its corner, deg
ARC_RADIUS = (0.15, 0.30)  #: m
WITNESS_REACH = (0.4, 0.8)  #: rad: the witness's largest null-space displacement
ROOM_POINTS = 3  #: points per collidable link and path point where obstacles may be placed
ROOM_STRIDE = 2  #: the witness's path points read for the room: every second
#: m: a hit is placed where least norm's link surface (its axis + its radius) can stand out of
#: the witness's swept geometry by the deepest draw + the clearance target + WITNESS_ROOM
WITNESS_ROOM = 0.02
OBSTACLE_TRIES = 40  #: placements per obstacle before the set is drawn again
BISECTIONS = 40


@dataclass
class _Placed:
    """One obstacle of a drawn set, with what the rules measured of it (model units)."""

    obstacle: Obstacle
    entry: str  #: its line of the YAML's obstacles:
    hit: bool
    least_norm: float  #: least norm's clearance, every link
    witness: float
    start: float
    path: float
    least_norm_link: str = ""
    least_norm_step: int = -1
    mesh: Path | None = None  #: the scratch OBJ of a mesh


@dataclass(frozen=True)
class _Room:
    """Points on least norm's links where an obstacle may be placed, with their steps, links,
    the witness's nearest link point and the draw's probabilities."""

    steps: np.ndarray
    links: np.ndarray
    points: np.ndarray
    nearest: np.ndarray
    weights: np.ndarray  #: for a hit
    near_weights: np.ndarray  #: for a near obstacle
    #: 0 where a placed obstacle is nearer than its bounding radius + TAKEN, else 1
    free: np.ndarray = field(default=None)

    def __post_init__(self) -> None:
        if self.free is None:
            object.__setattr__(self, "free", np.ones(len(self.weights)))

    def taken(self, obstacle: Obstacle) -> None:
        """Mark the points within ``obstacle``'s bounding sphere + TAKEN as taken."""
        near = np.linalg.norm(self.points - obstacle.center, axis=1) < _bounding_radius(obstacle) + TAKEN
        self.free[near] = 0.0


@dataclass
class _Set:
    obstacles: list[_Placed] = field(default_factory=list)

    @property
    def hits(self) -> int:
        return sum(p.hit for p in self.obstacles)


def _transforms(model: pin.Model, geometry: pin.GeometryModel, qs: np.ndarray) -> list[list[coal.Transform3s]]:
    """The link geometries' world placements at every row of ``qs``: K lists of G."""
    data, gdata = model.createData(), pin.GeometryData(geometry)
    out = []
    for q in qs:
        pin.updateGeometryPlacements(model, data, geometry, gdata, q)
        out.append([coal.Transform3s(m.rotation, m.translation) for m in gdata.oMg])
    return out


def _mesh_vertices(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A convex polyhedron: MESH_VERTICES points on an ellipsoid of random semi-axes, and its
    hull's triangles (outward, counter-clockwise)."""
    axes = rng.uniform(*MESH_SEMI_AXES, size=3)
    d = rng.normal(size=(MESH_VERTICES, 3))
    v = np.round(d / np.linalg.norm(d, axis=1, keepdims=True) * axes, 5)
    hull = ConvexHull(v)
    faces = []
    for simplex, eq in zip(hull.simplices, hull.equations, strict=True):
        a, b, c = v[simplex]
        faces.append(simplex if np.cross(b - a, c - a) @ eq[:3] > 0 else simplex[::-1])
    return v, np.array(faces)


def _write_obj(path: Path, vertices: np.ndarray, faces: np.ndarray) -> None:
    lines = [f"v {_num(x, 5)} {_num(y, 5)} {_num(z, 5)}" for x, y, z in vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    path.write_text("\n".join(lines) + "\n")


class ClutterGenerator(_Generator):
    """The problems of one clutter set (one robot and task) into ``out``."""

    REJECTIONS = _Generator.REJECTIONS[:-1] + ("no set of obstacles met the rules",)
    PLACEMENTS = 3  #: obstacle sets tried per witness
    OBSTACLES = "obstacles"
    WITNESSES = 8

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        if self.spec.planar:
            raise ValueError("clutter scenes are for the 7-DOF arms")
        self.request = distance_request()
        self.obstacle_rejections: collections.Counter = collections.Counter()
        self._room_of, self._room_cache = None, None
        self.geoms = [g.geometry for g in self.geometry.geometryObjects]

    def _name(self, index: int) -> str:
        return f"{self.spec.name}_clutter_{self.task}_{index:03d}"

    # --- the path -------------------------------------------------------------------------------
    def _draw_path(self, rng: np.random.Generator, q0: np.ndarray) -> DrawnPath | None:
        """A line, a polyline of two legs or an arc of spec.path_length from the hand at q0;
        None if a path point is below FLOOR_HEIGHT."""
        spec = self.spec
        p0 = _ee_point(self.model, self.frame, q0)
        kind = ("line", "polyline", "arc")[int(rng.integers(3))]
        if kind == "line":
            step = _draw_step(spec, rng)
            lines, points = _line_block(spec, step), p0 + np.arange(spec.segments + 1)[:, None] * step
        elif kind == "polyline":
            d1 = _unit(rng.normal(size=3))
            u = _unit(_perpendicular(rng.normal(size=3), d1))
            bend = math.radians(rng.uniform(*BEND_DEG))
            d2 = math.cos(bend) * d1 + math.sin(bend) * u
            first = rng.uniform(0.3, 0.7) * spec.path_length
            corner = np.round(p0 + first * d1, 6)
            end = np.round(corner + (spec.path_length - first) * d2, 6)
            lines = ["  type: polyline", f"  waypoints: [{_vec(corner, 6)}, {_vec(end, 6)}]"] + _timing(spec)
            points = polyline_points(p0, [corner, end], segments=spec.segments)
        else:
            axis = np.round(_unit(rng.normal(size=3)), 6)
            u = _unit(_perpendicular(rng.normal(size=3), axis))
            radius = rng.uniform(*ARC_RADIUS)
            center = np.round(p0 - radius * u, 6)
            angle = round(float(rng.choice([-1.0, 1.0]) * spec.path_length / radius), 6)
            lines = [
                "  type: arc",
                f"  center: {_vec(center, 6)}",
                f"  axis: {_vec(axis, 6)}",
                f"  angle: {_num(angle, 6)}",
            ] + _timing(spec)
            points = arc_points(p0, center=center, axis=axis, angle=angle, segments=spec.segments)
        if points[:, 2].min() < FLOOR_HEIGHT:
            return None
        return DrawnPath(kind, lines, points)

    def _draw_amplitudes(self, rng: np.random.Generator) -> np.ndarray:
        """The sphere's draw, scaled so that the null-space displacement's largest value
        max |D(s)| is drawn in WITNESS_REACH (rad): the witness must leave least norm's links
        far enough for several hits."""
        amplitudes = super()._draw_amplitudes(rng)
        peak = max(abs(_null_displacement(amplitudes, s)) for s in np.linspace(0.0, 1.0, 41))
        return amplitudes * (rng.uniform(*WITNESS_REACH) / max(peak, 1e-9))

    # --- distances ------------------------------------------------------------------------------
    def _motion(self, q: np.ndarray):
        """The link capsules' end points (where to place) and the geometries' placements."""
        return super()._motion(q), _transforms(self.model, self.geometry, q)

    def _distance(self, link: int, tf: coal.Transform3s, obstacle: Obstacle, tf_o=None) -> float:
        """coal's clearance between link geometry ``link`` at ``tf`` and ``obstacle`` (at
        ``tf_o``, default its placement), the smallest over its pieces."""
        if tf_o is None:
            placement = obstacle.placement()
            tf_o = coal.Transform3s(placement.rotation, placement.translation)
        return min(
            coal.distance(self.geoms[link], tf, piece, tf_o, self.request, coal.DistanceResult())
            for piece in obstacle.pieces
        )

    def _table(self, obstacle: Obstacle, transforms) -> np.ndarray:
        """(K, G) clearance of every link to ``obstacle`` along a motion."""
        placement = obstacle.placement()
        tf_o = coal.Transform3s(placement.rotation, placement.translation)
        return np.array([[self._distance(g, tf, obstacle, tf_o) for g, tf in enumerate(row)] for row in transforms])

    def _apart(self, a: Obstacle, b: Obstacle) -> float:
        pa, pb = a.placement(), b.placement()
        ta, tb = coal.Transform3s(pa.rotation, pa.translation), coal.Transform3s(pb.rotation, pb.translation)
        return min(coal.distance(x, ta, y, tb, self.request, coal.DistanceResult()) for x in a.pieces for y in b.pieces)

    # --- one obstacle ---------------------------------------------------------------------------
    def _shape(self, rng, shape: str, name: str):
        """(build(center) -> Obstacle, entry(center) -> its YAML line, its scratch OBJ or None)
        of a random ``shape``, its sizes and orientation rounded as written."""
        rpy = np.round(rng.uniform(-math.pi, math.pi, size=3), 4)
        rotation = pin.rpy.rpyToMatrix(*rpy)
        mesh, origin = None, np.zeros(3)
        if shape == "sphere":
            r = round(float(rng.uniform(*RADIUS_RANGE)), 4)
            made, sizes = make_obstacle("sphere", name, origin, radius=r), f"radius: {_num(r, 4)}"
        elif shape == "box":
            size = np.round(rng.uniform(*BOX_EDGE, size=3), 4)
            made = make_obstacle("box", name, origin, rotation=rotation, size=size)
            sizes = f"size: {_vec(size, 4)}, rpy: {_vec(rpy, 4)}"
        elif shape == "capsule":
            r, length = round(float(rng.uniform(*CAPSULE_RADIUS)), 4), round(float(rng.uniform(*CAPSULE_LENGTH)), 4)
            made = make_obstacle("capsule", name, origin, rotation=rotation, radius=r, length=length)
            sizes = f"radius: {_num(r, 4)}, length: {_num(length, 4)}, rpy: {_vec(rpy, 4)}"
        else:
            vertices, faces = _mesh_vertices(rng)
            mesh = self.scratch / f"{name}.obj"
            _write_obj(mesh, vertices, faces)
            made = mesh_obstacle(name, file=mesh, center=origin, rotation=rotation)
            sizes = f"rpy: {_vec(rpy, 4)}"

        def build(center):
            return dataclasses.replace(made, center=np.asarray(center, dtype=float))

        def entry(center):
            file = "file: FILE, " if mesh is not None else ""
            return f"  - {{name: {name}, shape: {shape}, {file}center: {_vec(center, 4)}, {sizes}}}"

        return build, entry, mesh

    def _at_depth(
        self, build, link: int, tf: coal.Transform3s, p: np.ndarray, d: np.ndarray, depth: float
    ) -> np.ndarray | None:
        """The centre on p + s d (s >= 0) where the link at ``tf`` reads clearance -depth (bisection)."""
        lo, hi = 0.0, 0.5
        if self._distance(link, tf, build(p + hi * d)) < -depth:
            return None
        for _ in range(BISECTIONS):
            mid = 0.5 * (lo + hi)
            if self._distance(link, tf, build(p + mid * d)) < -depth:
                lo = mid
            else:
                hi = mid
        return np.round(p + hi * d, 4)

    def _room(self, ln_caps, w_caps) -> _Room | None:
        """Where obstacles may go: points on least norm's collidable links at interior steps
        (ROOM_POINTS per link and step), weighted by how far the link's surface there can stand
        out of the witness's swept geometry (clearance of the axis point from every witness link
        at every ROOM_STRIDE-th path point, + the link's radius) beyond the deepest draw + the clearance target +
        WITNESS_ROOM, squared; None if no point has room."""
        a_ln, b_ln = ln_caps
        a_w, b_w = w_caps[0][::ROOM_STRIDE], w_caps[1][::ROOM_STRIDE]
        K = len(a_ln)
        lo, hi = math.ceil(INTERIOR[0] * (K - 1)), math.floor(INTERIOR[1] * (K - 1))
        cols = np.flatnonzero(self.collidable)
        ks, gs, ts = (
            x.ravel()
            for x in np.meshgrid(
                np.arange(lo, hi + 1), cols, (np.arange(ROOM_POINTS) + 0.5) / ROOM_POINTS, indexing="ij"
            )
        )
        points = a_ln[ks, gs] + ts[:, None] * (b_ln[ks, gs] - a_ln[ks, gs])
        # clearance of each point from each witness capsule's surface, (P, K * G)
        aw, bw = a_w.reshape(-1, 3), b_w.reshape(-1, 3)
        ab = bw - aw
        den = np.einsum("ij,ij->i", ab, ab)
        t = np.clip(np.einsum("pij,ij->pi", points[:, None, :] - aw[None], ab) / np.where(den > 0, den, 1.0), 0.0, 1.0)
        closest = aw[None] + t[..., None] * ab[None]
        gaps = np.linalg.norm(points[:, None, :] - closest, axis=-1) - np.tile(self.radii, len(a_w))[None]
        nearest = np.argmin(gaps, axis=1)
        room = gaps[np.arange(len(points)), nearest] + self.radii[gs]
        weights = np.maximum(room - (HIT_DEPTH_DRAW[1] + self.target + WITNESS_ROOM), 0.0) ** 2
        near = np.maximum(room + NEAR_DRAW[1] - (self.target + WITNESS_ROOM), 0.0) ** 2
        if not weights.sum() > 0:
            return None
        keep = near > 0
        return _Room(
            ks[keep], gs[keep], points[keep], closest[np.arange(len(points)), nearest][keep], weights[keep], near[keep]
        )

    def _where(self, rng, room: _Room, ln_caps, *, hit: bool):
        """(step k, link g, point p on it, direction d) to place from: a point of ``room``
        drawn by its weight, d away from the witness's nearest link there (with noise), normal
        to the link's axis."""
        a_ln, b_ln = ln_caps
        weights = (room.weights if hit else room.near_weights) * room.free
        if not weights.sum() > 0:
            return None
        i = int(rng.choice(len(weights), p=weights / weights.sum()))
        k, g, p = int(room.steps[i]), int(room.links[i]), room.points[i]
        d = _unit(p - room.nearest[i]) + 0.5 * rng.normal(size=3) / math.sqrt(3)
        d = _perpendicular(d, b_ln[k, g] - a_ln[k, g])
        if not np.linalg.norm(d) > 1e-9:
            return None
        return k, g, p, _unit(d)

    def _try_obstacle(
        self, rng, name: str, hit: bool, ln_motion, w_motion, path: DrawnPath, placed: list[_Placed], room: _Room
    ) -> _Placed | None:
        """One obstacle drawn and placed, or None, with the rule it broke counted in
        ``self.obstacle_rejections``."""
        (ln_caps, ln_tfs), (_, w_tfs) = ln_motion, w_motion
        shape = SHAPES[int(rng.integers(len(SHAPES)))]
        build, entry, mesh = self._shape(rng, shape, name)
        where = self._where(rng, room, ln_caps, hit=hit)
        depth = rng.uniform(*HIT_DEPTH_DRAW) if hit else -rng.uniform(*NEAR_DRAW)
        center = (
            None
            if where is None
            else self._at_depth(build, where[1], ln_tfs[where[0]][where[1]], where[2], where[3], depth)
        )
        why = self._broken(hit, None if center is None else build(center), path, ln_tfs, w_tfs, placed)
        if isinstance(why, str):
            self.obstacle_rejections[why] += 1
            return None
        obstacle, (ln, w, path_clearance) = build(center), why
        worst_k, worst_g = np.unravel_index(np.argmin(np.where(self.collidable, ln, np.inf)), ln.shape)
        return _Placed(
            obstacle,
            entry(center),
            hit,
            float(ln.min()),
            float(w.min()),
            float(w[0].min()),
            float(path_clearance),
            str(self.links[worst_g]),
            int(worst_k),
            mesh,
        )

    def _broken(self, hit: bool, obstacle: Obstacle | None, path: DrawnPath, ln_tfs, w_tfs, placed):
        """The rule ``obstacle`` breaks (a str), else (least norm's and the witness's (K, G)
        clearances, the hand path's clearance)."""
        if obstacle is None:
            return "not placed at its depth"
        if _lowest(obstacle) < 0.0:
            return "below the base plane"
        if any(self._apart(obstacle, o.obstacle) < OBSTACLE_GAP for o in placed):
            return "too near another obstacle"
        path_clearance = min(self._distance_point(x, obstacle) for x in path.points)
        if path_clearance < PATH_CLEARANCE:
            return "too near the hand's path"
        w = self._table(obstacle, w_tfs)
        if w.min() < self.target:
            return "witness below the target"
        if w[0].min() < START_CLEARANCE:
            return "start too near"
        ln = self._table(obstacle, ln_tfs)
        collidable = ln[:, self.collidable]
        if (~self.collidable).any() and ln[:, ~self.collidable].min() < self.target:
            return "least norm's other links below the target"
        K = len(ln)
        if not hit:
            return "hit by least norm" if collidable.min() < NEAR_CLEARANCE else (ln, w, path_clearance)
        if not -DEPTH_RANGE[1] <= collidable.min() <= -DEPTH_RANGE[0]:
            return "least norm's depth out of range"
        worst_k = int(np.argmin(collidable.min(axis=1)))
        if not INTERIOR[0] * (K - 1) <= worst_k <= INTERIOR[1] * (K - 1):
            return "least norm's deepest point at an end"
        return ln, w, path_clearance

    def _distance_point(self, x: np.ndarray, obstacle: Obstacle) -> float:
        """coal's distance from the point x (world) to ``obstacle``."""
        shape = coal.Sphere(1e-9)
        placement = obstacle.placement()
        tf_o = coal.Transform3s(placement.rotation, placement.translation)
        tf = coal.Transform3s(np.eye(3), np.asarray(x, dtype=float))
        return min(
            coal.distance(shape, tf, piece, tf_o, self.request, coal.DistanceResult()) for piece in obstacle.pieces
        )

    def _place(self, rng, ln_motion, w_motion, path: DrawnPath, q_w: np.ndarray) -> _Set | None:
        """A whole set: the count and the hits drawn, then each obstacle in turn (hits first);
        None at once where the witness leaves least norm's links no room (:meth:`_room`)."""
        if self._room_of is not w_motion:  # one room per witness (and least norm)
            self._room_of, self._room_cache = w_motion, self._room(ln_motion[0], w_motion[0])
        room = None if self._room_cache is None else dataclasses.replace(self._room_cache, free=None)
        if room is None:
            self.obstacle_rejections["no room outside the witness's sweep"] += 1
            return None
        count = int(rng.integers(OBSTACLE_COUNT[0], OBSTACLE_COUNT[1] + 1))
        hits = int(rng.integers(HIT_COUNT[0], min(HIT_COUNT[1], count) + 1))
        drawn = _Set()
        for j in range(count):
            for _ in range(OBSTACLE_TRIES):
                found = self._try_obstacle(rng, f"o{j + 1}", j < hits, ln_motion, w_motion, path, drawn.obstacles, room)
                if found is not None:
                    drawn.obstacles.append(found)
                    room.taken(found.obstacle)
                    break
            else:
                return None
        return drawn

    def _rejections(self) -> str:
        top = self.obstacle_rejections.most_common(3)
        return "; obstacles rejected most for: " + ", ".join(f"{why} {n}" for why, n in top) if top else ""

    # --- writing --------------------------------------------------------------------------------
    def _text(self, index, name, q0, path, found: _Set, attempts, least_norm) -> tuple[str, dict]:
        spec = self.spec
        shapes = [o.obstacle.shape for o in found.obstacles]
        meta = {
            "generator": "redundancy problems generate",
            "scene": "clutter",
            "robot": spec.name,
            "task": self.task,
            "seed": self.seed,
            "index": index,
            "path": path.kind,
            "obstacles": len(found.obstacles),
            "obstacles_hit": found.hits,
            "clearance_target": float(self.target),
            "witness_min_clearance": min(o.witness for o in found.obstacles),
            "least_norm_min_clearance": float(min(least_norm)),
            "least_norm_clearances": [float(v) for v in least_norm],
            "witness_clearances": [o.witness for o in found.obstacles],
            "start_clearance": min(o.start for o in found.obstacles),
            "path_clearance": min(o.path for o in found.obstacles),
            "attempts": attempts,
            "witness": f"{name}.witness.npy",
        }
        hit = [o for o in found.obstacles if o.hit]
        header = [
            f"Generated by `redundancy problems generate --scene clutter --robot {spec.name} --task {self.task} "
            f"--seed {self.seed} --clearance-target {self.target:g}`: problem {index}.",
            f"A random start inside the joint limits, a {path.kind} hand path of {spec.path_length:g} m in "
            f"{spec.segments} segments ({spec.duration:g} s)",
            f"and {len(shapes)} obstacles ({', '.join(shapes)}): least norm drives "
            + ", ".join(
                f"{o.least_norm_link} {-v:.3g} m into {o.obstacle.name}"
                for o, v in zip(hit, [least_norm[found.obstacles.index(o)] for o in hit], strict=True)
            )
            + ",",
            f"while a witness motion (on every path point, within every limit; {name}.witness.npy) keeps "
            f"{meta['witness_min_clearance']:.4g} m",
            f"(>= the target {self.target:g}) from all of them with every link: feasible by construction.",
        ]
        entries = [o.entry.replace("file: FILE", f"file: {name}.{o.obstacle.name}.obj") for o in found.obstacles]
        description = (
            f"random clutter {self.task} problem {index} of seed {self.seed}: {len(shapes)} obstacles, "
            f"least norm hits {found.hits}, a witness clears all by {meta['witness_min_clearance']:.3g}"
        )
        text = _scene_text(
            lines_robot=_robot_block(spec, self.task, q0, self.urdf_out),
            spec=spec,
            name=name,
            path=path.lines,
            obstacles=entries,
            target=self.target,
            header=header,
            scheme="global-costate",
            meta=meta,
            description=description,
        )
        return text, meta

    def _write(self, index, name, q0, path, found: _Set, q_w, attempts) -> GeneratedProblem | None:
        """Write the YAML, its meshes and the witness, then check them through the library:
        least norm's clearance to each obstacle as the verdict measures it must agree with ours
        (1e-6 m) and the witness must pass the verdict at the clearance target; None (files
        removed) if not."""
        ours = [o.least_norm for o in found.obstacles]
        text, meta = self._text(index, name, q0, path, found, attempts, ours)
        yaml_path, witness_path = self.out / f"{name}.yaml", self.out / f"{name}.witness.npy"
        meshes = [self.out / f"{name}.{o.obstacle.name}.obj" for o in found.obstacles if o.mesh is not None]
        for o in found.obstacles:
            if o.mesh is not None:
                shutil.copyfile(o.mesh, self.out / f"{name}.{o.obstacle.name}.obj")
        yaml_path.write_text(text)
        np.save(witness_path, np.ascontiguousarray(q_w, dtype=np.float64))
        problem = load(yaml_path, scheme="least-norm")
        by_obstacle = make_scheme(problem).solve(problem).clearance_by_obstacle()
        measured = [float(by_obstacle[o.obstacle.name].min()) for o in found.obstacles]
        verdict = check_motion(problem, q_w, clearance_target=self.target)
        if any(abs(m - v) > 1e-6 for m, v in zip(measured, ours, strict=True)) or not verdict.passed:
            for f in [yaml_path, witness_path, *meshes]:
                f.unlink()
            return None
        if [_num(v, 6) for v in measured] != [_num(v, 6) for v in ours]:
            text, meta = self._text(index, name, q0, path, found, attempts, measured)
            yaml_path.write_text(text)
        return GeneratedProblem(name, yaml_path, witness_path, meta)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / max(float(np.linalg.norm(v)), 1e-12)


def _closest_on_segment(x: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    den = float(ab @ ab)
    t = 0.0 if den <= 0 else float(np.clip((x - a) @ ab / den, 0.0, 1.0))
    return a + t * ab


def _perpendicular(v: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """v without its component along ``axis`` (v itself for a zero axis)."""
    n = float(np.linalg.norm(axis))
    if not n > 0:
        return v
    a = axis / n
    return v - (v @ a) * a


def _bounding_radius(obstacle: Obstacle) -> float:
    """The radius of a sphere about the obstacle's centre that holds it."""
    return float(max(np.linalg.norm(geometry_points(piece), axis=1).max() for piece in obstacle.pieces))


def _lowest(obstacle: Obstacle) -> float:
    """The obstacle's lowest z (world): its shape's support point along -z."""
    placement = obstacle.placement()
    down = placement.rotation.T @ np.array([0.0, 0.0, -1.0])
    g = obstacle.geometry
    if isinstance(g, coal.Sphere):
        local = down * g.radius
    elif isinstance(g, coal.Box):
        local = np.sign(down) * g.halfSide
    elif isinstance(g, coal.Capsule):
        local = np.array([0.0, 0.0, math.copysign(g.halfLength, down[2])]) + g.radius * down
    else:
        points = geometry_points(g)
        local = points[int(np.argmax(points @ down))]
    return float((placement.rotation @ local + placement.translation)[2])
