"""YAML scene configs: their schema (pydantic) and their translation into a :class:`Problem`.

Every user mistake becomes a :class:`~redundancy.errors.ConfigError` whose one-line message
names the file and the field (``scheme.Q``, ``obstacles[0].radius``). Paths in a config are
relative to the config file. A config argument that is not a file may name a built-in scene
(``thesis_horizontal``): the configs shipped in ``configs/``.
"""

from __future__ import annotations

import typing
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import numpy as np
import yaml
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationError, model_validator

from . import paths as paths_module
from .errors import ConfigError
from .obstacles import LinearMotion, Obstacle, WaypointMotion, make_obstacle
from .problem import Problem
from .proximity import Proximity
from .robot import load_robot

__all__ = [
    "SceneConfig", "RobotConfig", "SphereConfig", "BoxConfig", "CapsuleConfig", "CylinderConfig",
    "LinearMotionConfig", "WaypointMotionConfig", "LinePathConfig", "PolylinePathConfig",
    "ArcPathConfig", "SchemeConfig", "ShootingConfig", "load", "load_config", "build_problem",
    "resolve_config", "builtin_configs",
]


# --- field types ------------------------------------------------------------------------------
def _no_bool(value: Any) -> Any:
    if isinstance(value, bool):
        raise ValueError(f"expected a number, got {value!r}")
    return value


Number = Annotated[float, BeforeValidator(_no_bool), Field(allow_inf_nan=False)]
Positive = Annotated[float, BeforeValidator(_no_bool), Field(gt=0, allow_inf_nan=False)]
PositiveInt = Annotated[int, BeforeValidator(_no_bool), Field(gt=0)]
Vector3 = Annotated[list[Number], Field(min_length=3, max_length=3)]
Name = Annotated[str, Field(min_length=1, pattern=r"^[A-Za-z0-9_.\-]+$")]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


# --- the schema -------------------------------------------------------------------------------
class RobotConfig(_Strict):
    """``robot:`` the model, its end-effector and task rows, the start configuration."""

    urdf: str | None = None  #: path to a URDF, relative to the config file
    example_robot_data: str | None = None  #: or a robot name from example-robot-data
    package_dirs: list[str] = []  #: where ``package://`` mesh paths are found
    end_effector: Annotated[str, Field(min_length=1)]  #: frame name
    task: Annotated[list[str], Field(min_length=1)]  #: rows among x, y, z (then rx, ry, rz)
    q0: list[Number] | None = None  #: rad
    q0_deg: list[Number] | None = None  #: degrees
    collidable_links: Annotated[list[str], Field(min_length=1)] | None = None  #: default: all
    #: replace joint position limits: {joint name: [lower, upper]} in rad
    limits: dict[str, Annotated[list[Number], Field(min_length=2, max_length=2)]] | None = None
    #: joints removed from the model: names (fixed at 0, clamped into their limits) or name: value
    locked_joints: list[str] | dict[str, Number] = []
    meshes: Literal["convex", "raw"] = "convex"  #: mesh collision geometry: convex hulls or raw
    #: pairs with a clearance below this are marked active (model units); default: all active
    activation_distance: Positive | None = None

    @model_validator(mode="after")
    def _one_of(self) -> "RobotConfig":
        if (self.urdf is None) == (self.example_robot_data is None):
            raise ValueError("give exactly one of urdf and example_robot_data")
        if (self.q0 is None) == (self.q0_deg is None):
            raise ValueError("give exactly one of q0 (radians) and q0_deg (degrees)")
        return self


class LinearMotionConfig(_Strict):
    """c(t) = center + velocity t."""

    type: Literal["linear"]
    velocity: Vector3  #: model units per second


class WaypointMotionConfig(_Strict):
    """c(t) piecewise linear from ``center`` at t = 0 through ``points`` at ``times``."""

    type: Literal["waypoints"]
    times: Annotated[list[Positive], Field(min_length=1)]  #: s, increasing
    points: Annotated[list[Vector3], Field(min_length=1)]  #: world, one per time

    @model_validator(mode="after")
    def _consistent(self) -> "WaypointMotionConfig":
        if len(self.times) != len(self.points):
            raise ValueError(f"{len(self.times)} times but {len(self.points)} points")
        if any(b <= a for a, b in zip(self.times, self.times[1:])):
            raise ValueError(f"times must increase (got {self.times})")
        return self


MotionConfig = Annotated[Union[LinearMotionConfig, WaypointMotionConfig], Field(discriminator="type")]


