"""Problems from a planner's own objects: the one builder of a :class:`Problem`.

A planner holds a robot (a URDF file or text, an example-robot-data name, a Pinocchio model with
its collision geometry), obstacles it perceives, a Cartesian path (positions, or poses as
``x, y, z, qw, qx, qy, qz`` rows, CppFlow's CSV order, or ``pin.SE3``) with its times, and a
start configuration. :func:`problem` turns them into a checked :class:`Problem`;
:func:`obstacle` makes one obstacle with its motion (a primitive shape, a mesh or a point
cloud), :func:`world_obstacles` those of a cell's URDF. The YAML loader
(:mod:`redundancy.io.build`) translates a config into the same calls. Every mistake is a
:class:`~redundancy.errors.ConfigError` (or ModelError) naming the argument.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..errors import ConfigError
from ..kinematics.state import KinematicState
from ..settings import SchemeSettings
from ..tolerances import TOLERANCES
from .limits import MotionLimits, motion_limits
from .obstacle_files import mesh_obstacle, points_obstacle, world_obstacles as _world_obstacles
from .obstacles import FILE_SHAPES, SHAPES, LinearMotion, Motion, Obstacle, WaypointMotion, make_obstacle
from .paths import TaskPath, task_path
from .problem import Problem
from .proximity import Proximity
from .reach import reach_margin
from .robot import ORIENTATION_AXES, RobotModel
from .urdf import load_robot, robot_from_models

__all__ = [
    "problem",
    "obstacle",
    "world_obstacles",
    "make_obstacles",
    "make_robot",
    "FunctionMotion",
    "RobotSource",
    "PathInput",
]

#: what ``robot=`` accepts (see :func:`make_robot`)
RobotSource = str | Path | tuple | RobotModel
#: what ``path=`` accepts (see :func:`problem`)
PathInput = np.ndarray | Sequence | TaskPath


@dataclass(frozen=True, eq=False)
class FunctionMotion(Motion):
    """A centre given by the planner as a function of time: c(t) = ``position(t)`` (world, model
    units, t in s); offset(t) = c(t) - c(0)."""

    position: Callable[[float], Any]
    _c0: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_c0", _point(self.position(0.0), "motion"))

    def offset(self, t: float) -> np.ndarray:
        return _point(self.position(t), "motion") - self._c0


def obstacle(
    shape: str,
    *,
    name: str,
    center: Sequence[float] | None = None,
    radius: float | None = None,
    size: Sequence[float] | None = None,
    length: float | None = None,
    rotation: np.ndarray | None = None,
    motion: Motion | Callable[[float], Any] | Mapping | None = None,
    file: str | Path | None = None,
    mode: str | None = None,
    decompose: bool | None = None,
    scale: float | Sequence[float] | None = None,
    concavity: float | None = None,
    points: np.ndarray | None = None,
    resolution: float | None = None,
) -> Obstacle:
    """One obstacle: ``shape`` one of ``sphere`` (``radius``), ``box`` (``size``: full edge
    lengths along its axes), ``capsule`` and ``cylinder`` (``radius``, ``length`` along its z),
    all in model units; ``mesh`` (``file`` STL, OBJ, DAE or PLY; ``mode`` convex (default),
    decomposed (or ``decompose=True``; CoACD's ``concavity``) or raw; ``scale``, a number or 3)
    and ``points`` (``points`` (N, 3) or ``file`` .npy or .ply; ``resolution`` of the octree):
    see :mod:`redundancy.model.obstacle_files`. ``center`` (3,) world position at t = 0 (of a
    mesh or points, where their own origin goes; default the world origin); ``rotation``
    (3 x 3, world from obstacle; default identity). ``motion``: None (static), a
    :class:`Motion`, a callable c(t) -> (3,) world position of the centre at t (s) (``center``
    then defaults to c(0)), or a mapping as in a config: ``{"type": "linear", "velocity": v}``
    (model units/s, c = center + v t) or ``{"type": "waypoints", "times": [...], "points":
    [...]}`` (s, world points)."""
    if shape not in (*SHAPES, *FILE_SHAPES):
        raise ConfigError(f"unknown shape {shape!r}; use one of {', '.join((*SHAPES, *FILE_SHAPES))}", field="shape")
    if not isinstance(name, str) or not name:
        raise ConfigError("an obstacle needs a non-empty name", field="name")
    placed = _placement(shape, center, rotation, motion)
    given = {
        "radius": radius,
        "size": size,
        "length": length,
        "file": file,
        "mode": mode,
        "decompose": decompose,
        "scale": scale,
        "concavity": concavity,
        "points": points,
        "resolution": resolution,
    }
    takes = _SHAPE_KEYS[shape]
    for key, value in given.items():
        if value is not None and key not in takes:
            raise ConfigError(f"a {shape} has no {key} (it takes {', '.join(takes)})", field=key)
    if shape == "mesh":
        if file is None:
            raise ConfigError("a mesh needs its file (STL, OBJ, DAE or PLY)", field="file")
        return mesh_obstacle(
            name,
            file=file,
            mode=mode,
            decompose=decompose,
            scale=1.0 if scale is None else scale,
            concavity=concavity,
            **placed,
        )
    if shape == "points":
        return points_obstacle(name, points=points, file=file, resolution=resolution, **placed)
    for key in takes:
        value = given[key]
        values = np.atleast_1d(np.asarray(value if value is not None else np.nan, dtype=float))
        if values.size != (3 if key == "size" else 1) or not np.all(np.isfinite(values) & (values > 0)):
            raise ConfigError(
                f"a {shape} needs {key} > 0 ({'3 values' if key == 'size' else 'a number'}), got {value!r}", field=key
            )
    return make_obstacle(shape, name, **placed, radius=radius, size=size, length=length)


def _placement(shape: str, center, rotation, motion) -> dict:
    """:func:`obstacle`'s ``center``, ``rotation`` and ``motion`` checked and resolved (a callable
    motion wrapped, the centre defaulting to c(0), or the origin for a mesh or points; a mapping
    made a Motion): the keywords that place the obstacle."""
    if callable(motion) and not isinstance(motion, Motion):
        motion = FunctionMotion(motion)
        c0 = motion.position(0.0)
        if center is None:
            center = c0
        elif not np.allclose(_point(center, "center"), _point(c0, "motion"), rtol=0.0, atol=1e-12):
            raise ConfigError(f"center {list(center)} is not c(0) = {list(c0)} of the motion", field="center")
    if center is None and shape in FILE_SHAPES:
        center = np.zeros(3)
    if center is None:
        raise ConfigError("give the centre (or a motion c(t))", field="center")
    c = _point(center, "center")
    if isinstance(motion, Mapping):
        motion = _motion(dict(motion), c)
    elif motion is not None and not isinstance(motion, Motion):
        raise ConfigError(
            f"expected a Motion, a callable c(t) or a mapping, got {type(motion).__name__}", field="motion"
        )
    if rotation is not None:
        rotation = np.asarray(rotation, dtype=float)
        if rotation.shape != (3, 3) or not np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-9):
            raise ConfigError("rotation must be a 3 x 3 rotation matrix", field="rotation")
    return dict(center=c, rotation=rotation, motion=motion)


#: the keys each shape takes besides its placement and motion
_SHAPE_KEYS = {
    "sphere": ("radius",),
    "box": ("size",),
    "capsule": ("radius", "length"),
    "cylinder": ("radius", "length"),
    "mesh": ("file", "mode", "decompose", "scale", "concavity"),
    "points": ("points", "file", "resolution"),
}


def world_obstacles(
    urdf: str | Path, *, package_dirs: Sequence[Path | str] = (), meshes: str = "convex"
) -> list[Obstacle]:
    """The static obstacles of a cell's URDF: one per collision geometry fixed to the world,
    named by its link (``link_k`` when a link has several), meshes as convex hulls (or
    ``meshes="raw"``); see :func:`redundancy.model.obstacle_files.world_obstacles`."""
    return _world_obstacles(urdf, package_dirs=[Path(p) for p in package_dirs], meshes=meshes)


def make_robot(
    source: RobotSource,
    *,
    end_effector: str,
    task: Sequence[str] = ("x", "y", "z"),
    locked_joints: Sequence[str] | Mapping[str, float] = (),
    meshes: str = "convex",
    limits: Mapping[str, Sequence[float]] | None = None,
    package_dirs: Sequence[Path | str] = (),
    srdf: Path | str | None = "auto",
) -> RobotModel:
    """A :class:`RobotModel` from ``source``: a URDF file (a ``Path``, or a ``str`` naming an
    existing file or ending in ``.urdf``), a URDF text (a ``str`` starting with ``<``), an
    example-robot-data name (``"panda_collision"``), or a ``(pin.Model, pin.GeometryModel)``
    pair. ``end_effector``: a frame; ``task``: rows among x, y, z, rx, ry, rz; the others as
    :func:`redundancy.model.urdf.load_robot` (joint values in rad or m; ``srdf``: the self pairs'
    SRDF, ``"auto"`` to find one or generate them)."""
    options = dict(
        end_effector=end_effector,
        task=tuple(task),
        locked_joints=locked_joints,
        meshes=meshes,
        limits=limits,
        srdf=srdf,
    )
    if isinstance(source, RobotModel):
        raise ConfigError("already a RobotModel: pass it to problem(robot=...) as it is", field="robot")
    if isinstance(source, tuple):
        if len(source) != 2:
            raise ConfigError("expected (pin.Model, pin.GeometryModel)", field="robot")
        return robot_from_models(*source, **options)
    dirs = [Path(p) for p in package_dirs]
    if isinstance(source, Path):
        return load_robot(urdf=source, package_dirs=dirs, **options)
    if not isinstance(source, str) or not source.strip():
        raise ConfigError(
            f"expected a URDF path or text, an example-robot-data name or (pin.Model, "
            f"pin.GeometryModel), got {type(source).__name__}",
            field="robot",
        )
    if source.lstrip().startswith("<"):
        return load_robot(urdf_text=source, package_dirs=dirs, **options)
    if source.endswith(".urdf") or Path(source).expanduser().is_file():
        return load_robot(urdf=Path(source).expanduser(), package_dirs=dirs, **options)
    return load_robot(example_robot_data=source, package_dirs=dirs, **options)


def problem(
    *,
    robot: RobotSource,
    q0: Sequence[float] | np.ndarray,
    path: PathInput,
    times: Sequence[float] | np.ndarray | None = None,
    dt: float | None = None,
    obstacles: Sequence[Obstacle | Mapping] = (),
    end_effector: str | None = None,
    task: Sequence[str] | None = None,
    collidable_links: Sequence[str] | None = None,
    settings: SchemeSettings | None = None,
    locked_joints: Sequence[str] | Mapping[str, float] = (),
    meshes: str | None = None,
    limits: Mapping[str, Sequence[float]] | None = None,
    package_dirs: Sequence[Path | str] = (),
    name: str = "problem",
    motion_limits: MotionLimits | Mapping[str, Any] | str | None = None,
    source: Path | None = None,
    starts: Sequence[Sequence[float]] | None = None,
) -> Problem:
    """A checked :class:`Problem` from a planner's objects.

    ``robot``: see :func:`make_robot`, or a :class:`RobotModel` already loaded (e.g. a previous
    problem's ``.robot``; then leave ``end_effector``, ``task`` and the loading options out).
    ``q0``: (nq,) start configuration, rad (m for prismatic joints). ``path``: (N+1, 3) positions
    or (N+1, 7) poses ``x, y, z, qw, qx, qy, qz`` (world, model units), a list of ``pin.SE3``,
    or a :class:`TaskPath`; point 0 must be the end-effector at q0. ``times`` ((N+1,) s, from 0,
    evenly spaced) or ``dt`` (s per segment) give the time of each point (not for a TaskPath).
    ``task`` defaults to x, y, z for positions and to the full pose for poses.
    ``obstacles``: :func:`obstacle` results, or mappings of its arguments (a config's keys).
    ``collidable_links``: default every link with collision geometry. ``meshes`` (``convex``,
    the default, or ``raw``), ``locked_joints``, ``limits``, ``package_dirs``: as
    :func:`make_robot`. ``settings``: the frozen scheme settings (default
    :class:`SchemeSettings()`: global costate, weights chosen). ``motion_limits``: what the robot
    can run (redundancy.model.limits): None for the robot's defaults (every limit on), a
    mapping of :func:`~redundancy.model.limits.motion_limits`'s options (``speed_scale``,
    ``acceleration``, ``max_step_deg``, ``margin``, ``self_collision``), a MotionLimits, or
    ``"off"``. ``source``: the config file, when a config built it. ``starts``: a free start
    (``q0: free``): more start configurations (nq,) on path point 0, each collision-free, that the
    solve may take instead of q0, tried after it in this order (redundancy.schemes.free_start;
    ``dp`` takes any IK solution of path point 0); None: the start is q0."""
    poses = _poses(path)
    if isinstance(robot, RobotModel):
        extra = {
            k: v
            for k, v in dict(
                end_effector=end_effector,
                task=task,
                locked_joints=locked_joints or None,
                limits=limits,
                package_dirs=package_dirs or None,
                meshes=meshes,
            ).items()
            if v is not None
            and not (k == "end_effector" and v == robot.end_effector)
            and not (k == "task" and tuple(v) == robot.task)
        }
        if extra:
            raise ConfigError(f"robot is a loaded RobotModel: leave out {', '.join(extra)}", field="robot")
        model = robot
    else:
        if end_effector is None:
            raise ConfigError("give the end-effector frame", field="end_effector")
        if task is None:
            task = ("x", "y", "z", *ORIENTATION_AXES) if poses is not None and poses[1] is not None else ("x", "y", "z")
        model = make_robot(
            robot,
            end_effector=end_effector,
            task=task,
            locked_joints=locked_joints,
            meshes=meshes or "convex",
            limits=limits,
            package_dirs=package_dirs,
        )
    q = np.array(q0, dtype=float).reshape(-1)
    model.check_configuration(q, field="q0")
    items = make_obstacles(obstacles)
    task_path_ = path if isinstance(path, TaskPath) else _task_path(model, q, poses, times, dt)
    if isinstance(path, TaskPath) and (times is not None or dt is not None):
        raise ConfigError("a TaskPath carries its own dt: leave out times and dt", field="path")
    if task_path_.targets.shape[1] != len(model.task):
        raise ConfigError(
            f"the TaskPath has {task_path_.targets.shape[1]} columns, the task "
            f"[{', '.join(model.task)}] {len(model.task)}",
            field="path",
        )
    _check_start_on_path(model, q, task_path_)
    limits = _motion_limits(model, motion_limits)
    settings = SchemeSettings() if settings is None else settings
    if not isinstance(settings, SchemeSettings):
        raise ConfigError(f"expected SchemeSettings, got {type(settings).__name__}", field="settings")
    # the link-obstacle pairs within reach; a scheme that pushes self pairs too asks for them
    # (Problem.with_self_pairs)
    proximity = Proximity(
        model, items, links=collidable_links, self_pairs=(), reach_margin=reach_margin(settings, model.reach)
    )
    out = Problem(
        name=name,
        robot=model,
        obstacles=tuple(items),
        proximity=proximity,
        path=task_path_,
        q0=q,
        settings=settings,
        source=source,
        limits=limits,
    )
    out.check_start()
    out.check_path()
    if starts is not None:
        out.free_starts = (q, *(_free_start(out, start, f"starts[{i}]") for i, start in enumerate(starts)))
    return out


def _free_start(problem: Problem, start, field: str) -> np.ndarray:
    """One of ``starts`` checked like q0: a configuration inside the limits, on path point 0, clear."""
    q = np.array(start, dtype=float).reshape(-1)
    problem.robot.check_configuration(q, field=field)
    try:
        _check_start_on_path(problem.robot, q, problem.path)
        problem.with_start(q).check_start()
    except ConfigError as exc:
        raise ConfigError(exc.message, field=field) from None
    return q


def make_obstacles(obstacles: Sequence[Obstacle | Mapping]) -> list[Obstacle]:
    """Obstacles from :func:`obstacle` results or mappings of its arguments, names unique;
    a mistake is a ConfigError naming ``obstacles[i]``."""
    items: list[Obstacle] = []
    names: set[str] = set()
    for i, item in enumerate(obstacles):
        try:
            if isinstance(item, Mapping):
                args = dict(item)
                item = obstacle(args.pop("shape", None), **args)
            elif not isinstance(item, Obstacle):
                raise ConfigError(f"expected an Obstacle or a mapping, got {type(item).__name__}")
        except (TypeError, ValueError) as exc:
            raise ConfigError(str(exc), field=f"obstacles[{i}]") from None
        except ConfigError as exc:
            raise exc.located(prefix=f"obstacles[{i}]") from None
        if item.name in names:
            raise ConfigError(f"duplicate obstacle name {item.name!r}", field=f"obstacles[{i}].name")
        names.add(item.name)
        items.append(item)
    return items


# --- helpers -----------------------------------------------------------------------------------
def _motion_limits(robot: RobotModel, given) -> MotionLimits:
    if given is None:
        return motion_limits(robot)
    if isinstance(given, MotionLimits):
        if given.lower.shape != (robot.nq,):
            raise ConfigError(f"limits for {given.lower.size} joints, the robot has {robot.nq}", field="motion_limits")
        return given
    if isinstance(given, str):
        if given != "off":
            raise ConfigError(f"expected 'off', a mapping or a MotionLimits, got {given!r}", field="motion_limits")
        return MotionLimits.off(robot.nq)
    if not isinstance(given, Mapping):
        raise ConfigError(
            f"expected 'off', a mapping or a MotionLimits, got {type(given).__name__}", field="motion_limits"
        )
    try:
        return motion_limits(robot, **dict(given))
    except TypeError as exc:
        raise ConfigError(str(exc), field="motion_limits") from None


def _point(value, key: str) -> np.ndarray:
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"expected 3 finite numbers, got {value!r}", field=key) from None
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ConfigError(f"expected 3 finite numbers, got {np.asarray(value).tolist()!r}", field=key)
    return v


def _motion(spec: dict, center: np.ndarray) -> Motion:
    kind = spec.pop("type", None)
    if kind == "linear":
        velocity = _point(spec.pop("velocity", None), "motion.velocity")
        out: Motion = LinearMotion(velocity)
    elif kind == "waypoints":
        times = np.asarray(spec.pop("times", ()), dtype=float).reshape(-1)
        points = np.asarray(spec.pop("points", ()), dtype=float)
        if not times.size or points.shape != (times.size, 3) or not np.all(np.isfinite(points)):
            raise ConfigError(f"{times.size} times need as many points of 3 values", field="motion.points")
        if times[0] <= 0 or np.any(np.diff(times) <= 0):
            raise ConfigError(f"times must be > 0 and increase (got {times.tolist()})", field="motion.times")
        out = WaypointMotion(times, points - center)
    else:
        raise ConfigError(f"unknown motion type {kind!r}; use linear or waypoints", field="motion.type")
    if spec:
        raise ConfigError(f"unknown keys {', '.join(spec)} of a {kind} motion", field="motion")
    return out


def _poses(path) -> tuple[np.ndarray, np.ndarray | None] | None:
    """(points (N+1, 3), rotations (N+1, 3, 3) or None) of a path given as arrays or SE3s."""
    if isinstance(path, TaskPath):
        return None
    if isinstance(path, Sequence) and path and all(isinstance(p, pin.SE3) for p in path):
        return (np.array([p.translation for p in path]), np.array([p.rotation for p in path]))
    a = np.asarray(path, dtype=float)
    if a.ndim != 2 or a.shape[1] not in (3, 7) or len(a) < 2:
        raise ConfigError(
            f"expected (N+1, 3) positions, (N+1, 7) poses x, y, z, qw, qx, qy, qz or a list "
            f"of pin.SE3, with N >= 1; got shape {a.shape}",
            field="path",
        )
    if not np.all(np.isfinite(a)):
        raise ConfigError("path values must be finite", field="path")
    if a.shape[1] == 3:
        return a.copy(), None
    quats = a[:, 3:]
    norms = np.linalg.norm(quats, axis=1)
    if np.any(norms < 1e-9):
        raise ConfigError(f"pose {int(np.argmin(norms))} has a zero quaternion", field="path")
    rotations = np.array([pin.Quaternion(*(qt / n)).toRotationMatrix() for qt, n in zip(quats, norms)])
    return a[:, :3].copy(), rotations


def _task_path(robot: RobotModel, q0: np.ndarray, poses, times, dt) -> TaskPath:
    points, rotations = poses
    n = len(points)
    if (times is None) == (dt is None):
        raise ConfigError("give exactly one of times (s per point) and dt (s per segment)", field="times")
    if times is not None:
        t = np.asarray(times, dtype=float).reshape(-1)
        if t.size != n:
            raise ConfigError(f"{t.size} times for {n} path points", field="times")
        steps = np.diff(t)
        if t[0] != 0.0 or not np.all(steps > 0) or np.ptp(steps) > 1e-9 * max(abs(t[-1]), 1.0):
            raise ConfigError(
                "times must start at 0 and be evenly spaced (one dt per segment): resample the path", field="times"
            )
        dt = float(t[-1] / (n - 1))
    if not (np.isfinite(dt) and dt > 0):
        raise ConfigError(f"must be > 0 (got {dt!r})", field="dt")
    if rotations is not None and not robot.has_orientation:
        raise ConfigError(
            f"poses given for the position task [{', '.join(robot.task)}]: pass the "
            "positions (path[:, :3]) or a pose task",
            field="path",
        )
    start = KinematicState(robot, q0).placement()
    rows = list(robot.point_rows)
    for axis in sorted(set(range(3)) - set(rows)):
        moved = np.abs(points[:, axis] - points[0, axis])
        if moved.max() > 1e-12 * max(1.0, robot.reach):
            raise ConfigError(
                f"the path moves along {'xyz'[axis]} (by {moved.max():.4g} at point "
                f"{int(np.argmax(moved))}), not a task row of [{', '.join(robot.task)}]",
                field="path",
            )
    if rotations is None:
        return task_path(
            points, position_rows=rows, dt=dt, start_rotation=start.rotation if robot.has_orientation else None
        )
    logs = np.array([pin.log3(R) for R in rotations])
    return TaskPath(targets=np.hstack([points[:, rows], logs]), dt=float(dt), rotations=rotations)


def _check_start_on_path(robot: RobotModel, q0: np.ndarray, path: TaskPath) -> None:
    """Point 0 of the path must be where the end-effector is at q0."""
    state = KinematicState(robot, q0)
    x = state.task_position()
    cols = robot.position_columns
    off = float(np.linalg.norm(path.targets[0, cols] - x[cols]))
    tol = TOLERANCES.path_followed * robot.reach
    if off > tol:
        raise ConfigError(
            f"path point 0 is {off:.3g} from the end-effector at q0 {x[cols].tolist()} "
            f"(tolerance {tol:.2g}): start the path there, or solve q0 by IK first",
            field="path",
        )
    if path.rotations is not None:
        angle = float(np.linalg.norm(pin.log3(path.rotations[0] @ state.placement().rotation.T)))
        if angle > 1e-9:
            raise ConfigError(f"pose 0 is turned {angle:.3g} rad from the end-effector at q0", field="path")
