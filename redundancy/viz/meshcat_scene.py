"""The meshcat scene of a result, and its animation.

It shows the robot (its visual or collision geometry, through Pinocchio's ``MeshcatVisualizer``),
the obstacles (their coal shapes as queried, translucent: the safety zone the clearance is
measured to; a mesh as its hull, its convex pieces or its triangles, a point cloud as the cubes
of its octree's occupied cells),
the desired end-effector path, and, per (link, obstacle) pair, the collidable point on the link,
the nearest point on the obstacle and the shortest-distance segment between them. The animation
plays the trajectory with all of these moving; obstacles follow ``Obstacle.placement(t)``.

The witness points are recomputed from q at each frame through the problem's ``Proximity``
(the rollout records only the robot side), so the solve loop carries nothing extra. Between two
path points the frames interpolate q linearly, and every frame is exact kinematics at its q.

Works on any :class:`meshcat.Visualizer`: a live server (:mod:`redundancy.viz.live`) or the
offline recorder that writes one self-contained page (:mod:`redundancy.viz.static_page`).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import coal
import meshcat.geometry as mg
import meshcat.transformations as mtf
import numpy as np
import pinocchio as pin
from meshcat.animation import Animation

from ..errors import ConfigError
from ..kinematics.state import KinematicState
from ..model.obstacle_files import geometry_points

__all__ = ["GEOMETRIES", "Frames", "MeshcatScene", "sample_frames", "default_playback_s"]

#: which robot geometry to show
GEOMETRIES = ("visual", "collision", "both")

ROOT = "redundancy"
_OBSTACLE_COLOR = 0xD62728
_ROBOT_POINT_COLOR = 0x1F77B4
_OBSTACLE_POINT_COLOR = 0xFF7F0E
_SEGMENT_COLOR = 0xFF7F0E
_PATH_COLOR = 0x111111


def default_playback_s(result) -> float:
    """Playback length of the animation (s): the path's duration, but at least 4 s (the thesis'
    pseudo-time lasts 19 ms) and at most 60 s."""
    return float(min(max(result.problem.path.duration, 4.0), 60.0))


@dataclass(frozen=True, eq=False)
class Frames:
    """The animation's frames: configurations, times and the pairs' witness points."""

    t: np.ndarray  #: (F,) problem time of each frame, s
    q: np.ndarray  #: (F, nq)
    robot_points: np.ndarray  #: (F, P, 3) collidable points x_k on the links
    obstacle_points: np.ndarray  #: (F, P, 3) nearest points on the obstacles
    clearance: np.ndarray  #: (F, P)
    path_point: np.ndarray  #: (F,) fractional path point index k of each frame

    def __len__(self) -> int:
        return len(self.t)


def sample_frames(result, *, substeps: int = 1) -> Frames:
    """Frames at every path point and ``substeps - 1`` linearly interpolated configurations
    between two path points; witness points from the problem's proximity at each frame."""
    if substeps < 1:
        raise ConfigError(f"must be >= 1 (got {substeps})", field="substeps")
    problem, tr = result.problem, result.trajectory
    n = len(tr.times)
    s = np.arange((n - 1) * substeps + 1) / substeps  # fractional path index
    lo = np.minimum(np.floor(s).astype(int), n - 1)
    hi = np.minimum(lo + 1, n - 1)
    w = (s - lo)[:, None]
    q = (1.0 - w) * tr.q[lo] + w * tr.q[hi]
    t = np.interp(s, np.arange(n), tr.times)
    P = problem.proximity.size
    robot_points = np.zeros((len(s), P, 3))
    obstacle_points = np.zeros((len(s), P, 3))
    clearance = np.zeros((len(s), P))
    state = KinematicState(problem.robot)  # the frames' own kinematic data
    for i in range(len(s)):
        state.update(q[i])
        if P:
            snap = problem.proximity.compute(state, float(t[i]))
            robot_points[i] = snap.witness
            obstacle_points[i] = snap.obstacle_witness
            clearance[i] = snap.clearance
    return Frames(t, q, robot_points, obstacle_points, clearance, s)


def _meshcat_shape(name: str, geometry):
    """The meshcat geometry of a coal geometry (Pinocchio's loaders), None if unsupported."""
    from pinocchio.visualize.meshcat_visualizer import loadMesh, loadOctree, loadPrimitive

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        if isinstance(geometry, coal.OcTree):
            return loadOctree(geometry)
        if isinstance(geometry, coal.BVHModelBase):
            return loadMesh(geometry)
        return loadPrimitive(pin.GeometryObject(name, 0, 0, pin.SE3.Identity(), geometry))


def _material(color: int, *, opacity: float = 1.0, wireframe: bool = False):
    return mg.MeshLambertMaterial(color=color, opacity=opacity, wireframe=wireframe)


