"""Obstacles from files: triangle meshes, point clouds, and the fixed collision geometry of a
cell's URDF.

A mesh (STL, OBJ, DAE, PLY: read by trimesh; ``scale`` per axis; placed at ``center`` with a
rotation, its file's origin at ``center``) is queried as

* ``convex`` (the default): its convex hull, a ``coal.Convex``. Fast (one GJK query against a
  capsule) with a gradient continuous along the motion, but a non-convex mesh is filled in: a
  bowl or an arch becomes a solid;
* ``decomposed``: a convex decomposition by CoACD (Wei et al., SIGGRAPH 2022), one obstacle of
  several convex pieces, each the hull of a part of the mesh: its distance is that to the
  nearest piece, smooth within a piece, with a kink where the nearest piece changes. It follows
  the mesh's concavities to CoACD's ``concavity`` threshold (relative to the mesh's size). The
  pieces are cached beside the file as ``<file>.coacd.npz``, keyed by the file's SHA-256 and the
  parameters (not written where the folder is read-only: then decomposed on each load);
* ``raw``: its triangles, a ``coal.BVHModelOBBRSS``: the surface itself, exact but far slower
  (benchmarks/obstacle_queries.py), its gradient jumps across edges, and a link wholly inside a
  closed mesh reads as clear (the distance is to the surface, not to a solid).

A point cloud (``.npy`` N x 3, or ``.ply``) becomes a ``coal.OcTree`` of cubic cells of
``resolution`` (model units): the distances are to its occupied cells, within ``resolution *
sqrt(3)`` of the distances to the points themselves (never more).

A cell URDF's collision geometry fixed to the world (every link of a URDF with fixed joints
only; of another URDF, the links no joint moves) gives one static obstacle per geometry, named
by its link (``link_k`` when a link has several), meshes as convex hulls (or raw).
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import os
from collections.abc import Sequence
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from ..errors import ConfigError
from ..files import write_file
from .obstacles import Motion, Obstacle, box, capsule, cylinder, sphere
from .urdf import _read_urdf  # the robot loader's checked reading of a URDF, shared

__all__ = [
    "MESH_MODES",
    "DEFAULT_CONCAVITY",
    "mesh_obstacle",
    "points_obstacle",
    "world_obstacles",
    "read_mesh",
    "read_points",
    "decomposition",
    "geometry_points",
]

#: how a mesh is queried (see the module docstring)
MESH_MODES = ("convex", "decomposed", "raw")
#: CoACD's concavity threshold (its default), relative to the mesh's size
DEFAULT_CONCAVITY = 0.05
_POINT_SUFFIXES = (".npy", ".ply")


def mesh_obstacle(
    name: str,
    *,
    file,
    center,
    rotation=None,
    motion: Motion | None = None,
    mode: str | None = None,
    decompose: bool | None = None,
    scale=1.0,
    concavity: float | None = None,
) -> Obstacle:
    """The mesh in ``file`` as an obstacle, its file's origin at ``center`` (3,) (world, model
    units) turned by ``rotation``: ``mode`` one of :data:`MESH_MODES` (default ``convex``;
    ``decompose=True`` is ``mode="decomposed"``), ``scale`` a number or 3 (per axis of the
    file, file units to model units), ``concavity`` CoACD's threshold (decomposed only)."""
    mode = _mode(mode, decompose)
    if concavity is not None and mode != "decomposed":
        raise ConfigError("concavity goes with mode: decomposed", field="concavity")
    factors = _scale(scale)
    path = _file(file)
    vertices, faces = read_mesh(path)
    # a decomposed mesh keeps its hull as the shape that holds every piece
    geometry = _bvh(vertices * factors, faces) if mode == "raw" else _hull(vertices * factors, faces)
    pieces: tuple = ()
    if mode == "decomposed":  # decomposed in the file's coordinates (the cache's), then scaled: still convex
        parts = decomposition(path, vertices, faces, concavity=DEFAULT_CONCAVITY if concavity is None else concavity)
        pieces = tuple(_hull(v * factors, f) for v, f in parts)
    sizes = {"file": str(path), "mode": mode, "scale": factors.tolist(), "pieces": max(len(pieces), 1)}
    return Obstacle(
        name=name,
        shape="mesh",
        geometry=geometry,
        center=np.asarray(center, dtype=float),
        rotation=np.eye(3) if rotation is None else rotation,
        sizes=sizes,
        motion=motion,
        pieces=pieces,
    )


