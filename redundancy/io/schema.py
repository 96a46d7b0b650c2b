"""The YAML scene schema (pydantic): what a config may say, validated field by field.

Frozen models with unknown keys forbidden; :mod:`redundancy.io.messages` turns a validation
error into one line naming the field. ``SchemeConfig.to_settings()`` gives the frozen
:class:`~redundancy.settings.SchemeSettings`, where the defaults live.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BeforeValidator, Field, model_validator

from ..settings import DirectSettings, DPSettings, LocalSettings, SchemeSettings, ShootingSettings
from .fields import (  # noqa: F401
    AboveOne,
    AtLeastOne,
    Name,
    NonNegative,
    Number,
    Positive,
    PositiveInt,
    Quaternion,
    Strict as _Strict,
    Vector3,
    no_bool as _no_bool,
)
from .obstacle_schema import (
    OBSTACLE_MEMBERS,
    BoxConfig,
    CapsuleConfig,
    CylinderConfig,
    LinearMotionConfig,
    MeshConfig,
    ObstacleConfig,
    PointsConfig,
    SphereConfig,
    WaypointMotionConfig,
    WorldConfig,
)

__all__ = [
    "SceneConfig",
    "RobotConfig",
    "IKConfig",
    "SphereConfig",
    "BoxConfig",
    "CapsuleConfig",
    "CylinderConfig",
    "MeshConfig",
    "PointsConfig",
    "WorldConfig",
    "LinearMotionConfig",
    "WaypointMotionConfig",
    "LinePathConfig",
    "PolylinePathConfig",
    "ArcPathConfig",
    "SchemeConfig",
    "ShootingConfig",
    "LimitsConfig",
    "LocalConfig",
    "DirectConfig",
    "TAGGED_MEMBERS",
]


# --- the schema -------------------------------------------------------------------------------
class IKConfig(_Strict):
    """``robot.ik``: the start search (see :mod:`redundancy.model.ik`): its random seeds and, with
    ``q0: free``, how many starts are tried."""

    seeds: PositiveInt = Field(64, description="random postures tried")
    seed: Annotated[int, BeforeValidator(_no_bool), Field(ge=0)] = Field(0, description="of numpy's generator")
    margin: NonNegative = Field(0.01, description="rad each iterate keeps inside every joint limit")
    starts: PositiveInt = Field(
        4,
        description="with ``q0: free``: the most distinct starts the solve tries, "
        "the clearest first (dp takes any IK solution)",
    )


class RobotConfig(_Strict):
    """``robot:`` the model, its end-effector and task rows, the start configuration."""

    urdf: str | None = Field(None, description="path to a URDF, relative to the config file")
    example_robot_data: str | None = Field(None, description="or a robot name from example-robot-data")
    package_dirs: list[str] = Field([], description="where ``package://`` mesh paths are found")
    end_effector: Annotated[str, Field(min_length=1)] = Field(description="a frame of the model")
    task: Annotated[list[str], Field(min_length=1)] = Field(description="rows among x, y, z (then rx, ry, rz)")
    q0: list[Number] | Literal["ik", "free"] | None = Field(
        None,
        description="rad, or ``ik``: from the path's start pose, or ``free``: the solve chooses among "
        "IK solutions of it",
    )
    q0_deg: list[Number] | None = Field(None, description="or the start in degrees")
    collidable_links: Annotated[list[str], Field(min_length=1)] | None = Field(
        None, description="links paired with the obstacles; default: every link with collision geometry"
    )
    limits: dict[str, Annotated[list[Number], Field(min_length=2, max_length=2)]] | None = Field(
        None, description="replace joint position limits: {joint name: [lower, upper]} in rad"
    )
    locked_joints: list[str] | dict[str, Number] = Field(
        [], description="joints removed from the model: names (fixed at 0, clamped into their limits) or name: value"
    )
    meshes: Literal["convex", "raw"] = Field("convex", description="mesh collision geometry: convex hulls or raw")
    srdf: str | None = Field(
        None,
        description="SRDF whose disabled pairs are not checked for self-collision "
        "(relative path); default: beside the URDF, else example-robot-data's, else generated",
    )
    ik: IKConfig | None = Field(None, description="with ``q0: ik`` or ``free``: how the start is searched")

    @model_validator(mode="after")
    def _one_of(self) -> RobotConfig:
        if (self.urdf is None) == (self.example_robot_data is None):
            raise ValueError("give exactly one of urdf and example_robot_data")
        if (self.q0 is None) == (self.q0_deg is None):
            raise ValueError("give exactly one of q0 (radians, ik or free) and q0_deg (degrees)")
        if self.ik is not None and self.q0 not in ("ik", "free"):
            raise ValueError("ik settings need q0: ik or q0: free")
        if self.ik is not None and "starts" in self.ik.model_fields_set and self.q0 != "free":
            raise ValueError("ik.starts needs q0: free (q0: ik takes the one clearest start)")
        return self


class _PathBase(_Strict):
    segments: PositiveInt = Field(description="path segments; one more path points")
    dt: Positive | None = Field(None, description="s per segment")
    duration: Positive | None = Field(None, description="or s for the whole path")
    timing: Literal["fixed", "free"] = Field(
        "fixed",
        description="``fixed``: the times are the task's; "
        "``free``: a nominal timing for the solve, the motion then retimed "
        "under the speed and acceleration limits (TOPP-RA)",
    )
    rotation: Vector3 | None = Field(None, description="pose tasks: world rotation vector over the path, rad")
    rotation_deg: Vector3 | None = Field(None, description="or in degrees")
    start: Vector3 | None = Field(
        None,
        description="the path's first position (world), required with ``q0: ik`` "
        "or ``free``; else it starts at the hand",
    )
    start_orientation: Quaternion | None = Field(
        None,
        description="with ``q0: ik`` or ``free`` on a pose task: the first orientation, a unit quaternion (w, x, y, z)",
    )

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

    type: Literal["line"] = Field(description="the path's kind")
    step: Vector3 | None = Field(None, description="displacement per segment, world coordinates")
    end: Vector3 | None = Field(None, description="or the end point, world coordinates")

    @model_validator(mode="after")
    def _step_or_end(self):
        if (self.step is None) == (self.end is None):
            raise ValueError("give exactly one of step (per segment) and end (point)")
        return self


class PolylinePathConfig(_PathBase):
    """Straight legs from the start through ``waypoints`` (world coordinates)."""

    type: Literal["polyline"] = Field(description="the path's kind")
    waypoints: Annotated[list[Vector3], Field(min_length=1)] = Field(description="world; each one a path point")


class ArcPathConfig(_PathBase):
    """A rotation of the start point by ``angle`` about ``axis`` through ``center``."""

    type: Literal["arc"] = Field(description="the path's kind")
    center: Vector3 = Field(description="a point of the axis, world")
    axis: Vector3 = Field(description="the rotation axis, world, not zero")
    angle: Number | None = Field(None, description="rad, right hand rule about axis")
    angle_deg: Number | None = Field(None, description="or degrees")

    @model_validator(mode="after")
    def _angle(self):
        if (self.angle is None) == (self.angle_deg is None):
            raise ValueError("give exactly one of angle (radians) and angle_deg (degrees)")
        if not np.any(self.axis):
            raise ValueError("axis must not be zero")
        return self


PathConfig = Annotated[LinePathConfig | PolylinePathConfig | ArcPathConfig, Field(discriminator="type")]


class ShootingConfig(_Strict):
    """How lambda(t0) is found (see :mod:`redundancy.solver.shooting`); unset keys take the
    defaults of :class:`~redundancy.settings.ShootingSettings`."""

    method: Literal["influence", "newton", "newton-watchdog", "newton-broyden"] | None = Field(
        None, description="the update of lambda(t0); default: newton where Q is given, else newton-broyden"
    )
    sensitivities: Literal["exact", "finite-difference"] | None = Field(None, description="newton's Jacobian")
    tol: Positive | None = Field(None, description="on |lambda(t1) - lambda_f|")
    max_iterations: PositiveInt | None = Field(None, description="iterations before it stops unconverged")
    fd_step: Positive | None = Field(None, description="relative finite-difference step")
    line_search: bool | None = Field(None, description="backtracking on |residual| (newton)")
    lambda0: list[Number] | None = Field(None, description="first guess; default zeros (or first order)")

    def to_settings(self) -> ShootingSettings:
        given = {k: v for k, v in self.model_dump(exclude_none=True).items()}
        if "lambda0" in given:
            given["lambda0"] = tuple(given["lambda0"])
        return ShootingSettings(**given)


class LimitsConfig(_Strict):
    """``limits:`` what the robot can run (:mod:`redundancy.model.limits`): every scheme keeps
    them and the verdict checks them; ``limits: off`` (or false) for none (the thesis' scenes)."""

    margin: NonNegative | None = Field(None, description="rad kept inside the position limits")
    speed_scale: Positive | None = Field(None, description="x the URDF's velocity limits")
    speed: bool = Field(True, description="false: no speed limit")
    acceleration: list[Positive] | dict[str, Positive] | Literal[False] | None = Field(
        None, description="rad/s^2, one per joint or joint name -> value; false: none; default: the datasheet's"
    )
    max_joint_step_deg: Positive | Literal[False] | None = Field(None, description="deg per path point; false: none")
    self_collision: bool = Field(True, description="check and avoid the robot's self pairs (robot.srdf)")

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

    resolution: PositiveInt | None = Field(None, description="values of the self-motion parameter per path point")
    max_joint_step_deg: Positive | None = Field(None, description="degrees between path points")
    parameter_joint: str | None = Field(None, description="the joint that parametrises the self-motion")

    def to_settings(self) -> DPSettings:
        given = self.model_dump(exclude_none=True)
        if "max_joint_step_deg" in given:
            given["max_joint_step"] = float(np.radians(given.pop("max_joint_step_deg")))
        return DPSettings(**given)


class LocalConfig(_Strict):
    """The local schemes' obstacle terms (:class:`~redundancy.settings.LocalSettings`)."""

    gain: Positive | None = Field(None, description="1/s, the rate of the obstacle term")
    influence_distance: Positive | None = Field(None, description="d_i, model units: farther pairs are ignored")
    stopping_distance: NonNegative | None = Field(None, description="d_s, model units (< d_i)")
    damping_threshold: Positive | None = Field(None, description="eps of the damped inverses, model units per rad")
    max_damping: Positive | None = Field(None, description="mu_max of the damped inverses, model units per rad")
    max_step: Positive | None = Field(None, description="qp-dampers: rad per step and joint (trust region)")

    def to_settings(self) -> LocalSettings:
        return LocalSettings(**self.model_dump(exclude_none=True))


class DirectConfig(_Strict):
    """The ``direct`` scheme's optimiser (:class:`~redundancy.settings.DirectSettings`)."""

    max_iterations: PositiveInt | None = Field(None, description="L-BFGS-B iterations")
    tol: Positive | None = Field(None, description="relative decrease of the cost per iteration")
    gradient_tol: Positive | None = Field(None, description="on the scaled gradient, relative to |J|")
    memory: PositiveInt | None = Field(None, description="L-BFGS correction pairs")
    init: Literal["zero", "global-costate"] | None = Field(None, description="alpha = 0 or the costate's extremal")

    def to_settings(self) -> DirectSettings:
        return DirectSettings(**self.model_dump(exclude_none=True))


class SchemeConfig(_Strict):
    """``scheme:`` which redundancy resolution, its weights, integrator and options; unset keys
    take the defaults of :class:`~redundancy.settings.SchemeSettings`."""

    name: str = Field(description="the scheme, one of redundancy.schemes.SCHEMES")
    Q: Annotated[list[Positive], Field(min_length=1)] | None = Field(None, description="diag of Q1, per row of x_k")
    R: Annotated[list[Positive], Field(min_length=1)] | None = Field(None, description="diag of R1, per joint (ones)")
    cost: Literal["quadratic", "bounded"] | None = Field(None, description="the state cost (redundancy.solver.costs)")
    influence_distance: Positive | None = Field(None, description="d_i of the bounded cost, model units")
    integrator: Literal["one-step", "exact"] | None = Field(None, description="see redundancy.solver.rollout")
    substeps: PositiveInt | None = Field(None, description="steps per path segment with the exact integrator")
    terminal_weight: NonNegative | None = Field(None, description="s: terminal cost h = w l(x_k(t1))")
    clearance_target: Number | None = Field(None, description="raise the weights until min clearance >= this")
    growth: AboveOne | None = Field(None, description="weight factor per fixed continuation step")
    max_weight_scale: AtLeastOne | None = Field(None, description="the continuation gives up beyond this scale")
    start_processes: PositiveInt | None = Field(
        None,
        description=(
            "the global scheme's attempts at once, each in a process; "
            "default: one per core from the command line, 1 in the library"
        ),
    )
    effort_budget: Positive | None = Field(None, description="plain rollouts the global scheme may spend")
    shooting: ShootingConfig | None = Field(None, description="how lambda(t0) is found")
    dp: DPConfig | None = Field(None, description="the dp oracle's grid")
    local: LocalConfig | None = Field(None, description="the local schemes' obstacle terms")
    direct: DirectConfig | None = Field(None, description="the direct scheme's optimiser")

    @model_validator(mode="before")
    @classmethod
    def _moved(cls, data):
        if isinstance(data, dict) and "joint_limits" in data:
            raise ValueError(
                "scheme.joint_limits is gone: joint limits hold by default; set the margin "
                "as limits.margin (or turn every limit off with limits: off)"
            )
        return data

    @model_validator(mode="after")
    def _known(self) -> SchemeConfig:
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

    name: str | None = Field(None, description="the scene's name; default: the file's stem")
    description: str | None = Field(None, description="what the scene is, in words")
    robot: RobotConfig = Field(description="the robot, its end-effector and task, the start")
    obstacles: list[ObstacleConfig] = Field([], description="each paired with every collidable link")
    world: WorldConfig | None = Field(None, description="a cell's URDF: its fixed collision geometry as obstacles")
    path: PathConfig = Field(description="the end-effector's path, from its position at q0")
    limits: LimitsConfig | Literal[False] = Field(
        LimitsConfig(), description="what the robot can run; false (``off``): no limits (default: every limit on)"
    )
    scheme: SchemeConfig = Field(description="the redundancy resolution and its settings")
    meta: dict[str, Any] | None = Field(None, description="free-form metadata (a generated problem's seed, ...)")


#: the members of the tagged unions (obstacle shapes, path types, motions), for messages
TAGGED_MEMBERS = (*OBSTACLE_MEMBERS, LinePathConfig, PolylinePathConfig, ArcPathConfig)