def _segment_transform(a: np.ndarray, b: np.ndarray, *, floor: float) -> tuple[np.ndarray, np.ndarray]:
    """The rigid transform and the scale that map meshcat's unit cylinder (along y, centred) to
    the segment from a to b."""
    d = b - a
    length = float(np.linalg.norm(d))
    T = np.eye(4)
    T[:3, 3] = 0.5 * (a + b)
    if length > 1e-12:
        T[:3, :3] = pin.Quaternion.FromTwoVectors(np.array([0.0, 1.0, 0.0]), d / length).toRotationMatrix()
    return T, np.array([1.0, max(length, floor), 1.0])


class MeshcatScene:
    """Draws one result into a meshcat visualizer and animates it.

    ``geometry``: ``visual`` (default), ``collision`` or ``both``. Call :meth:`draw` once, then
    :meth:`show` for a still frame or :meth:`animation` for the motion."""

    def __init__(
        self, vis, result, *, geometry: str = "visual", substeps: int | None = None, playback_s: float | None = None
    ) -> None:
        if geometry not in GEOMETRIES:
            raise ConfigError(f"unknown geometry {geometry!r}; use one of {', '.join(GEOMETRIES)}", field="--geometry")
        if playback_s is not None and not (playback_s > 0 and math.isfinite(playback_s)):
            raise ConfigError(f"must be a positive number of seconds (got {playback_s})", field="--playback")
        self.vis, self.result, self.geometry = vis, result, geometry
        self.playback_s = float(playback_s) if playback_s is not None else default_playback_s(result)
        segments = max(result.trajectory.steps, 1)
        if substeps is None:  # about 30 frames per second of playback, at least every path point
            substeps = max(1, math.ceil(30.0 * self.playback_s / segments))
        self.frames = sample_frames(result, substeps=substeps)
        problem = result.problem
        robot = problem.robot
        self.scale = max(problem.reach, 1e-6)  #: model length scale (sizes of markers)
        from pinocchio.visualize import MeshcatVisualizer

        def chosen(model, wanted: bool):
            return model if wanted and model is not None else pin.GeometryModel()

        visual = chosen(robot.visual_model, geometry in ("visual", "both"))
        collision = chosen(robot.collision_model, geometry in ("collision", "both"))
        if geometry == "visual" and visual.ngeoms == 0:  # no visual geometry: show the collision one
            collision = chosen(robot.collision_model, True)
        # an empty geometry model, not None, for a group not shown (Pinocchio's loader needs one)
        self.viz = MeshcatVisualizer(robot.model, collision, visual)
        self.robot_root = f"{ROOT}/robot"

    # --- drawing ------------------------------------------------------------------------------
    def draw(self) -> MeshcatScene:
        """Load every object and place it at the first frame; set the camera."""
        vis, viz, problem = self.vis, self.viz, self.result.problem
        vis[ROOT].delete()
        viz.initViewer(viewer=vis)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # e.g. zero-radius capsules
            viz.loadViewerModel(rootNodeName=self.robot_root)
        viz.displayCollisions(viz.collision_model.ngeoms > 0)
        viz.displayVisuals(viz.visual_model.ngeoms > 0)
        for obstacle in problem.obstacles:
            self._draw_obstacle(obstacle)
        self._draw_path()
        marker = 0.02 * self.scale
        for label in problem.pair_labels:
            base = vis[f"{ROOT}/pairs/{label}"]
            base["robot_point"].set_object(mg.Sphere(marker), _material(_ROBOT_POINT_COLOR))
            base["obstacle_point"].set_object(mg.Sphere(marker), _material(_OBSTACLE_POINT_COLOR))
            base["segment"].set_object(mg.Cylinder(1.0, 0.35 * marker), _material(_SEGMENT_COLOR))
        self.set_camera()
        self.show(0)
        return self

    def _draw_obstacle(self, obstacle) -> None:
        """Each piece of the obstacle (``piece<k>`` under its node when it has several)."""
        node = self.vis[f"{ROOT}/obstacles/{obstacle.name}"]
        pieces = obstacle.pieces
        for k, piece in enumerate(pieces):
            shape = _meshcat_shape(obstacle.name, piece)
            if shape is None:
                shape = mg.Sphere(0.03 * self.scale)  # an unsupported shape: a marker at its placement
            where = node if len(pieces) == 1 else node[f"piece{k}"]
            where["zone"].set_object(shape, _material(_OBSTACLE_COLOR, opacity=0.35))
            where["outline"].set_object(shape, _material(_OBSTACLE_COLOR, opacity=0.6, wireframe=True))

    def _draw_path(self) -> None:
        from .figures import _desired_positions

        desired = _desired_positions(self.result)
        node = self.vis[f"{ROOT}/path"]
        node["desired"].set_object(
            mg.Line(mg.PointsGeometry(desired.T.astype(np.float32)), mg.LineBasicMaterial(color=_PATH_COLOR))
        )
        node["points"].set_object(
            mg.Points(
                mg.PointsGeometry(desired.T.astype(np.float32)),
                mg.PointsMaterial(size=0.012 * self.scale, color=_PATH_COLOR),
            )
        )

    def set_camera(self) -> None:
        """Look at the whole scene: from above for a planar one, obliquely for a 3D one."""
        robot_points = np.array([np.zeros(3), *self._chain_points()])
        points = np.vstack([robot_points, *self._obstacle_points()])
        low, high = points.min(axis=0), points.max(axis=0)
        center = 0.5 * (low + high)
        radius = max(0.5 * float(np.linalg.norm(high - low)), 1e-3)
        z = robot_points[:, 2]
        planar = float(z.max() - z.min()) < 1e-6 * radius  # the arm moves in the x-y plane
        direction = np.array([0.0, -0.05, 1.0]) if planar else np.array([1.0, -1.2, 0.8])
        offset = direction / np.linalg.norm(direction) * radius * (1.9 if planar else 2.4)
        # meshcat's camera orbits the viewer's origin (its target cannot be set in meshcat 0.3):
        # shift the world (our scene, the grid and the axes) so that the scene's centre is there
        shift = mtf.translation_matrix(-center)
        for node in ("/meshcat", "/Grid", "/Axes"):
            self.vis[node].set_transform(shift)
        # a top view of a planar arm: meshcat's 20 x 20 grid would end inside the picture
        self.vis["/Grid"].set_property("visible", not planar)
        # the camera node's frame is y-up: world (x, y, z) is (x, z, -y) there
        self.vis["/Cameras/default/rotated/<object>"].set_property(
            "position", [float(offset[0]), float(offset[2]), float(-offset[1])]
        )

    def _chain_points(self) -> list[np.ndarray]:
        state, q = KinematicState(self.result.problem.robot), self.result.trajectory.q
        pts = []
        for k in (0, len(q) // 2, len(q) - 1):
            pts.extend(state.update(q[k]).joint_origins())
        return pts

    def _obstacle_points(self) -> list[np.ndarray]:
        pts = []
        t0, t1 = float(self.frames.t[0]), float(self.frames.t[-1])
        for obstacle in self.result.problem.obstacles:
            local = np.vstack([geometry_points(piece) for piece in obstacle.pieces])
            for t in (t0, t1):
                placement = obstacle.placement(t)
                world = local @ placement.rotation.T + placement.translation
                pts.extend([world.min(axis=0), world.max(axis=0)])
        return pts

    # --- placing ------------------------------------------------------------------------------
    def _placements(self, i: int):
        """(node path, 4x4 transform, scale or None) of every moving node at frame i."""
        viz, fr, problem = self.viz, self.frames, self.result.problem
        q, t = fr.q[i], float(fr.t[i])
        pin.forwardKinematics(viz.model, viz.data, q)
        out = []
        for kind, gm, gd in (
            (pin.GeometryType.VISUAL, viz.visual_model, viz.visual_data),
            (pin.GeometryType.COLLISION, viz.collision_model, viz.collision_data),
        ):
            if gm.ngeoms == 0:
                continue
            pin.updateGeometryPlacements(viz.model, viz.data, gm, gd)
            for gid, geom in enumerate(gm.geometryObjects):
                scale = np.asarray(geom.meshScale, dtype=float)
                out.append(
                    (
                        viz.getViewerNodeName(geom, kind),
                        gd.oMg[gid].homogeneous,
                        None if np.allclose(scale, 1.0) else scale,
                    )
                )
        for obstacle in problem.obstacles:
            out.append((f"{ROOT}/obstacles/{obstacle.name}", obstacle.placement(t).homogeneous, None))
        for j, label in enumerate(problem.pair_labels):
            a, b = fr.robot_points[i, j], fr.obstacle_points[i, j]
            out.append((f"{ROOT}/pairs/{label}/robot_point", mtf.translation_matrix(a), None))
            out.append((f"{ROOT}/pairs/{label}/obstacle_point", mtf.translation_matrix(b), None))
            T, scale = _segment_transform(a, b, floor=1e-6 * self.scale)
            out.append((f"{ROOT}/pairs/{label}/segment", T, scale))
        return out

    def show(self, i: int) -> None:
        """Place everything at frame ``i`` (a still picture)."""
        for path, T, scale in self._placements(i):
            M = T.copy()
            if scale is not None:
                M[:3, :3] = M[:3, :3] * scale[None, :]
            self.vis[path].set_transform(M)

    def animation(self) -> Animation:
        """The whole motion as a meshcat animation lasting :attr:`playback_s` seconds."""
        frames = len(self.frames)
        fps = (frames - 1) / self.playback_s if frames > 1 else 1.0
        anim = Animation(default_framerate=fps)
        for i in range(frames):
            with anim.at_frame(self.vis, i) as frame:
                for path, T, scale in self._placements(i):
                    frame[path].set_transform(T)
                    if scale is not None:
                        frame[path].set_property("scale", "vector3", [float(v) for v in scale])
        return anim

    def play(self, *, repetitions: int = 1) -> None:
        """Send the animation to the visualizer; it starts playing."""
        self.vis.set_animation(self.animation(), play=True, repetitions=repetitions)