def points_obstacle(
    name: str, *, resolution, center, points=None, file=None, rotation=None, motion: Motion | None = None
) -> Obstacle:
    """A point cloud as an octree of cells of ``resolution`` (model units): ``points`` (N, 3)
    or a ``file`` (.npy, .ply), in the obstacle's frame."""
    if (points is None) == (file is None):
        raise ConfigError("give exactly one of points (N x 3) and file (.npy or .ply)", field="file")
    resolution = _positive(resolution, "resolution")
    sizes: dict = {"resolution": resolution}
    if file is not None:
        path = _file(file)
        cloud = read_points(path)
        sizes["file"] = str(path)
    else:
        cloud = _cloud(points, what="points", field="points")
    sizes["points"] = len(cloud)
    octree = coal.makeOctree(np.ascontiguousarray(cloud, dtype=float), resolution)
    return Obstacle(
        name=name,
        shape="points",
        geometry=octree,
        center=np.asarray(center, dtype=float),
        rotation=np.eye(3) if rotation is None else rotation,
        sizes=sizes,
        motion=motion,
    )


def world_obstacles(urdf, *, package_dirs: Sequence = (), meshes: str = "convex") -> list[Obstacle]:
    """One static obstacle per collision geometry of ``urdf`` fixed to the world, at the URDF's
    placement (see the module docstring); ``meshes``: ``convex`` (hulls) or ``raw``. Errors name
    ``world.urdf``."""
    if meshes not in ("convex", "raw"):
        raise ConfigError(f"must be convex or raw (got {meshes!r})", field="world.meshes")
    path = Path(urdf).expanduser()
    if not path.is_file():
        raise ConfigError(f"URDF file not found: {path}", field="world.urdf")
    try:
        xml = _read_urdf(path, validate=True)
        model = pin.buildModelFromXML(xml)
        dirs = [str(p) for p in [*package_dirs, path.parent]]
        geometry = pin.buildGeomFromUrdfString(model, xml, pin.COLLISION, package_dirs=dirs)
    except ConfigError as exc:
        raise ConfigError(exc.message, field="world.urdf") from None
    except (ValueError, RuntimeError) as exc:
        raise ConfigError(f"cannot load URDF {path}: {exc}", field="world.urdf") from None
    fixed = [g for g in geometry.geometryObjects if g.parentJoint == 0]
    if not fixed:
        raise ConfigError(f"{path} has no collision geometry fixed to the world", field="world.urdf")
    links = [model.frames[g.parentFrame].name for g in fixed]
    counts = {link: links.count(link) for link in links}
    seen: dict[str, int] = {}
    out = []
    for link, geom in zip(links, fixed):
        k = seen[link] = seen.get(link, -1) + 1
        name = link if counts[link] == 1 else f"{link}_{k}"
        out.append(_urdf_obstacle(name, geom, meshes=meshes, where=path))
    return out