class _ObstacleBase(_Strict):
    name: Name
    center: Vector3  #: world, at t = 0
    rpy: Vector3 | None = None  #: orientation, roll-pitch-yaw (rad), default none
    rpy_deg: Vector3 | None = None  #: or in degrees
    motion: MotionConfig | None = None  #: default: static

    @model_validator(mode="after")
    def _one_of(self):
        if self.rpy is not None and self.rpy_deg is not None:
            raise ValueError("give at most one of rpy (radians) and rpy_deg (degrees)")
        return self

    def rotation(self) -> np.ndarray:
        rpy = np.radians(self.rpy_deg) if self.rpy_deg is not None else np.asarray(self.rpy or [0, 0, 0], float)
        import pinocchio as pin

        return pin.rpy.rpyToMatrix(*rpy)


class SphereConfig(_ObstacleBase):
    """A sphere obstacle (the thesis' obstacle with its safety zone)."""

    shape: Literal["sphere"]
    radius: Positive


class BoxConfig(_ObstacleBase):
    """A box: full edge lengths along its own x, y, z."""

    shape: Literal["box"]
    size: Annotated[list[Positive], Field(min_length=3, max_length=3)]


class CapsuleConfig(_ObstacleBase):
    """A capsule along its z axis: ``length`` between the centres of its end caps."""

    shape: Literal["capsule"]
    radius: Positive
    length: Positive


class CylinderConfig(_ObstacleBase):
    """A cylinder along its z axis."""

    shape: Literal["cylinder"]
    radius: Positive
    length: Positive


ObstacleConfig = Annotated[Union[SphereConfig, BoxConfig, CapsuleConfig, CylinderConfig],
                           Field(discriminator="shape")]


class _PathBase(_Strict):
    segments: PositiveInt
    dt: Positive | None = None  #: s per segment
    duration: Positive | None = None  #: or s for the whole path
    #: pose tasks: world rotation vector turned over the path (rad); default: orientation held
    rotation: Vector3 | None = None
    rotation_deg: Vector3 | None = None  #: or in degrees

    @model_validator(mode="after")
    def _one_of(self):
        if (self.dt is None) == (self.duration is None):
            raise ValueError("give exactly one of dt (s per segment) and duration (s)")
        if self.rotation is not None and self.rotation_deg is not None:
            raise ValueError("give at most one of rotation (radians) and rotation_deg (degrees)")
        return self

    @property
    def step_time(self) -> float:
        return float(self.dt) if self.dt is not None else float(self.duration) / self.segments

    def rotation_vector(self) -> np.ndarray | None:
        if self.rotation_deg is not None:
            return np.radians(self.rotation_deg)
        return None if self.rotation is None else np.asarray(self.rotation, dtype=float)


class LinePathConfig(_PathBase):
    """A straight line: ``step`` per segment, or to ``end``."""

    type: Literal["line"]
    step: Vector3 | None = None  #: displacement per segment, world coordinates
    end: Vector3 | None = None  #: or the end point, world coordinates

    @model_validator(mode="after")
    def _step_or_end(self):
        if (self.step is None) == (self.end is None):
            raise ValueError("give exactly one of step (per segment) and end (point)")
        return self


class PolylinePathConfig(_PathBase):
    """Straight legs from the start through ``waypoints`` (world coordinates)."""

    type: Literal["polyline"]
    waypoints: Annotated[list[Vector3], Field(min_length=1)]


class ArcPathConfig(_PathBase):
    """A rotation of the start point by ``angle`` about ``axis`` through ``center``."""

    type: Literal["arc"]
    center: Vector3
    axis: Vector3
    angle: Number | None = None  #: rad, right hand rule about axis
    angle_deg: Number | None = None  #: or degrees

    @model_validator(mode="after")
    def _angle(self):
        if (self.angle is None) == (self.angle_deg is None):
            raise ValueError("give exactly one of angle (radians) and angle_deg (degrees)")
        if not np.any(self.axis):
            raise ValueError("axis must not be zero")
        return self


PathConfig = Annotated[Union[LinePathConfig, PolylinePathConfig, ArcPathConfig],
                       Field(discriminator="type")]


