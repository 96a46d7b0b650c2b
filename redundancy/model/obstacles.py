"""Obstacles: a coal shape with a name, a placement in the world and, optionally, a motion.

The thesis models an obstacle with its safety zone as a sphere of radius R about a centre c
(eq. 13); ``c`` is what the thesis cost ``(x_k - c)^T Q (x_k - c)`` (eq. 19) measures from. For
every shape, c is the origin of its placement (the centre of a sphere, box, capsule or
cylinder; for a mesh or a point cloud the origin of its file's coordinates, placed at
``center``); the witness points of the distance queries use the whole shape, and the
``bounded`` cost measures from its surface (the clearance).

An obstacle may be made of several coal geometries, its ``pieces`` (a mesh's convex
decomposition), all in its frame: the distance to the obstacle is that to its nearest piece.
Meshes, point clouds (octrees) and a cell's URDF are loaded by :mod:`.obstacle_files`.

A moving obstacle keeps its orientation and moves its centre, c(t):

* ``LinearMotion``:   c(t) = c0 + v t;
* ``WaypointMotion``: c(t) piecewise linear through (0, c0), (t_1, p_1), ..., held after the last.

Shapes and their sizes (model units): sphere ``radius``; box ``size`` (full edge lengths along
its x, y, z); capsule and cylinder ``radius`` and ``length`` along their z axis (the capsule's
length is that of its axis segment, between the centres of its end caps, as a URDF cylinder
loaded as a capsule).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import coal
import numpy as np
import pinocchio as pin

__all__ = [
    "Obstacle",
    "Motion",
    "LinearMotion",
    "WaypointMotion",
    "SHAPES",
    "FILE_SHAPES",
    "sphere",
    "box",
    "capsule",
    "cylinder",
    "make_obstacle",
]

SHAPES = ("sphere", "box", "capsule", "cylinder")
#: shapes read from files (redundancy.model.obstacle_files)
FILE_SHAPES = ("mesh", "points")


class Motion:
    """How an obstacle's centre moves: c(t) = c0 + offset(t), offset(0) = 0."""

    def offset(self, t: float) -> np.ndarray:
        raise NotImplementedError


@dataclass(frozen=True, eq=False)
class LinearMotion(Motion):
    """Constant velocity: offset(t) = v t (v in model units per second)."""

    velocity: np.ndarray

    def offset(self, t: float) -> np.ndarray:
        return self.velocity * t


@dataclass(frozen=True, eq=False)
class WaypointMotion(Motion):
    """Piecewise-linear through ``points`` at ``times`` (s, increasing, > 0), from c0 at t = 0;
    held at the last point afterwards. ``offsets`` are the points minus c0."""

    times: np.ndarray  #: (W,) s
    offsets: np.ndarray  #: (W, 3)
    _t: np.ndarray = field(init=False, repr=False)
    _o: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_t", np.concatenate([[0.0], self.times]))
        object.__setattr__(self, "_o", np.vstack([np.zeros(3), self.offsets]))

    def offset(self, t: float) -> np.ndarray:
        t_, o = self._t, self._o
        if t >= t_[-1]:
            return o[-1].copy()
        if t <= 0.0:
            return o[0].copy()
        i = int(np.searchsorted(t_, t, side="right")) - 1
        s = (t - t_[i]) / (t_[i + 1] - t_[i])
        return o[i] + s * (o[i + 1] - o[i])


@dataclass(frozen=True, eq=False)
class Obstacle:
    """A named coal shape placed at ``center`` (world coordinates at t = 0, model units) with
    ``rotation``; ``motion`` None for a static obstacle. ``pieces``: the geometries queried
    (default ``(geometry,)``); with several, ``geometry`` is a shape that holds them all (the
    convex hull of a decomposed mesh)."""

    name: str
    shape: str
    geometry: coal.CollisionGeometry
    center: np.ndarray
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    #: radius of the safety sphere (R of thesis eq. 16) for spheres, else None.
    radius: float | None = None
    #: sizes as given (radius, size, length), for the record and for drawing
    sizes: dict = field(default_factory=dict)
    motion: Motion | None = None
    pieces: tuple = ()

    def __post_init__(self) -> None:
        if not self.pieces:
            object.__setattr__(self, "pieces", (self.geometry,))

    @property
    def moving(self) -> bool:
        return self.motion is not None

    def center_at(self, t: float) -> np.ndarray:
        """c(t): the centre at time t (s), world coordinates."""
        if self.motion is None:
            return self.center
        return self.center + self.motion.offset(t)

    def placement(self, t: float = 0.0) -> pin.SE3:
        return pin.SE3(self.rotation, self.center_at(t))


def _vector(value, n: int = 3) -> np.ndarray:
    v = np.asarray(value, dtype=float).reshape(n)
    return v


def sphere(name: str, center, radius: float, *, motion: Motion | None = None) -> Obstacle:
    """A sphere of ``radius`` (> 0) about ``center``."""
    return Obstacle(
        name=name,
        shape="sphere",
        geometry=coal.Sphere(float(radius)),
        center=_vector(center),
        radius=float(radius),
        sizes={"radius": float(radius)},
        motion=motion,
    )


def box(name: str, center, size, *, rotation=None, motion: Motion | None = None) -> Obstacle:
    """A box of full edge lengths ``size`` = (lx, ly, lz) along its own axes."""
    size = _vector(size)
    return Obstacle(
        name=name,
        shape="box",
        geometry=coal.Box(*size),
        center=_vector(center),
        rotation=np.eye(3) if rotation is None else np.asarray(rotation, dtype=float),
        sizes={"size": size.tolist()},
        motion=motion,
    )


def capsule(
    name: str, center, radius: float, length: float, *, rotation=None, motion: Motion | None = None
) -> Obstacle:
    """A capsule: the points within ``radius`` of a segment of ``length`` along its z axis.
    coal.Capsule(radius, length) takes the full length."""
    return Obstacle(
        name=name,
        shape="capsule",
        geometry=coal.Capsule(float(radius), float(length)),
        center=_vector(center),
        rotation=np.eye(3) if rotation is None else np.asarray(rotation, dtype=float),
        sizes={"radius": float(radius), "length": float(length)},
        motion=motion,
    )


def cylinder(
    name: str, center, radius: float, length: float, *, rotation=None, motion: Motion | None = None
) -> Obstacle:
    """A cylinder of ``radius`` and ``length`` along its z axis. coal.Cylinder(radius, length)
    takes the full length (it stores halfLength)."""
    return Obstacle(
        name=name,
        shape="cylinder",
        geometry=coal.Cylinder(float(radius), float(length)),
        center=_vector(center),
        rotation=np.eye(3) if rotation is None else np.asarray(rotation, dtype=float),
        sizes={"radius": float(radius), "length": float(length)},
        motion=motion,
    )


def make_obstacle(
    shape: str,
    name: str,
    center,
    *,
    rotation=None,
    motion: Motion | None = None,
    radius: float | None = None,
    size: Sequence[float] | None = None,
    length: float | None = None,
) -> Obstacle:
    """Any of SHAPES by name with its sizes."""
    if shape == "sphere":
        return sphere(name, center, radius, motion=motion)
    if shape == "box":
        return box(name, center, size, rotation=rotation, motion=motion)
    if shape == "capsule":
        return capsule(name, center, radius, length, rotation=rotation, motion=motion)
    if shape == "cylinder":
        return cylinder(name, center, radius, length, rotation=rotation, motion=motion)
    raise ValueError(f"unknown shape {shape!r}; use one of {SHAPES}")