# --- reading -----------------------------------------------------------------------------------
def read_mesh(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (V, 3), faces (F, 3)) of the mesh in ``path``, duplicate vertices merged;
    ConfigError (field ``file``) for a file that is missing, unreadable, not a mesh or has
    non-finite vertices."""
    import trimesh

    try:
        mesh = trimesh.load(str(path), force="mesh", process=False)
    except Exception as exc:  # trimesh raises many types for files it cannot read
        raise ConfigError(f"cannot read mesh {path}: {_reason(exc)}", field="file") from None
    vertices = np.asarray(getattr(mesh, "vertices", np.empty((0, 3))), dtype=float)
    faces = np.asarray(getattr(mesh, "faces", np.empty((0, 3))), dtype=np.int64)
    if len(faces) == 0 or len(vertices) < 3:
        raise ConfigError(
            f"{path} holds no triangle mesh (found {len(vertices)} vertices, {len(faces)} faces)", field="file"
        )
    if not np.all(np.isfinite(vertices)):
        raise ConfigError(f"{path} has non-finite vertex coordinates", field="file")
    mesh.merge_vertices()
    return np.asarray(mesh.vertices, dtype=float), np.asarray(mesh.faces, dtype=np.int64)


def read_points(path: Path) -> np.ndarray:
    """(N, 3) points of a ``.npy`` array or the vertices of a ``.ply`` file."""
    suffix = path.suffix.lower()
    if suffix not in _POINT_SUFFIXES:
        raise ConfigError(f"{path}: expected a .npy or .ply file of points", field="file")
    try:
        if suffix == ".npy":
            data = np.load(path, allow_pickle=False)
        else:
            import trimesh

            data = trimesh.load(str(path), process=False).vertices
    except Exception as exc:  # numpy and trimesh raise many types for files they cannot read
        raise ConfigError(f"cannot read points {path}: {_reason(exc)}", field="file") from None
    return _cloud(data, what=str(path), field="file")


def decomposition(
    path: Path, vertices: np.ndarray, faces: np.ndarray, *, concavity: float = DEFAULT_CONCAVITY
) -> list[tuple[np.ndarray, np.ndarray]]:
    """CoACD's convex pieces (vertices, faces) of the mesh of ``path`` (its file's coordinates),
    read from ``<file>.coacd.npz`` when its key (the file's SHA-256, CoACD's version, the
    parameters) matches, else computed and cached there."""
    try:
        import coacd
    except ImportError:
        raise ConfigError("mode: decomposed needs the coacd package (pip install coacd)", field="mode") from None
    if _positive(concavity, "concavity") > 1:
        raise ConfigError(f"must be in (0, 1], got {concavity!r}", field="concavity")
    try:
        coacd_version = version("coacd")
    except PackageNotFoundError:  # pragma: no cover - an unpackaged build
        coacd_version = "?"
    key = f"{hashlib.sha256(path.read_bytes()).hexdigest()} coacd {coacd_version} threshold={concavity!r} seed=0"
    cache = path.with_name(path.name + ".coacd.npz")
    pieces = _read_cache(cache, key)
    if pieces is None:
        coacd.set_log_level("error")
        try:
            parts = coacd.run_coacd(coacd.Mesh(vertices, faces), threshold=float(concavity), seed=0)
        except Exception as exc:  # CoACD's own errors
            raise ConfigError(f"CoACD cannot decompose {path}: {_reason(exc)}", field="file") from None
        pieces = [(np.asarray(v, dtype=float), np.asarray(f, dtype=np.int64)) for v, f in parts]
        if not pieces:
            raise ConfigError(f"CoACD found no convex piece in {path}", field="file")
        _write_cache(cache, key, pieces)
    return pieces


def geometry_points(geometry) -> np.ndarray:
    """(V, 3) points of a coal geometry in its frame, to draw or bound it: the vertices of a
    mesh or convex, the corners of an octree's occupied cells, else its bounding box's corners."""
    if isinstance(geometry, coal.BVHModelBase):
        return np.asarray(geometry.vertices(), dtype=float).reshape(-1, 3)
    if isinstance(geometry, coal.ConvexBase):
        return np.asarray(geometry.points(), dtype=float).reshape(-1, 3)
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
    if isinstance(geometry, coal.OcTree):
        boxes = np.asarray(geometry.toBoxes(), dtype=float).reshape(-1, 6)
        return (boxes[:, None, :3] + 0.5 * boxes[:, None, 3:4] * corners[None]).reshape(-1, 3)
    geometry.computeLocalAABB()
    low, high = np.asarray(geometry.aabb_local.min_), np.asarray(geometry.aabb_local.max_)
    return 0.5 * (low + high) + 0.5 * (high - low) * corners


# --- helpers -----------------------------------------------------------------------------------
def _mode(mode, decompose) -> str:
    if decompose is not None and not isinstance(decompose, bool):
        raise ConfigError(f"decompose must be true or false, got {decompose!r}", field="decompose")
    if decompose:
        if mode not in (None, "decomposed"):
            raise ConfigError(f"decompose: true contradicts mode: {mode}", field="decompose")
        return "decomposed"
    if decompose is False and mode == "decomposed":
        raise ConfigError("decompose: false contradicts mode: decomposed", field="decompose")
    mode = "convex" if mode is None else mode
    if mode not in MESH_MODES:
        raise ConfigError(f"must be one of {', '.join(MESH_MODES)} (got {mode!r})", field="mode")
    return mode


def _positive(value, field: str) -> float:
    """A finite number > 0, else ConfigError naming ``field``."""
    try:
        number = float(value) if not isinstance(value, (bool, str)) else np.nan
    except (TypeError, ValueError):
        number = np.nan
    if not (np.isfinite(number) and number > 0):
        raise ConfigError(f"must be a number > 0, got {value!r}", field=field)
    return number


def _scale(scale) -> np.ndarray:
    try:
        factors = np.broadcast_to(np.asarray(scale, dtype=float).reshape(-1), (3,)).copy()
    except (TypeError, ValueError):
        raise ConfigError(f"scale must be a number or 3 numbers > 0, got {scale!r}", field="scale") from None
    if isinstance(scale, bool) or not np.all(np.isfinite(factors) & (factors > 0)):
        raise ConfigError(f"scale must be a number or 3 numbers > 0, got {scale!r}", field="scale")
    return factors


def _file(file) -> Path:
    if not isinstance(file, (str, os.PathLike)) or not str(file):
        raise ConfigError(f"expected a file path, got {file!r}", field="file")
    path = Path(file).expanduser()
    if not path.is_file():
        raise ConfigError(f"file not found: {path}", field="file")
    return path


def _cloud(data, *, what: str, field: str) -> np.ndarray:
    try:
        cloud = np.asarray(data, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"{what}: expected an N x 3 array of numbers", field=field) from None
    if cloud.ndim != 2 or cloud.shape[1] != 3 or len(cloud) == 0:
        raise ConfigError(f"{what}: expected an N x 3 array with N >= 1, got shape {cloud.shape}", field=field)
    if not np.all(np.isfinite(cloud)):
        raise ConfigError(f"{what}: has non-finite coordinates", field=field)
    return cloud


def _reason(exc: Exception) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text[:120]}" if text else type(exc).__name__


def _bvh(vertices: np.ndarray, faces: np.ndarray) -> coal.BVHModelOBBRSS:
    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(len(faces), len(vertices))
    bvh.addVertices(np.ascontiguousarray(vertices, dtype=float))
    bvh.addTriangles(np.ascontiguousarray(faces, dtype=np.int64))
    bvh.endModel()
    return bvh


def _hull(vertices: np.ndarray, faces: np.ndarray) -> coal.Convex:
    bvh = _bvh(vertices, faces)
    bvh.buildConvexRepresentation(False)
    return bvh.convex


def _read_cache(cache: Path, key: str):
    try:
        with np.load(cache, allow_pickle=False) as data:
            if str(data["key"]) != key:
                return None
            counts, vertices, faces = data["counts"], data["vertices"], data["faces"]
    except Exception:  # missing, stale or damaged (numpy and zipfile raise many types): decompose again
        return None
    v_ends, f_ends = np.cumsum(counts[:, 0]), np.cumsum(counts[:, 1])
    return [
        (vertices[v_end - nv : v_end], faces[f_end - nf : f_end])
        for (nv, nf), v_end, f_end in zip(counts, v_ends, f_ends)
    ]


def _write_cache(cache: Path, key: str, pieces) -> None:
    """The pieces into ``cache`` (one .npz), whole or not at all; a folder that cannot be written
    leaves no cache."""
    counts = np.array([[len(v), len(f)] for v, f in pieces], dtype=np.int64)
    buffer = io.BytesIO()
    np.savez(
        buffer,
        key=np.array(key),
        counts=counts,
        vertices=np.vstack([v for v, _ in pieces]),
        faces=np.vstack([f for _, f in pieces]),
    )
    with contextlib.suppress(OSError):  # a read-only folder: no cache
        write_file(cache, buffer.getvalue())


def _urdf_obstacle(name: str, geom: pin.GeometryObject, *, meshes: str, where: Path) -> Obstacle:
    """A static obstacle of one URDF collision geometry (placed in the world by the URDF)."""
    shape, placement = geom.geometry, geom.placement
    center, rotation = placement.translation.copy(), placement.rotation.copy()
    if isinstance(shape, coal.Sphere):
        return sphere(name, center, shape.radius)
    if isinstance(shape, coal.Box):
        return box(name, center, 2.0 * np.asarray(shape.halfSide), rotation=rotation)
    if isinstance(shape, coal.Cylinder):
        return cylinder(name, center, shape.radius, 2.0 * shape.halfLength, rotation=rotation)
    if isinstance(shape, coal.Capsule):
        return capsule(name, center, shape.radius, 2.0 * shape.halfLength, rotation=rotation)
    if isinstance(shape, coal.BVHModelBase):
        if meshes == "convex":
            shape.buildConvexRepresentation(False)
            shape = shape.convex
        sizes = {"file": geom.meshPath, "mode": meshes, "scale": np.asarray(geom.meshScale).tolist(), "pieces": 1}
        return Obstacle(name=name, shape="mesh", geometry=shape, center=center, rotation=rotation, sizes=sizes)
    raise ConfigError(
        f"{where}: link geometry {geom.name!r} is a {type(shape).__name__}; expected a box, sphere, cylinder or mesh",
        field="world.urdf",
    )