class ShootingConfig(_Strict):
    """How lambda(t0) is found (see :mod:`redundancy.shooting`)."""

    method: Literal["thesis", "newton"] = "newton"
    sensitivities: Literal["exact", "finite-difference"] = "exact"  #: newton's Jacobian
    tol: Positive = 1e-10  #: on |lambda(t1) - lambda_f|
    max_iterations: PositiveInt = 50
    fd_step: Positive = 1e-6  #: relative finite-difference step
    line_search: bool = True  #: backtracking on |residual| (newton)
    lambda0: list[Number] | None = None  #: first guess; default zeros


class JointLimitsConfig(_Strict):
    """Keep joints inside their limits by a null-space correction (:mod:`redundancy.limits`)."""

    margin: Annotated[float, BeforeValidator(_no_bool), Field(ge=0, allow_inf_nan=False)] = 0.01  #: rad


class SchemeConfig(_Strict):
    """``scheme:`` which redundancy resolution, its weights, integrator and options."""

    name: str
    Q: Annotated[list[Positive], Field(min_length=1)] | None = None  #: diag of Q1, per row of x_k
    R: Annotated[list[Positive], Field(min_length=1)] | None = None  #: diag of R1, per joint
    cost: Literal["thesis", "bounded"] = "thesis"  #: see redundancy.costs
    influence_distance: Positive | None = None  #: d_i of the bounded cost, model units
    integrator: Literal["thesis", "exact"] = "exact"  #: see redundancy.rollout
    substeps: PositiveInt = 4  #: steps per path segment with the exact integrator
    terminal_weight: Annotated[float, BeforeValidator(_no_bool), Field(ge=0, allow_inf_nan=False)] = 0.0
    clearance_target: Number | None = None  #: raise the weights until min clearance >= this
    growth: Annotated[float, BeforeValidator(_no_bool), Field(gt=1, allow_inf_nan=False)] = 1.5
    max_weight_scale: Annotated[float, BeforeValidator(_no_bool), Field(ge=1, allow_inf_nan=False)] = 1e3
    joint_limits: JointLimitsConfig | None = None
    shooting: ShootingConfig = ShootingConfig()

    @model_validator(mode="after")
    def _known(self) -> "SchemeConfig":
        from .schemes import SCHEMES

        if self.name not in SCHEMES:
            raise ValueError(f"unknown scheme {self.name!r}; use one of {', '.join(SCHEMES)}")
        if self.cost == "bounded" and self.influence_distance is None:
            raise ValueError("cost: bounded needs influence_distance (model units)")
        return self


class SceneConfig(_Strict):
    """A whole scene: robot, obstacles, path and scheme."""

    name: str | None = None
    description: str | None = None
    robot: RobotConfig
    obstacles: list[ObstacleConfig] = []
    path: PathConfig
    scheme: SchemeConfig
    meta: dict[str, Any] | None = None  #: free-form metadata, e.g. of a generated problem


# --- loading ----------------------------------------------------------------------------------
def _builtin_root() -> Path:
    """Where the shipped configs/ and urdf/ are: inside the wheel, or the source checkout."""
    packaged = Path(__file__).parent / "_builtin"
    return packaged if (packaged / "configs").is_dir() else Path(__file__).parent.parent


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
        raise ConfigError("a config must be a mapping with keys robot, obstacles, path, scheme",
                          source=str(path))
    try:
        return SceneConfig.model_validate(raw), path
    except ValidationError as exc:
        raise _one_line(exc, source=str(path)) from None


def load(config: str | Path, *, scheme: str | None = None) -> Problem:
    """Load a YAML config (or built-in scene name) into a Problem; ``scheme`` overrides its name."""
    scene, path = load_config(config)
    return build_problem(scene, base_dir=path.parent, source=path, scheme=scheme)


def build_problem(scene: SceneConfig, *, base_dir: Path, source: Path | None = None,
                  scheme: str | None = None) -> Problem:
    """Turn a validated config into a Problem: load the robot, place obstacles, make the path."""
    src = str(source) if source else None
    try:
        scheme_config = scene.scheme
        if scheme is not None:
            try:
                scheme_config = SchemeConfig.model_validate({**scene.scheme.model_dump(), "name": scheme})
            except ValidationError as exc:
                raise _one_line(exc, prefix="--scheme") from None
        rc = scene.robot
        urdf = _relative(rc.urdf, base_dir) if rc.urdf else None
        robot = load_robot(urdf=urdf, example_robot_data=rc.example_robot_data,
                           package_dirs=[_relative(p, base_dir) for p in rc.package_dirs],
                           end_effector=rc.end_effector, task=rc.task,
                           locked_joints=rc.locked_joints, meshes=rc.meshes)
        if rc.limits:
            robot.set_limits(rc.limits)
        q0 = np.radians(rc.q0_deg) if rc.q0_deg is not None else np.asarray(rc.q0, dtype=float)
        robot.check_configuration(q0, field="robot.q0_deg" if rc.q0_deg is not None else "robot.q0")
        obstacles = _obstacles(scene.obstacles)
        proximity = Proximity(robot, obstacles, links=rc.collidable_links,
                              activation_distance=rc.activation_distance)
        path = _path(scene.path, robot, q0)
        problem = Problem(name=scene.name or (source.stem if source else "scene"), robot=robot,
                          obstacles=tuple(obstacles), proximity=proximity, path=path, q0=q0,
                          scheme=scheme_config, source=source)
        problem.check_start()
        problem.check_path()
        from .schemes import make_scheme

        make_scheme(problem)  # validates the scheme's sizes against the robot now
        return problem
    except ConfigError as exc:
        raise exc.located(source=src) from None


