"""The private parts of other packages that redundancy uses, in one place, with the versions
they were checked against (pyproject.toml pins the same ranges).

* numpy's ``linalg._umath_linalg.eigh_lo``: the LAPACK kernel behind ``np.linalg.eigh`` without
  its per-call wrapper, whose checks take about 40 % of the time of a small pseudo-inverse (a
  3 x 7 J_e, at every step); checked on numpy 1.26-2.4. Elsewhere, ``np.linalg.eigh`` (same
  results, slower).
* meshcat's server-side scene tree (``meshcat.servers.tree``) and the page its server builds for
  ``static_html``, so that a page can be recorded with no server; checked on meshcat 0.3.2.
* coal's distance between a shape and an ``OcTree`` gives the octree's witness point first and
  the normal from the octree, whatever the order of the arguments (coal 3.0.3):
  :func:`octree_distance_swapped` probes it once, so that a coal that changes it is read right.
* coal's EPA (coal 3.0.3, at an EPA tolerance of 1e-9) can fail on a cylinder, a capsule deep
  inside one near its axis: every face of its polytope is dropped and the distance comes back
  -DBL_MAX (witness points +-DBL_MAX / 2). An answer no two such shapes can give (below
  -:func:`deepest_penetration`, or not finite) is queried again at EPA_FALLBACK's looser
  tolerances (:func:`distance_checked`; redundancy.model.distance_queries does the same in a
  GeometryData, its cached GJK guess reset).
"""

from __future__ import annotations

import functools
import math
from importlib.metadata import version

import numpy as np

__all__ = [
    "eigh",
    "octree_distance_swapped",
    "deepest_penetration",
    "distance_checked",
    "EPA_FALLBACK",
    "SceneTree",
    "find_node",
    "walk",
    "MESHCAT_PAGE",
    "MESHCAT_VERSIONS",
    "NUMPY_VERSIONS",
]

#: versions these were checked against: [first, last] major.minor
NUMPY_VERSIONS = ("1.26", "2.4")
MESHCAT_VERSIONS = ("0.3", "0.3")


def _within(installed: str, versions: tuple[str, str]) -> bool:
    parts = tuple(int(p) for p in installed.split(".")[:2] if p.isdigit())
    first, last = (tuple(int(p) for p in v.split(".")) for v in versions)
    return first <= parts <= last


if _within(np.__version__, NUMPY_VERSIONS):
    try:
        from numpy.linalg import _umath_linalg
    except ImportError:  # pragma: no cover - another numpy layout
        _umath_linalg = None
else:  # pragma: no cover - a numpy not checked
    _umath_linalg = None


def eigh(matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (ascending) and eigenvectors of a symmetric matrix, as np.linalg.eigh."""
    if _umath_linalg is None or matrix.dtype != np.float64 or not math.isfinite(matrix.trace()):
        return np.linalg.eigh(matrix)  # its errors (non-finite input) as before
    return _umath_linalg.eigh_lo(matrix, signature="d->dd")


@functools.cache
def octree_distance_swapped() -> bool:
    """Whether ``coal.distance(shape, T1, octree, T2, ...)`` gives the octree's witness point as
    point 1 and the normal from the octree to the shape (coal 3.0.3 does): a sphere of radius
    0.1 at x = 1 against the one cell [0, 0.1]^3 of an octree, queried sphere first."""
    import coal

    result = coal.DistanceResult()
    coal.distance(
        coal.Sphere(0.1),
        coal.Transform3s(np.eye(3), np.array([1.0, 0.0, 0.0])),
        coal.makeOctree(np.zeros((1, 3)), 0.1),
        coal.Transform3s(),
        coal.DistanceRequest(),
        result,
    )
    return bool(result.getNearestPoint1()[0] < 0.5)


#: EPA tolerances (model units) an impossible answer is queried again at, in turn
EPA_FALLBACK = (1e-8, 1e-7, 1e-6, 1e-5)


def deepest_penetration(first, second) -> float:
    """The most two shapes can penetrate (model units): the sum of their bounding spheres' radii
    (coal's local AABB spheres): a translation by that much separates the spheres, so the shapes."""
    for shape in (first, second):
        shape.computeLocalAABB()
    return float(first.aabb_radius) + float(second.aabb_radius)


def distance_checked(first, placement1, second, placement2, request, result, *, distance: float | None = None) -> float:
    """``coal.distance`` with the fallback of the module docstring: an impossible answer is
    queried again at the EPA_FALLBACK tolerances (a fresh request each: no cached guess);
    ``distance``: coal's answer, already in ``result`` (then only a fallback is queried)."""
    import coal

    if distance is None:
        distance = coal.distance(first, placement1, second, placement2, request, result)
    if distance >= 0.0:
        return distance
    floor = -deepest_penetration(first, second)
    for tolerance in EPA_FALLBACK:
        if distance >= floor:
            return distance
        retry = coal.DistanceRequest()
        retry.gjk_tolerance, retry.epa_tolerance = request.gjk_tolerance, tolerance
        result.clear()  # a result keeps the least distance it has seen: -DBL_MAX
        distance = coal.distance(first, placement1, second, placement2, retry, result)
    if distance >= floor:
        return distance
    from .errors import SolveError

    raise SolveError(f"coal's distance query failed at every EPA tolerance tried ({distance:g})")


if not _within(version("meshcat"), MESHCAT_VERSIONS):  # pragma: no cover
    raise ImportError(
        f"redundancy's offline pages need meshcat {MESHCAT_VERSIONS[0]}.x "
        f"(installed: {version('meshcat')}); pyproject.toml pins it"
    )
from meshcat.servers.tree import SceneTree, find_node, walk  # noqa: E402

#: the page meshcat's server answers ``get_scene`` with (meshcat/servers/zmqserver.py, 0.3.2);
#: fields ``mainminjs`` (the viewer script) and ``commands`` (the drawing commands)
MESHCAT_PAGE = """
                <!DOCTYPE html>
                <html>
                    <head> <meta charset=utf-8> <title>MeshCat</title> </head>
                    <body>
                        <div id="meshcat-pane">
                        </div>
                        <script>
                            {mainminjs}
                        </script>
                        <script>
                            var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
                            {commands}
                        </script>
                         <style>
                            body {{margin: 0; }}
                            #meshcat-pane {{
                                width: 100vw;
                                height: 100vh;
                                overflow: hidden;
                            }}
                        </style>
                        <script id="embedded-json"></script>
                    </body>
                </html>
            """
