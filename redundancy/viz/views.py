"""Orthographic views of a 3D scene at one path point: front (x-z), side (y-z) and top (x-y).

Every link's collision geometry and every obstacle piece is drawn as its silhouette, the outline
of the shape projected along the view's axis (a ball of radius r projects to a disc of radius r):

* a sphere: a circle;
* a capsule: the hull of the discs about its two projected end points (a thick rounded segment);
* a cylinder: the hull of its two projected end circles;
* a box, a convex piece or a mesh: the convex hull of its projected vertices (a raw mesh's
  concavities filled in);
* an octree (a point cloud): each occupied cell, the hull of its projected cube;
* any other shape: the hull of its bounding box's corners.

The geometry and its placements come from the proximity the verdict measures with
(:meth:`redundancy.model.problem.Problem.checked`: every link against every obstacle): one
:meth:`~redundancy.model.proximity.Proximity.compute` at (q_k, t_k) places the links and the
obstacles (a moving one at c(t_k)) and gives the nearest link-obstacle pair, its geometries and
witness points: the numbers of the verdict's clearance check.
"""

from __future__ import annotations

from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin
from matplotlib.collections import PolyCollection
from matplotlib.colors import to_rgba
from matplotlib.patches import Circle, Polygon

from ..kinematics.state import KinematicState
from ..model.obstacle_files import geometry_points

__all__ = [
    "View",
    "VIEWS",
    "Placed",
    "Instant",
    "instant",
    "closest_step",
    "planar",
    "outline",
    "cell_outlines",
    "draw_view",
]

#: points of a sampled circle: a drawn round outline is within r (1 - cos(pi / 48)) of the exact one
_CIRCLE_POINTS = 48
_ANGLES = np.linspace(0.0, 2.0 * np.pi, _CIRCLE_POINTS, endpoint=False)
_CIRCLE = np.column_stack([np.cos(_ANGLES), np.sin(_ANGLES)])
_CUBE = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
#: (face, edge) colours of the links, the obstacles and the nearest pair's two geometries
_LINK = (to_rgba("tab:blue", 0.35), "tab:blue")
_OBSTACLE = (to_rgba("tab:red", 0.25), "tab:red")
_NEAREST_LINK = (to_rgba("tab:orange", 0.75), "darkorange")
_NEAREST_OBSTACLE = (to_rgba("tab:red", 0.45), "darkred")


@dataclass(frozen=True)
class View:
    """An orthographic view: world coordinates ``axes`` across and up; the viewer looks along
    world axis ``toward`` from its ``sign`` side (what is nearer has a larger sign x coordinate)."""

    name: str
    axes: tuple[int, int]
    toward: int
    sign: float

    @property
    def title(self) -> str:
        return f"{self.name} ({'xyz'[self.axes[0]]}-{'xyz'[self.axes[1]]})"

    def nearness(self, point: np.ndarray) -> float:
        return self.sign * float(point[self.toward])


#: front: from -y (x across, z up); side: from +x (y across, z up); top: from +z (x across, y up)
VIEWS = (View("front", (0, 2), 1, -1.0), View("side", (1, 2), 0, 1.0), View("top", (0, 1), 2, 1.0))


@dataclass(frozen=True, eq=False)
class Placed:
    """One geometry at one instant: a link's collision geometry or an obstacle piece."""

    name: str  #: its geometry object's name (an obstacle's, or ``obstacle/piece<k>``)
    geometry: coal.CollisionGeometry
    placement: pin.SE3  #: world placement of its frame
    obstacle: bool  #: an obstacle piece, not a link
    nearest: bool  #: one of the two geometries of the nearest link-obstacle pair


@dataclass(frozen=True, eq=False)
class Instant:
    """The scene at path point k: every geometry placed, the hand, the nearest link-obstacle pair."""

    k: int
    t: float  #: s
    geometries: tuple[Placed, ...]
    hand: np.ndarray  #: (3,) end-effector position
    clearance: float | None  #: smallest link-obstacle clearance, model units; None without a pair
    pair: str | None  #: that pair's label
    witness: np.ndarray | None  #: (2, 3) its witness points: on the link, on the obstacle


