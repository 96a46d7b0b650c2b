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
from .obstacles import Obstacle, sphere
from .problem import Problem
from .proximity import Proximity
from .robot import load_robot

__all__ = [
    "SceneConfig", "RobotConfig", "SphereConfig", "LinePathConfig", "SchemeConfig",
    "ShootingConfig", "load", "load_config", "build_problem", "resolve_config", "builtin_configs",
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
    task: Annotated[list[str], Field(min_length=1)]  #: rows among x, y, z
    q0: list[Number] | None = None  #: rad
    q0_deg: list[Number] | None = None  #: degrees
    collidable_links: Annotated[list[str], Field(min_length=1)] | None = None  #: default: all
    #: replace joint position limits: {joint name: [lower, upper]} in rad
    limits: dict[str, Annotated[list[Number], Field(min_length=2, max_length=2)]] | None = None

    @model_validator(mode="after")
    def _one_of(self) -> "RobotConfig":
        if (self.urdf is None) == (self.example_robot_data is None):
            raise ValueError("give exactly one of urdf and example_robot_data")
        if (self.q0 is None) == (self.q0_deg is None):
            raise ValueError("give exactly one of q0 (radians) and q0_deg (degrees)")
        return self


class SphereConfig(_Strict):
    """A sphere obstacle (the thesis' obstacle with its safety zone)."""

    name: Name
    shape: Literal["sphere"]
    center: Vector3
    radius: Positive


ObstacleConfig = Annotated[Union[SphereConfig], Field(discriminator="shape")]


class LinePathConfig(_Strict):
    """A straight line: the end-effector moves ``step`` per segment, one segment per ``dt``."""

    type: Literal["line"]
    step: Vector3  #: displacement per segment, world coordinates
    segments: PositiveInt
    dt: Positive  #: s per segment


PathConfig = Annotated[Union[LinePathConfig], Field(discriminator="type")]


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
                           end_effector=rc.end_effector, task=rc.task)
        if rc.limits:
            robot.set_limits(rc.limits)
        q0 = np.radians(rc.q0_deg) if rc.q0_deg is not None else np.asarray(rc.q0, dtype=float)
        robot.check_configuration(q0, field="robot.q0_deg" if rc.q0_deg is not None else "robot.q0")
        obstacles = _obstacles(scene.obstacles)
        proximity = Proximity(robot, obstacles, links=rc.collidable_links)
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


def _obstacles(configs: list[SphereConfig]) -> list[Obstacle]:
    seen: set[str] = set()
    obstacles = []
    for i, oc in enumerate(configs):
        if oc.name in seen:
            raise ConfigError(f"duplicate obstacle name {oc.name!r}", field=f"obstacles[{i}].name")
        seen.add(oc.name)
        obstacles.append(sphere(oc.name, np.array(oc.center), oc.radius))
    return obstacles


def _path(pc: LinePathConfig, robot, q0: np.ndarray) -> paths_module.Path:
    step = np.asarray(pc.step, dtype=float)
    off_task = [(a, v) for i, (a, v) in enumerate(zip("xyz", step)) if i not in robot.task_rows and v != 0]
    if off_task:
        axis, value = off_task[0]
        raise ConfigError(f"the {axis} component ({value:g}) is not a task row of "
                          f"[{', '.join(robot.task)}]", field="path.step")
    start = robot.forward(q0)
    return paths_module.line(start, step[robot.task_rows], segments=pc.segments, dt=pc.dt)


# --- one-line messages from pydantic errors ----------------------------------------------------
_TAGS = {"sphere", "line"}  # discriminator values pydantic inserts into error locations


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
        message = f"unknown {ctx.get('discriminator', 'type').strip(chr(39))} {ctx.get('tag')!r}; use one of {ctx.get('expected_tags')}"
    elif kind == "union_tag_not_found":
        message = f"missing key {ctx.get('discriminator', '').strip(chr(39))}"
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
    metadata = model.model_fields[loc[-1]].metadata
    lo = next((m.min_length for m in metadata if hasattr(m, "min_length")), None)
    hi = next((m.max_length for m in metadata if hasattr(m, "max_length")), None)
    return str(lo) if lo is not None and lo == hi else None