def _relative(path: str, base_dir: Path) -> Path:
    p = Path(path).expanduser()
    return p if p.is_absolute() else base_dir / p


def _obstacles(configs: list) -> list[Obstacle]:
    seen: set[str] = set()
    obstacles = []
    for i, oc in enumerate(configs):
        if oc.name in seen:
            raise ConfigError(f"duplicate obstacle name {oc.name!r}", field=f"obstacles[{i}].name")
        seen.add(oc.name)
        center = np.array(oc.center, dtype=float)
        motion = None
        if isinstance(oc.motion, LinearMotionConfig):
            motion = LinearMotion(np.array(oc.motion.velocity, dtype=float))
        elif isinstance(oc.motion, WaypointMotionConfig):
            motion = WaypointMotion(np.array(oc.motion.times, dtype=float),
                                    np.array(oc.motion.points, dtype=float) - center)
        obstacles.append(make_obstacle(oc.shape, oc.name, center, rotation=oc.rotation(), motion=motion,
                                       radius=getattr(oc, "radius", None), size=getattr(oc, "size", None),
                                       length=getattr(oc, "length", None)))
    return obstacles


def _path(pc, robot, q0: np.ndarray) -> paths_module.Path:
    """The task path from the end-effector's start placement at q0."""
    start = robot.placement(q0)
    p0 = start.translation.copy()
    if isinstance(pc, LinePathConfig):
        key = "path.step" if pc.step is not None else "path.end"
        points = paths_module.line_points(p0, segments=pc.segments, step=pc.step, end=pc.end)
    elif isinstance(pc, PolylinePathConfig):
        key = "path.waypoints"
        if pc.segments < len(pc.waypoints):
            raise ConfigError(f"{pc.segments} segments for {len(pc.waypoints)} legs: need at least "
                              "one per leg", field="path.segments")
        points = paths_module.polyline_points(p0, np.array(pc.waypoints), segments=pc.segments)
    else:
        key = "path.axis"
        angle = np.radians(pc.angle_deg) if pc.angle_deg is not None else float(pc.angle)
        points = paths_module.arc_points(p0, center=np.array(pc.center), axis=np.array(pc.axis),
                                         angle=angle, segments=pc.segments)
    position_rows = list(robot.point_rows)
    for axis in range(3):
        if axis in position_rows:
            continue
        moved = points[:, axis] - p0[axis]
        worst = int(np.argmax(np.abs(moved)))
        if abs(moved[worst]) > 1e-12 * max(1.0, robot.reach()):
            name = "xyz"[axis]
            if key == "path.step":
                detail = f"the {name} component ({pc.step[axis]:g})"
            else:
                detail = f"the path moves along {name} (by {moved[worst]:.4g} at point {worst})"
            raise ConfigError(f"{detail} is not a task row of [{', '.join(robot.task)}]", field=key)
    rotation = pc.rotation_vector()
    if rotation is not None and not robot.has_orientation:
        raise ConfigError(f"the task [{', '.join(robot.task)}] has no orientation rows (rx, ry, rz)",
                          field="path.rotation" if pc.rotation is not None else "path.rotation_deg")
    return paths_module.task_path(points, position_rows=position_rows, dt=pc.step_time,
                                  start_rotation=start.rotation if robot.has_orientation else None,
                                  rotation=rotation)


# --- one-line messages from pydantic errors ----------------------------------------------------
# discriminator values pydantic inserts into error locations
_TAGS = {"sphere", "box", "capsule", "cylinder", "line", "polyline", "arc", "linear", "waypoints"}