def instant(result, k: int) -> Instant:
    """The scene of ``result`` at path point ``k``, through the verdict's proximity."""
    problem = result.problem.checked()
    proximity, tr = problem.proximity, result.trajectory
    state = KinematicState(problem.robot).update(tr.q[k])
    t = float(tr.times[k])
    snap = proximity.compute(state, t)
    columns = np.flatnonzero(proximity.obstacle_mask)
    clearance = pair = witness = None
    nearest = set()
    if columns.size:
        j = int(columns[np.argmin(snap.clearance[columns])])
        clearance, pair = float(snap.clearance[j]), proximity.pairs[j].label
        witness = np.array([snap.witness[j], snap.obstacle_witness[j]])
        nearest = {int(snap.geometry[j]), int(snap.other_geometry[j])}
    pieces = {gid for ids in proximity.obstacle_geometry_ids for gid in ids}
    gd = proximity.geometry_data
    geometries = tuple(
        Placed(geom.name, geom.geometry, pin.SE3(gd.oMg[gid]), gid in pieces, gid in nearest)
        for gid, geom in enumerate(proximity.geometry_model.geometryObjects)
    )
    return Instant(k, t, geometries, state.ee_position(), clearance, pair, witness)


def closest_step(result) -> int | None:
    """The path point of the smallest link-obstacle clearance, as the verdict finds it; None
    without any link-obstacle pair."""
    where = result.verdict["clearance"].where
    return int(where["point"]) if where else None


def planar(result) -> bool:
    """Whether the arm moves in one horizontal plane: every joint origin along the chain and the
    end-effector at one height z at every path point (within 1e-9 x the reach), as the thesis'
    planar arm."""
    state = KinematicState(result.problem.robot)
    z = np.concatenate([state.update(q).joint_origins()[:, 2] for q in result.trajectory.q])
    return float(np.ptp(z)) <= 1e-9 * result.problem.reach


# --- silhouettes --------------------------------------------------------------------------------
def outline(geometry: coal.CollisionGeometry, placement: pin.SE3, view: View) -> np.ndarray:
    """(K, 2) the silhouette of ``geometry`` placed at ``placement`` in ``view``: a convex
    polygon, counter-clockwise; the two ends of a segment where the silhouette is flat."""
    R, p = placement.rotation, placement.translation
    across_up = list(view.axes)
    if isinstance(geometry, (coal.Sphere, coal.Capsule)):
        half = geometry.halfLength if isinstance(geometry, coal.Capsule) else 0.0
        ends = (p + np.outer([-half, half], R[:, 2]))[:, across_up]
        return _hull((ends[:, None, :] + geometry.radius * _CIRCLE[None]).reshape(-1, 2))
    return _hull((_local_points(geometry) @ R.T + p)[:, across_up])


def cell_outlines(octree: coal.OcTree, placement: pin.SE3, view: View) -> np.ndarray:
    """(C, K, 2) the silhouette of each occupied cell of ``octree`` (cubes of one orientation:
    the outline of the unit cube, scaled and moved to each cell)."""
    boxes = np.asarray(octree.toBoxes(), dtype=float).reshape(-1, 6)  # centre x y z, edge, ...
    R, p = placement.rotation, placement.translation
    across_up = list(view.axes)
    cube = _hull((_CUBE @ R.T)[:, across_up])  # half edge 1
    centres = (boxes[:, :3] @ R.T + p)[:, across_up]
    return centres[:, None, :] + 0.5 * boxes[:, 3, None, None] * cube[None]


def _local_points(geometry) -> np.ndarray:
    """(V, 3) points in the geometry's frame whose convex hull is the shape (a cylinder's end
    circles sampled)."""
    if isinstance(geometry, coal.Cylinder):
        rim = np.column_stack([geometry.radius * _CIRCLE, np.zeros(_CIRCLE_POINTS)])
        return np.vstack([rim - [0.0, 0.0, geometry.halfLength], rim + [0.0, 0.0, geometry.halfLength]])
    if isinstance(geometry, coal.Box):
        return _CUBE * np.asarray(geometry.halfSide, dtype=float)
    return geometry_points(geometry)


