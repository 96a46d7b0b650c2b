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
"""

from __future__ import annotations

import functools
import math
from importlib.metadata import version

import numpy as np

__all__ = ["eigh", "octree_distance_swapped", "SceneTree", "find_node", "walk", "MESHCAT_PAGE",
           "MESHCAT_VERSIONS", "NUMPY_VERSIONS"]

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
    coal.distance(coal.Sphere(0.1), coal.Transform3s(np.eye(3), np.array([1.0, 0.0, 0.0])),
                  coal.makeOctree(np.zeros((1, 3)), 0.1), coal.Transform3s(), coal.DistanceRequest(), result)
    return bool(result.getNearestPoint1()[0] < 0.5)


if not _within(version("meshcat"), MESHCAT_VERSIONS):  # pragma: no cover
    raise ImportError(f"redundancy's offline pages need meshcat {MESHCAT_VERSIONS[0]}.x "
                      f"(installed: {version('meshcat')}); pyproject.toml pins it")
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
