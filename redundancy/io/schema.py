"""The YAML scene schema (pydantic): what a config may say, validated field by field.

Frozen models with unknown keys forbidden; :mod:`redundancy.io.messages` turns a validation
error into one line naming the field. ``SchemeConfig.to_settings()`` gives the frozen
:class:`~redundancy.settings.SchemeSettings`, where the defaults live.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal, Union

import numpy as np
from pydantic import BeforeValidator, Field, model_validator

from ..settings import DirectSettings, DPSettings, LocalSettings, SchemeSettings, ShootingSettings
from .fields import Name, NonNegative, Number, Positive, PositiveInt, Vector3  # noqa: F401 (re-exported)
from .fields import Strict as _Strict
from .fields import no_bool as _no_bool
from .obstacle_schema import (OBSTACLE_MEMBERS, BoxConfig, CapsuleConfig, CylinderConfig, LinearMotionConfig,
                              MeshConfig, ObstacleConfig, PointsConfig, SphereConfig, WaypointMotionConfig,
                              WorldConfig)

__all__ = [
    "SceneConfig", "RobotConfig", "IKConfig", "SphereConfig", "BoxConfig", "CapsuleConfig", "CylinderConfig",
    "MeshConfig", "PointsConfig", "WorldConfig", "LinearMotionConfig", "WaypointMotionConfig", "LinePathConfig",
    "PolylinePathConfig", "ArcPathConfig", "SchemeConfig", "ShootingConfig", "LimitsConfig", "LocalConfig", "DirectConfig",
    "TAGGED_MEMBERS",
]


# --- the schema -------------------------------------------------------------------------------
class IKConfig(_Strict):
    """``robot.ik``: the random seeds of the start search (see :mod:`redundancy.model.ik`)."""

    seeds: PositiveInt = 64  #: random postures tried
    seed: Annotated[int, BeforeValidator(_no_bool), Field(ge=0)] = 0  #: of numpy's generator
    margin: NonNegative = 0.01  #: rad kept inside every joint limit


class RobotConfig(_Strict):
    """``robot:`` the model, its end-effector and task rows, the start configuration."""

    urdf: str | None = None  #: path to a URDF, relative to the config file
    example_robot_data: str | None = None  #: or a robot name from example-robot-data
    package_dirs: list[str] = []  #: where ``package://`` mesh paths are found
    end_effector: Annotated[str, Field(min_length=1)]  #: frame name
    task: Annotated[list[str], Field(min_length=1)]  #: rows among x, y, z (then rx, ry, rz)
    q0: list[Number] | Literal["ik"] | None = None  #: rad, or ``ik``: found from the path's start pose
    q0_deg: list[Number] | None = None  #: degrees
    collidable_links: Annotated[list[str], Field(min_length=1)] | None = None  #: default: all
    #: replace joint position limits: {joint name: [lower, upper]} in rad
    limits: dict[str, Annotated[list[Number], Field(min_length=2, max_length=2)]] | None = None
    #: joints removed from the model: names (fixed at 0, clamped into their limits) or name: value
    locked_joints: list[str] | dict[str, Number] = []
    meshes: Literal["convex", "raw"] = "convex"  #: mesh collision geometry: convex hulls or raw
    #: SRDF whose disabled pairs are not checked for self-collision, relative to the config;
    #: default: the URDF's stem + .srdf beside it, else example-robot-data's, else generated
    srdf: str | None = None
    ik: IKConfig | None = None  #: with ``q0: ik``: how the start is searched (redundancy.model.ik)

    @model_validator(mode="after")
    def _one_of(self) -> "RobotConfig":
        if (self.urdf is None) == (self.example_robot_data is None):
            raise ValueError("give exactly one of urdf and example_robot_data")
        if (self.q0 is None) == (self.q0_deg is None):
            raise ValueError("give exactly one of q0 (radians, or ik) and q0_deg (degrees)")
        if self.ik is not None and self.q0 != "ik":
            raise ValueError("ik settings need q0: ik")
        return self



class _PathBase(_Strict):
    segments: PositiveInt
    dt: Positive | None = None  #: s per segment
    duration: Positive | None = None  #: or s for the whole path
    #: ``fixed``: the times are the task's (default); ``free``: a nominal timing for the solve,
    #: the motion then retimed under the speed and acceleration limits (TOPP-RA)
    timing: Literal["fixed", "free"] = "fixed"
    #: pose tasks: world rotation vector turned over the path (rad); default: orientation held
    rotation: Vector3 | None = None
    rotation_deg: Vector3 | None = None  #: or in degrees
    #: the path's first position (world), required with ``q0: ik``; else it starts at the hand
    start: Vector3 | None = None
    #: with ``q0: ik`` on a pose task: the first orientation, a unit quaternion (w, x, y, z)
    start_orientation: Annotated[list[Number], Field(min_length=4, max_length=4)] | None = None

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
    """How lambda(t0) is found (see :mod:`redundancy.solver.shooting`); unset keys take the
    defaults of :class:`~redundancy.settings.ShootingSettings`."""

    method: Literal["influence", "newton", "newton-watchdog", "newton-broyden"] | None = None
    sensitivities: Literal["exact", "finite-difference"] | None = None  #: newton's Jacobian
    tol: Positive | None = None  #: on |lambda(t1) - lambda_f|
    max_iterations: PositiveInt | None = None
    fd_step: Positive | None = None  #: relative finite-difference step
    line_search: bool | None = None  #: backtracking on |residual| (newton)
    lambda0: list[Number] | None = None  #: first guess; default zeros

    def to_settings(self) -> ShootingSettings:
        given = {k: v for k, v in self.model_dump(exclude_none=True).items()}
        if "lambda0" in given:
            given["lambda0"] = tuple(given["lambda0"])
        return ShootingSettings(**given)


class LimitsConfig(_Strict):
    """``limits:`` what the robot can run (:mod:`redundancy.model.limits`): every scheme keeps
    them and the verdict checks them; ``limits: off`` (or false) for none (the thesis' scenes)."""

    margin: NonNegative | None = None  #: rad kept inside the position limits (default 0.01)
    speed_scale: Positive | None = None  #: x the URDF's velocity limits (default 1)
    speed: bool = True  #: false: no speed limit
    #: rad/s^2, one per joint or joint name -> value; false: none; default: the datasheet's, where known
    acceleration: list[Positive] | dict[str, Positive] | Literal[False] | None = None
    #: degrees per path point (default 7, CppFlow's); false: none
    max_joint_step_deg: Positive | Literal[False] | None = None
    self_collision: bool = True  #: check and avoid the robot's self pairs (robot.srdf)

    def arguments(self) -> dict:
        """The keyword arguments of :func:`redundancy.model.limits.motion_limits`."""
        out: dict = {"self_collision": self.self_collision}
        if self.margin is not None:
            out["margin"] = float(self.margin)
        if not self.speed:
            out["speed_scale"] = None
        elif self.speed_scale is not None:
            out["speed_scale"] = float(self.speed_scale)
        if self.acceleration is not None:
            out["acceleration"] = self.acceleration
        if self.max_joint_step_deg is False:
            out["max_step_deg"] = None
        elif self.max_joint_step_deg is not None:
            out["max_step_deg"] = float(self.max_joint_step_deg)
        return out


class DPConfig(_Strict):
    """The ``dp`` oracle's grid (:class:`~redundancy.settings.DPSettings`)."""

    resolution: PositiveInt | None = None
    max_joint_step_deg: Positive | None = None  #: degrees between path points
    parameter_joint: str | None = None

    def to_settings(self) -> DPSettings:
        given = self.model_dump(exclude_none=True)
        if "max_joint_step_deg" in given:
            given["max_joint_step"] = float(np.radians(given.pop("max_joint_step_deg")))
        return DPSettings(**given)


class LocalConfig(_Strict):
    """The local schemes' obstacle terms (:class:`~redundancy.settings.LocalSettings`)."""

    gain: Positive | None = None  #: 1/s
    influence_distance: Positive | None = None  #: d_i, model units
    stopping_distance: NonNegative | None = None  #: d_s, model units (< d_i: checked by make_scheme)
    damping_threshold: Positive | None = None  #: model units per rad
    max_damping: Positive | None = None  #: model units per rad
    max_step: Positive | None = None  #: qp-dampers: rad per step and joint (trust region)

    def to_settings(self) -> LocalSettings:
        return LocalSettings(**self.model_dump(exclude_none=True))


class DirectConfig(_Strict):
    """The ``direct`` scheme's optimiser (:class:`~redundancy.settings.DirectSettings`)."""

    max_iterations: PositiveInt | None = None
    tol: Positive | None = None  #: relative decrease of the cost per iteration
    gradient_tol: Positive | None = None  #: on the scaled gradient, relative to |J|
    memory: PositiveInt | None = None  #: L-BFGS correction pairs
    init: Literal["zero", "global-costate"] | None = None  #: alpha = 0 or the costate's extremal

    def to_settings(self) -> DirectSettings:
        return DirectSettings(**self.model_dump(exclude_none=True))


class SchemeConfig(_Strict):
    """``scheme:`` which redundancy resolution, its weights, integrator and options; unset keys
    take the defaults of :class:`~redundancy.settings.SchemeSettings`."""

    name: str
    Q: Annotated[list[Positive], Field(min_length=1)] | None = None  #: diag of Q1, per row of x_k
    R: Annotated[list[Positive], Field(min_length=1)] | None = None  #: diag of R1, per joint
    cost: Literal["quadratic", "bounded"] | None = None  #: see redundancy.solver.costs
    influence_distance: Positive | None = None  #: d_i of the bounded cost, model units
    integrator: Literal["one-step", "exact"] | None = None  #: see redundancy.solver.rollout
    substeps: PositiveInt | None = None  #: steps per path segment with the exact integrator
    terminal_weight: NonNegative | None = None  #: s
    clearance_target: Number | None = None  #: raise the weights until min clearance >= this
    growth: Annotated[float, BeforeValidator(_no_bool), Field(gt=1, allow_inf_nan=False)] | None = None
    max_weight_scale: Annotated[float, BeforeValidator(_no_bool), Field(ge=1, allow_inf_nan=False)] | None = None
    start_processes: PositiveInt | None = None  #: the global scheme's attempts at once; unset: one per core
    effort_budget: Positive | None = None  #: plain rollouts the global scheme may spend; unset: chosen or none
    shooting: ShootingConfig | None = None
    dp: DPConfig | None = None  #: the dp oracle's grid
    local: LocalConfig | None = None  #: the local schemes' obstacle terms
    direct: DirectConfig | None = None  #: the direct scheme's optimiser

    @model_validator(mode="before")
    @classmethod
    def _moved(cls, data):
        if isinstance(data, dict) and "joint_limits" in data:
            raise ValueError("scheme.joint_limits is gone: joint limits hold by default; set the margin "
                             "as limits.margin (or turn every limit off with limits: off)")
        return data

    @model_validator(mode="after")
    def _known(self) -> "SchemeConfig":
        from ..schemes import SCHEMES

        if self.name not in SCHEMES:
            raise ValueError(f"unknown scheme {self.name!r}; use one of {', '.join(SCHEMES)}")
        if self.cost == "bounded" and self.influence_distance is None:
            raise ValueError("cost: bounded needs influence_distance (model units)")
        return self

    def to_settings(self) -> SchemeSettings:
        """The frozen settings: the keys given here, the defaults for the others."""
        given = {k: getattr(self, k) for k in self.model_fields_set if getattr(self, k) is not None}
        for key in ("Q", "R"):
            if key in given:
                given[key] = tuple(given[key])
        for key in ("shooting", "dp", "local", "direct"):
            if key in given:
                given[key] = given[key].to_settings()
        return SchemeSettings(**given)


class SceneConfig(_Strict):
    """A whole scene: robot, obstacles (and a cell's ``world``), path and scheme."""

    name: str | None = None
    description: str | None = None
    robot: RobotConfig
    obstacles: list[ObstacleConfig] = []
    world: WorldConfig | None = None  #: a cell's URDF: its fixed collision geometry as obstacles
    path: PathConfig
    #: what the robot can run; false (``off``): no limits (default: every limit on)
    limits: LimitsConfig | Literal[False] = LimitsConfig()
    scheme: SchemeConfig
    #: free-form metadata (a generated problem's seed, its witness clearance, ...)
    meta: dict[str, Any] | None = None


#: the members of the tagged unions (obstacle shapes, path types, motions), for messages
TAGGED_MEMBERS = (*OBSTACLE_MEMBERS, LinePathConfig, PolylinePathConfig, ArcPathConfig)