def _hull(points: np.ndarray) -> np.ndarray:
    """The 2D convex hull's vertices, counter-clockwise; of collinear points their two ends."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        return points[ConvexHull(points).vertices]
    except (QhullError, ValueError):
        centred = points - points.mean(axis=0)
        direction = np.linalg.svd(centred, full_matrices=False)[2][0]
        along = centred @ direction
        return points[[int(np.argmin(along)), int(np.argmax(along))]]


# --- drawing ------------------------------------------------------------------------------------
def draw_view(ax, scene: Instant, view: View, *, desired: np.ndarray) -> np.ndarray:
    """``view`` of ``scene`` into ``ax``: the geometries painted far to near, the desired hand
    path ``desired`` ((N+1, 3), dashed), the hand, the base, the nearest pair's shortest segment.
    Returns the (2, 2) low and high corners of what it drew, in the view's coordinates."""
    across_up = list(view.axes)
    order = sorted(scene.geometries, key=lambda g: view.nearness(_centre(g)))
    drawn = [desired[:, across_up], np.zeros((1, 2))]
    for depth, placed in enumerate(order):
        artist, points = _silhouette(placed, view)
        artist.set_gid(placed.name)
        artist.set_zorder(1.0 + depth / len(order))
        ax.add_artist(artist)  # not add_patch: the caller sets the limits (patch limits cost most of the figure)
        drawn.append(points)
    ax.plot(desired[:, across_up[0]], desired[:, across_up[1]], "k--", lw=0.8, zorder=3)
    ax.plot(*scene.hand[across_up], "ko", ms=3.0, zorder=3)
    ax.plot(0.0, 0.0, "ks", ms=4.0, zorder=3)
    if scene.witness is not None:
        segment = scene.witness[:, across_up]
        ax.plot(segment[:, 0], segment[:, 1], "-", color="black", lw=1.2, marker=".", ms=4.0, zorder=3.5, gid="segment")
    ax.text(
        0.03,
        0.97,
        view.title,
        transform=ax.transAxes,
        ha="left",
        va="top",
        fontsize=8,
        zorder=4,
        bbox={"boxstyle": "round,pad=0.2", "facecolor": "white", "edgecolor": "none", "alpha": 0.8},
    )
    ax.set_aspect("equal")
    ax.set_xlabel("xyz"[across_up[0]], fontsize=8, labelpad=1)
    ax.set_ylabel("xyz"[across_up[1]], fontsize=8, labelpad=1)
    ax.tick_params(labelsize=7)
    ax.grid(True, alpha=0.3)
    points = np.vstack(drawn)
    return np.array([points.min(axis=0), points.max(axis=0)])


def _centre(placed: Placed) -> np.ndarray:
    """The world centre of a geometry's bounding box: its depth in a view."""
    geometry = placed.geometry
    geometry.computeLocalAABB()
    return placed.placement.act(np.asarray(geometry.aabb_local.center()))


def _silhouette(placed: Placed, view: View):
    """(artist, points it covers) of one geometry in ``view``."""
    face, edge = (
        (_NEAREST_OBSTACLE if placed.nearest else _OBSTACLE)
        if placed.obstacle
        else (_NEAREST_LINK if placed.nearest else _LINK)
    )
    style = {"facecolor": face, "edgecolor": edge, "lw": 1.4 if placed.nearest else 0.7}
    geometry, placement = placed.geometry, placed.placement
    if isinstance(geometry, coal.OcTree):
        cells = cell_outlines(geometry, placement, view)
        return PolyCollection(list(cells), facecolors=face, edgecolors=edge, linewidths=0.3), cells.reshape(-1, 2)
    if isinstance(geometry, coal.Sphere):
        centre, r = placement.translation[list(view.axes)], geometry.radius
        return Circle(tuple(centre), r, **style), np.array([centre - r, centre + r])
    polygon = outline(geometry, placement, view)
    return Polygon(polygon, closed=True, **style), polygon
