"""The obstacles of the YAML schema (:mod:`redundancy.io.schema`): their motions, the shapes
(sphere, box, capsule, cylinder, and from files: mesh, points), and the ``world:`` of a cell's
URDF. Paths are relative to the config file (resolved by :mod:`redundancy.io.build`); what the
file shapes mean: :mod:`redundancy.model.obstacle_files`."""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
import pinocchio as pin
from pydantic import Field, model_validator

from .fields import Name, Positive, Strict as _Strict, Vector3

__all__ = [
    "LinearMotionConfig",
    "WaypointMotionConfig",
    "MotionConfig",
    "SphereConfig",
    "BoxConfig",
    "CapsuleConfig",
    "CylinderConfig",
    "MeshConfig",
    "PointsConfig",
    "ObstacleConfig",
    "WorldConfig",
    "OBSTACLE_MEMBERS",
]


class LinearMotionConfig(_Strict):
    """c(t) = center + velocity t."""

    type: Literal["linear"] = Field(description="the motion's kind")
    velocity: Vector3 = Field(description="world, model units per second")


class WaypointMotionConfig(_Strict):
    """c(t) piecewise linear from ``center`` at t = 0 through ``points`` at ``times``."""

    type: Literal["waypoints"] = Field(description="the motion's kind")
    times: Annotated[list[Positive], Field(min_length=1)] = Field(description="s, increasing")
    points: Annotated[list[Vector3], Field(min_length=1)] = Field(description="world, one per time; held after")

    @model_validator(mode="after")
    def _consistent(self) -> WaypointMotionConfig:
        if len(self.times) != len(self.points):
            raise ValueError(f"{len(self.times)} times but {len(self.points)} points")
        if any(b <= a for a, b in zip(self.times, self.times[1:])):
            raise ValueError(f"times must increase (got {self.times})")
        return self


MotionConfig = Annotated[LinearMotionConfig | WaypointMotionConfig, Field(discriminator="type")]


class _ObstacleBase(_Strict):
    name: Name = Field(description="names the obstacle in columns and messages")
    center: Vector3 = Field(description="world, at t = 0")
    rpy: Vector3 | None = Field(None, description="orientation, roll-pitch-yaw (rad), default none")
    rpy_deg: Vector3 | None = Field(None, description="or in degrees")
    motion: MotionConfig | None = Field(None, description="the centre's motion c(t); default: static")

    @model_validator(mode="after")
    def _one_of(self):
        if self.rpy is not None and self.rpy_deg is not None:
            raise ValueError("give at most one of rpy (radians) and rpy_deg (degrees)")
        return self

    def rotation(self) -> np.ndarray:
        rpy = np.radians(self.rpy_deg) if self.rpy_deg is not None else np.asarray(self.rpy or [0, 0, 0], float)
        return pin.rpy.rpyToMatrix(*rpy)


class SphereConfig(_ObstacleBase):
    """A sphere obstacle (the thesis' obstacle with its safety zone)."""

    shape: Literal["sphere"] = Field(description="the obstacle's shape")
    radius: Positive = Field(description="model units")


class BoxConfig(_ObstacleBase):
    """A box: full edge lengths along its own x, y, z."""

    shape: Literal["box"] = Field(description="the obstacle's shape")
    size: Annotated[list[Positive], Field(min_length=3, max_length=3)] = Field(description="full edges, model units")


class CapsuleConfig(_ObstacleBase):
    """A capsule along its z axis: ``length`` between the centres of its end caps."""

    shape: Literal["capsule"] = Field(description="the obstacle's shape")
    radius: Positive = Field(description="model units")
    length: Positive = Field(description="between the end caps' centres, model units")


class CylinderConfig(_ObstacleBase):
    """A cylinder along its z axis."""

    shape: Literal["cylinder"] = Field(description="the obstacle's shape")
    radius: Positive = Field(description="model units")
    length: Positive = Field(description="along its z axis, model units")


#: a file, relative to the config
FilePath = Annotated[str, Field(min_length=1)]


class MeshConfig(_ObstacleBase):
    """A triangle mesh from ``file`` (STL, OBJ, DAE, PLY), its file's origin at ``center``
    (default the world origin): as its convex hull (``mode: convex``, the default), a convex
    decomposition (``mode: decomposed`` or ``decompose: true``; CoACD's ``concavity``) or its
    raw triangles (``mode: raw``)."""

    shape: Literal["mesh"] = Field(description="the obstacle's shape")
    center: Vector3 = Field([0.0, 0.0, 0.0], description="world, the file's origin at t = 0")
    file: FilePath = Field(description="STL, OBJ, DAE or PLY, relative to the config")
    scale: Positive | Annotated[list[Positive], Field(min_length=3, max_length=3)] = Field(
        1.0, description="file units -> model units, one factor or one per axis"
    )
    mode: Literal["convex", "decomposed", "raw"] | None = Field(
        None, description="its convex hull (default), a convex decomposition (CoACD) or the raw triangles"
    )
    decompose: bool | None = Field(None, description="true: mode decomposed")
    concavity: Annotated[float, Field(gt=0, le=1)] | None = Field(
        None, description="CoACD's concavity threshold (mode decomposed; default 0.05)"
    )

    @model_validator(mode="after")
    def _decomposed(self) -> MeshConfig:
        if self.decompose is not None and (self.mode == "decomposed") != self.decompose and self.mode is not None:
            raise ValueError(f"decompose: {str(self.decompose).lower()} contradicts mode: {self.mode}")
        if self.concavity is not None and not (self.decompose or self.mode == "decomposed"):
            raise ValueError("concavity goes with mode: decomposed")
        return self


class PointsConfig(_ObstacleBase):
    """A point cloud from ``file`` (.npy N x 3, or .ply) as an octree of cells of
    ``resolution`` (model units), its file's origin at ``center`` (default the world origin)."""

    shape: Literal["points"] = Field(description="the obstacle's shape")
    center: Vector3 = Field([0.0, 0.0, 0.0], description="world, the file's origin at t = 0")
    file: FilePath = Field(description=".npy (N x 3) or .ply points, relative to the config")
    resolution: Positive = Field(description="octree cell size, model units")


ObstacleConfig = Annotated[
    SphereConfig | BoxConfig | CapsuleConfig | CylinderConfig | MeshConfig | PointsConfig, Field(discriminator="shape")
]


class WorldConfig(_Strict):
    """``world:`` a cell's URDF: every collision geometry fixed to the world is a static
    obstacle named by its link."""

    urdf: FilePath = Field(description="the cell's URDF, relative to the config")
    package_dirs: list[str] = Field([], description="where ``package://`` mesh paths are found")
    meshes: Literal["convex", "raw"] = Field("convex", description="mesh geometry as convex hulls (default) or raw")


#: the obstacle members of the tagged unions, for messages
OBSTACLE_MEMBERS = (
    SphereConfig,
    BoxConfig,
    CapsuleConfig,
    CylinderConfig,
    MeshConfig,
    PointsConfig,
    LinearMotionConfig,
    WaypointMotionConfig,
)