def _one_line(exc: ValidationError, *, source: str | None = None, prefix: str | None = None) -> ConfigError:
    err = exc.errors(include_url=False)[0]
    raw = err["loc"]
    loc = [p for i, p in enumerate(raw) if not (p in _TAGS and i < len(raw) - 1)]
    loc = [p for p in loc if not (isinstance(p, str) and p.startswith("function-"))]
    field = ""
    for p in loc:
        field += f"[{p}]" if isinstance(p, int) else (f".{p}" if field else str(p))
    kind, ctx, value = err["type"], err.get("ctx", {}), err.get("input")
    if kind == "extra_forbidden":
        allowed = _allowed_keys(loc[:-1])
        message = f"unknown key {loc[-1]!r}" + (f"; allowed: {', '.join(allowed)}" if allowed else "")
    elif kind == "missing":
        message = "required key is missing"
    elif kind in ("too_short", "too_long"):
        expected = ctx.get("min_length") if kind == "too_short" else ctx.get("max_length")
        exact = _fixed_length(loc)
        got = ctx.get("actual_length", len(value) if hasattr(value, "__len__") else "?")
        message = f"expected {exact or ('at least ' if kind == 'too_short' else 'at most ') + str(expected)} values, got {got}"
    elif kind == "greater_than":
        message = f"must be > {ctx.get('gt')} (got {value!r})"
    elif kind == "literal_error":
        message = f"must be one of {ctx.get('expected')} (got {value!r})"
    elif kind == "union_tag_invalid":
        tag_key = str(ctx.get("discriminator", "type")).strip("'")
        message = f"unknown {tag_key} {ctx.get('tag')!r}; use one of {ctx.get('expected_tags')}"
    elif kind == "union_tag_not_found":
        tag_key = str(ctx.get("discriminator", "")).strip("'")
        message = f"missing key {tag_key}"
    elif kind == "finite_number":
        message = f"must be a finite number (got {value!r})"
    elif kind == "string_pattern_mismatch":
        message = f"must be letters, digits, '_', '-' or '.' (got {value!r})"
    elif kind in ("value_error", "assertion_error"):
        message = str(ctx.get("error", err["msg"]))
    else:
        shown = repr(value)
        message = f"{err['msg'].rstrip('.')} (got {shown[:60] + '...' if len(shown) > 60 else shown})"
    error = ConfigError(message, field=field or None, source=source)
    return error.located(prefix=prefix) if prefix else error


def _model_at(loc: list) -> type[BaseModel] | None:
    """The config model class at an error location, to list its allowed keys."""
    model: Any = SceneConfig
    for part in loc:
        if isinstance(part, int):
            continue
        if not (isinstance(model, type) and issubclass(model, BaseModel)) or part not in model.model_fields:
            return None
        model = _unwrap(model.model_fields[part].annotation)
    return model if isinstance(model, type) and issubclass(model, BaseModel) else None


def _unwrap(annotation: Any) -> Any:
    """Strip Optional, list and Annotated; pick the first BaseModel of a union."""
    for _ in range(6):
        origin = typing.get_origin(annotation)
        if origin is Annotated:
            annotation = typing.get_args(annotation)[0]
        elif origin in (list, Union) or str(origin) == "<class 'types.UnionType'>":
            args = [a for a in typing.get_args(annotation) if a is not type(None)]
            models = [a for a in args if isinstance(a, type) and issubclass(a, BaseModel)]
            annotation = models[0] if models else (args[0] if args else None)
        else:
            break
    return annotation


def _allowed_keys(loc: list) -> list[str]:
    model = _model_at(loc)
    return list(model.model_fields) if model else []


def _fixed_length(loc: list) -> str | None:
    model = _model_at(loc[:-1])
    if model is None or not isinstance(loc[-1], str):
        return None
    if loc[-1] not in model.model_fields:  # another member of a tagged union holds the field
        members = (BoxConfig, CapsuleConfig, CylinderConfig, LinePathConfig, PolylinePathConfig,
                   ArcPathConfig, LinearMotionConfig, WaypointMotionConfig)
        model = next((m for m in members if loc[-1] in m.model_fields), None)
        if model is None:
            return None
    metadata = model.model_fields[loc[-1]].metadata
    lo = next((m.min_length for m in metadata if hasattr(m, "min_length")), None)
    hi = next((m.max_length for m in metadata if hasattr(m, "max_length")), None)
    return str(lo) if lo is not None and lo == hi else None
