"""Configs into problems: read a YAML scene, validate it (:mod:`redundancy.io.schema`), and
build the :class:`~redundancy.model.problem.Problem` it describes through the one builder a
planner calls too (:func:`redundancy.model.build.problem`): this module only translates the
config's keys (relative paths, degrees, path shapes from the end-effector's start) into its
arguments.

Every user mistake becomes a :class:`~redundancy.errors.ConfigError` whose one-line message
names the file and the field (``scheme.Q``, ``obstacles[0].radius``). Paths in a config are
relative to the config file. A config argument that is not a file may name a built-in scene
(``thesis_horizontal``): the configs shipped in ``configs/``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pinocchio as pin
import yaml
from pydantic import ValidationError

from ..errors import ConfigError
from ..kinematics.state import KinematicState
from ..model import build, paths as paths_module
from ..model.ik import start_by_ik, starts_by_ik
from ..model.problem import Problem
from ..model.proximity import Proximity
from ..model.urdf import load_robot
from ..schemes import make_scheme
from .messages import one_line
from .schema import IKConfig, LinePathConfig, PolylinePathConfig, SceneConfig, SchemeConfig

__all__ = ["load", "load_config", "build_problem", "resolve_config", "builtin_configs"]


_PACKAGE = Path(__file__).resolve().parent.parent


def _builtin_root() -> Path:
    """Where the shipped configs/ and urdf/ are: inside the wheel, or the source checkout."""
    packaged = _PACKAGE / "_builtin"
    return packaged if (packaged / "configs").is_dir() else _PACKAGE.parent


def builtin_configs() -> dict[str, Path]:
    """The built-in scenes by name."""
    folder = _builtin_root() / "configs"
    return {p.stem: p for p in sorted(folder.glob("*.yaml"))} if folder.is_dir() else {}


def resolve_config(config: str | Path) -> Path:
    """A config file path, or the file of a built-in scene of that name."""
    path = Path(config)
    if path.is_file():
        return path
    builtins = builtin_configs()
    if str(config) in builtins:
        return builtins[str(config)]
    raise ConfigError(f"config file not found: {config} (built-in scenes: {', '.join(builtins)})")


def load_config(config: str | Path) -> tuple[SceneConfig, Path]:
    """Read and validate a YAML config; returns it with the file it came from."""
    path = resolve_config(config)
    try:
        raw = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise ConfigError(f"invalid YAML{where}: {problem}", source=str(path)) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"cannot read config: {exc}", source=str(path)) from None
    if not isinstance(raw, dict):
        raise ConfigError("a config must be a mapping with keys robot, obstacles, path, scheme", source=str(path))
    try:
        return SceneConfig.model_validate(raw), path
    except ValidationError as exc:
        raise one_line(exc, source=str(path)) from None


def load(config: str | Path, *, scheme: str | None = None) -> Problem:
    """Load a YAML config (a file, or a built-in scene name such as ``"panda_line_sphere"``) into
    a Problem, through :func:`redundancy.model.build.problem`; ``scheme`` overrides its scheme's
    name. The config's units are the model's (m for the Panda), rad (or degrees in ``*_deg``
    keys) and s."""
    scene, path = load_config(config)
    return build_problem(scene, base_dir=path.parent, source=path, scheme=scheme)


def build_problem(
    scene: SceneConfig, *, base_dir: Path, source: Path | None = None, scheme: str | None = None
) -> Problem:
    """Turn a validated config into a Problem: load the robot, place obstacles, make the path."""
    src = str(source) if source else None
    try:
        scheme_config = scene.scheme
        if scheme is not None:
            try:
                given = scene.scheme.model_dump(exclude_unset=True)
                scheme_config = SchemeConfig.model_validate({**given, "name": scheme})
            except ValidationError as exc:
                raise one_line(exc, prefix="--scheme") from None
        rc = scene.robot
        urdf = _relative(rc.urdf, base_dir) if rc.urdf else None
        robot = load_robot(
            urdf=urdf,
            example_robot_data=rc.example_robot_data,
            package_dirs=[_relative(p, base_dir) for p in rc.package_dirs],
            end_effector=rc.end_effector,
            task=rc.task,
            locked_joints=rc.locked_joints,
            meshes=rc.meshes,
            limits=rc.limits,
            srdf=_relative(rc.srdf, base_dir) if rc.srdf else "auto",
        )
        obstacles = build.make_obstacles([_obstacle(oc, base_dir) for oc in scene.obstacles])
        if scene.world is not None:
            obstacles += _world(scene.world, base_dir, taken={ob.name for ob in obstacles})
        starts = None
        if rc.q0 in ("ik", "free"):
            proximity = Proximity(robot, obstacles, links=rc.collidable_links, self_pairs=())
            q0, *rest = _starts_by_ik(
                rc,
                scene.path,
                robot,
                proximity,
                self_collision=scene.limits is not False and scene.limits.self_collision,
            )
            starts = rest if rc.q0 == "free" else None
        else:
            q0 = np.radians(rc.q0_deg) if rc.q0_deg is not None else np.asarray(rc.q0, dtype=float)
            robot.check_configuration(q0, field="robot.q0_deg" if rc.q0_deg is not None else "robot.q0")
            if scene.path.start is not None or scene.path.start_orientation is not None:
                raise ConfigError(
                    "path.start and path.start_orientation go with q0: ik or free (else the path "
                    "starts at the hand's placement at q0)",
                    field="path.start",
                )
        problem = build.problem(
            robot=robot,
            q0=q0,
            path=_path(scene.path, robot, q0),
            obstacles=obstacles,
            collidable_links=rc.collidable_links,
            settings=scheme_config.to_settings(),
            name=scene.name or (source.stem if source else "scene"),
            source=source,
            motion_limits="off" if scene.limits is False else scene.limits.arguments(),
            starts=starts,
        )
        make_scheme(problem)  # validates the scheme's sizes against the robot now
        return problem
    except ConfigError as exc:
        raise exc.located(source=src) from None


def _starts_by_ik(rc, pc, robot, proximity, *, self_collision: bool) -> list[np.ndarray]:
    """The starts from the path's first pose, by the rule of redundancy.model.ik: ``q0: ik``'s
    one, or ``q0: free``'s (the first is ``q0: ik``'s)."""
    if pc.start is None:
        raise ConfigError(f"q0: {rc.q0} needs the path's first position", field="path.start")
    rotation = None
    if robot.has_orientation:
        if pc.start_orientation is None:
            raise ConfigError(
                f"q0: {rc.q0} on a pose task needs the first orientation (w, x, y, z)", field="path.start_orientation"
            )
        w, x, y, z = pc.start_orientation
        if abs(np.linalg.norm(pc.start_orientation) - 1.0) > 1e-6:
            raise ConfigError("must be a unit quaternion (w, x, y, z)", field="path.start_orientation")
        rotation = pin.Quaternion(w, x, y, z).toRotationMatrix()
    elif pc.start_orientation is not None:
        raise ConfigError(f"the task [{', '.join(robot.task)}] has no orientation rows", field="path.start_orientation")
    ik = rc.ik or IKConfig()
    start = np.asarray(pc.start, dtype=float)[robot.point_rows]
    options = dict(seeds=ik.seeds, seed=ik.seed, margin=ik.margin, self_collision=self_collision)
    if rc.q0 == "ik":
        return [start_by_ik(robot, proximity, start, rotation, **options).q0]
    return list(starts_by_ik(robot, proximity, start, rotation, count=ik.starts, **options).q0s)


def _relative(path: str, base_dir: Path) -> Path:
    p = Path(path).expanduser()
    return p if p.is_absolute() else base_dir / p


def _obstacle(oc, base_dir: Path) -> dict:
    """The arguments of :func:`redundancy.model.build.obstacle` for one obstacle of a config
    (a file relative to the config's folder)."""
    keys = ("radius", "size", "length", "file", "scale", "mode", "decompose", "concavity", "resolution")
    sizes = {k: getattr(oc, k) for k in keys if getattr(oc, k, None) is not None}
    if "file" in sizes:
        sizes["file"] = _relative(sizes["file"], base_dir)
    return {
        "shape": oc.shape,
        "name": oc.name,
        "center": np.array(oc.center, dtype=float),
        "rotation": oc.rotation(),
        "motion": oc.motion.model_dump() if oc.motion else None,
        **sizes,
    }


def _world(wc, base_dir: Path, *, taken: set[str]) -> list:
    """The obstacles of ``world:`` (a cell's URDF), their names checked against ``taken``."""
    obstacles = build.world_obstacles(
        _relative(wc.urdf, base_dir), meshes=wc.meshes, package_dirs=[_relative(p, base_dir) for p in wc.package_dirs]
    )
    twice = sorted(taken & {ob.name for ob in obstacles})
    if twice:
        raise ConfigError(
            f"the world's links {', '.join(twice)} are named like obstacles of the config", field="world.urdf"
        )
    return obstacles


def _path(pc, robot, q0: np.ndarray) -> paths_module.TaskPath:
    """The task path from the end-effector's start placement at q0."""
    start = KinematicState(robot, q0).placement()
    p0 = start.translation.copy()
    if isinstance(pc, LinePathConfig):
        key = "path.step" if pc.step is not None else "path.end"
        points = paths_module.line_points(p0, segments=pc.segments, step=pc.step, end=pc.end)
    elif isinstance(pc, PolylinePathConfig):
        key = "path.waypoints"
        if pc.segments < len(pc.waypoints):
            raise ConfigError(
                f"{pc.segments} segments for {len(pc.waypoints)} legs: need at least one per leg", field="path.segments"
            )
        points = paths_module.polyline_points(p0, np.array(pc.waypoints), segments=pc.segments)
    else:
        key = "path.axis"
        angle = np.radians(pc.angle_deg) if pc.angle_deg is not None else float(pc.angle)
        points = paths_module.arc_points(
            p0, center=np.array(pc.center), axis=np.array(pc.axis), angle=angle, segments=pc.segments
        )
    position_rows = list(robot.point_rows)
    for axis in range(3):
        if axis in position_rows:
            continue
        moved = points[:, axis] - p0[axis]
        worst = int(np.argmax(np.abs(moved)))
        if abs(moved[worst]) > 1e-12 * max(1.0, robot.reach):
            name = "xyz"[axis]
            if key == "path.step":
                detail = f"the {name} component ({pc.step[axis]:g})"
            else:
                detail = f"the path moves along {name} (by {moved[worst]:.4g} at point {worst})"
            raise ConfigError(f"{detail} is not a task row of [{', '.join(robot.task)}]", field=key)
    rotation = pc.rotation_vector()
    if rotation is not None and not robot.has_orientation:
        raise ConfigError(
            f"the task [{', '.join(robot.task)}] has no orientation rows (rx, ry, rz)",
            field="path.rotation" if pc.rotation is not None else "path.rotation_deg",
        )
    path = paths_module.task_path(
        points,
        position_rows=position_rows,
        dt=pc.step_time,
        start_rotation=start.rotation if robot.has_orientation else None,
        rotation=rotation,
    )
    return dataclasses.replace(path, timing=pc.timing) if pc.timing != "fixed" else path
