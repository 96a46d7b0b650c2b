"""The robot model: a Pinocchio model with its collision geometry, end-effector frame and task rows.

It is a description, fixed once loaded (:func:`redundancy.model.urdf.load_robot`): kinematic
model, geometry, the end-effector frame, which rows of the frame's 6D motion the task holds
(``x, y, z`` then optionally ``rx, ry, rz``), the joint limits, the reach and the link pairs
checked for self-collision (:mod:`redundancy.model.self_collision`). It holds no
kinematic data: evaluating at a configuration is :class:`redundancy.kinematics.state.KinematicState`'s
job, one per consumer.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import coal
import numpy as np
import pinocchio as pin

from ..errors import ModelError
from ..tolerances import TOLERANCES
from .self_collision import geometry_links

__all__ = ["RobotModel", "TASK_AXES", "ORIENTATION_AXES", "MESH_MODES"]

#: Names of the task rows, in the order of Pinocchio's 6D frame Jacobian (linear, then angular).
TASK_AXES = ("x", "y", "z", "rx", "ry", "rz")
ORIENTATION_AXES = ("rx", "ry", "rz")
#: How mesh collision geometry is used: its convex hull, or the raw triangles.
MESH_MODES = ("convex", "raw")


@dataclass(eq=False)
class RobotModel:
    """A Pinocchio model with its collision geometry, end-effector frame and task rows."""

    name: str
    model: pin.Model
    collision_model: pin.GeometryModel
    end_effector: str
    task: tuple[str, ...]
    source: str
    #: joints removed from the model, with the values they are fixed at (rad or m)
    locked_joints: dict[str, float] = field(default_factory=dict)
    #: how meshes are used, see MESH_MODES
    meshes: str = "convex"
    #: () -> GeometryModel: loads the visual geometry on first use (its meshes are slow to read)
    visual_loader: Callable[[], pin.GeometryModel | None] | None = field(default=None, repr=False)
    _visual_model: pin.GeometryModel | None = field(default=None, init=False, repr=False)
    #: where :attr:`self_pairs` come from: an SRDF file path, "example-robot-data", "generated"
    #: or "none"
    srdf: str = "none"
    #: the self pairs, or a () -> pairs that makes them on first use (a generated list)
    self_pairs_source: tuple | Callable[[], tuple] = field(default=(), repr=False)
    _self_pairs: tuple | None = field(default=None, init=False, repr=False)
    ee_frame_id: int = field(init=False)
    #: indices of the task rows among TASK_AXES
    task_rows: np.ndarray = field(init=False, repr=False)
    #: rows of a collidable point x_k (and of its costate): the task's position rows
    point_rows: np.ndarray = field(init=False, repr=False)
    #: columns of x_e that are positions (model units) / the rotation vector (rad)
    position_columns: np.ndarray = field(init=False, repr=False)
    orientation_columns: np.ndarray = field(init=False, repr=False)
    #: the position rows (0-2) of the task, in task order
    position_rows: np.ndarray = field(init=False, repr=False)
    #: joints from the base to the end-effector's joint, in order
    chain: tuple[int, ...] = field(init=False, repr=False)
    #: bound on the end-effector's distance from the world origin, model units (see _reach)
    reach: float = field(init=False)

    def __post_init__(self) -> None:
        if not self.model.existFrame(self.end_effector):
            raise ModelError(
                f"unknown frame {self.end_effector!r} in {self.source}; "
                f"frames: {', '.join(f.name for f in self.model.frames if f.name != 'universe')}",
                field="robot.end_effector",
            )
        unknown = [a for a in self.task if a not in TASK_AXES]
        if unknown or not self.task or len(set(self.task)) != len(self.task):
            raise ModelError(
                f"task rows must be distinct names from {list(TASK_AXES)}, got {list(self.task)}", field="robot.task"
            )
        orientation = [a for a in self.task if a in ORIENTATION_AXES]
        if orientation and (list(self.task[-3:]) != list(ORIENTATION_AXES) or len(orientation) != 3):
            raise ModelError(
                "orientation rows come as the three rx, ry, rz, last (e.g. [x, y, z, rx, ry, rz]); "
                f"got {list(self.task)}",
                field="robot.task",
            )
        if orientation and len(self.task) == 3:
            raise ModelError("a task needs at least one position row (x, y or z)", field="robot.task")
        if len(self.task) > self.model.nv:
            raise ModelError(
                f"{len(self.task)} task rows but only {self.model.nv} joints: not redundant", field="robot.task"
            )
        self.ee_frame_id = self.model.getFrameId(self.end_effector)
        self.task_rows = np.array([TASK_AXES.index(a) for a in self.task])
        self.point_rows = np.array([i for i in self.task_rows if i < 3])
        self.position_columns = np.flatnonzero(self.task_rows < 3)
        self.orientation_columns = np.flatnonzero(self.task_rows >= 3)
        self.position_rows = self.task_rows[self.position_columns]
        joint, chain = self.model.frames[self.ee_frame_id].parentJoint, []
        while joint > 0:
            chain.append(int(joint))
            joint = self.model.parents[joint]
        self.chain = tuple(reversed(chain))
        self.reach = _reach(self.model, self.ee_frame_id, self.chain)
        if not callable(self.self_pairs_source):
            self._self_pairs = self._checked_pairs(self.self_pairs_source)

    @property
    def self_pairs(self) -> tuple[tuple[str, str], ...]:
        """Pairs of links checked for self-collision: both with collision geometry, in model
        order (:mod:`redundancy.model.self_collision`; a generated list is made on first use)."""
        if self._self_pairs is None:
            self._self_pairs = self._checked_pairs(self.self_pairs_source())
        return self._self_pairs

    def _checked_pairs(self, pairs) -> tuple[tuple[str, str], ...]:
        links = self.collision_links
        out = tuple((str(a), str(b)) for a, b in pairs)
        for i, (a, b) in enumerate(out):
            if a == b or a not in links or b not in links:
                raise ModelError(
                    f"self pair ({a!r}, {b!r}) must name two different links with collision "
                    f"geometry: {', '.join(links)}",
                    field=f"robot.self_pairs[{i}]",
                )
        return out

    def placement(self, q, frame: str | None = None) -> pin.SE3:
        """The world placement of ``frame`` (default: the end-effector) at joint values ``q``
        (rad): where a path that starts at q must start."""
        from ..kinematics.state import KinematicState

        return KinematicState(self, np.asarray(q, dtype=float)).placement(frame)

    @property
    def has_orientation(self) -> bool:
        """Whether the task holds the end-effector orientation (rows rx, ry, rz)."""
        return self.orientation_columns.size > 0

    @property
    def visual_model(self) -> pin.GeometryModel | None:
        """The visual geometry (loaded on first use, with the same joints locked)."""
        if self._visual_model is None and self.visual_loader is not None:
            self._visual_model = self.visual_loader()
        return self._visual_model

    def collision_geometry_kinds(self) -> dict[str, int]:
        """How many collision geometries of each kind the model holds (capsule, sphere, box,
        convex, mesh, ...): which geometry the distance queries use."""
        kinds: dict[str, int] = {}
        for geom in self.collision_model.geometryObjects:
            kind = geometry_kind(geom.geometry)
            kinds[kind] = kinds.get(kind, 0) + 1
        return kinds

    # --- sizes and limits -------------------------------------------------------------------
    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def nv(self) -> int:
        return self.model.nv

    @property
    def joint_names(self) -> list[str]:
        """Names of the joints with a coordinate, in q order."""
        return [self.model.names[j] for j in range(1, self.model.njoints) if self.model.nqs[j] > 0]

    @property
    def lower_limits(self) -> np.ndarray:
        return np.asarray(self.model.lowerPositionLimit, dtype=float)

    @property
    def upper_limits(self) -> np.ndarray:
        return np.asarray(self.model.upperPositionLimit, dtype=float)

    @property
    def collision_links(self) -> list[str]:
        """Links (body frames) that carry collision geometry, in model order."""
        return geometry_links(self.model, self.collision_model)

    def check_configuration(self, q: np.ndarray, *, field: str = "robot.q0") -> None:
        """Raise ModelError if q has the wrong size, is not finite or leaves the joint limits."""
        if q.shape != (self.nq,):
            raise ModelError(
                f"expected {self.nq} values (joints {', '.join(self.joint_names)}), got {q.size}", field=field
            )
        if not np.all(np.isfinite(q)):
            raise ModelError("values must be finite", field=field)
        low, high, tol = self.lower_limits, self.upper_limits, TOLERANCES.joint_limit
        bad = np.flatnonzero((q < low - tol) | (q > high + tol))
        if bad.size:
            i = int(bad[0])
            raise ModelError(
                f"joint {self.joint_names[i]} = {q[i]:.6g} rad ({np.degrees(q[i]):.6g} deg) is "
                f"outside its limits [{low[i]:.6g}, {high[i]:.6g}] rad",
                field=field,
            )


def _reach(model: pin.Model, ee_frame_id: int, chain: tuple[int, ...]) -> float:
    """A bound on |end-effector - world origin| over every configuration, model units: the sum
    of the fixed offsets along the chain (world origin, joint origins, the end-effector frame;
    rotations do not change their lengths) plus, for each prismatic joint, its largest travel
    max(|lower|, |upper|) (unbounded travel makes the bound infinite). It is the scale of every
    relative tolerance."""
    offsets = [np.linalg.norm(model.jointPlacements[j].translation) for j in chain]
    offsets.append(np.linalg.norm(model.frames[ee_frame_id].placement.translation))
    travel = 0.0
    for j in chain:
        if model.joints[j].shortname().startswith("JointModelP"):  # prismatic, any axis
            q = model.idx_qs[j]
            travel += max(abs(float(model.lowerPositionLimit[q])), abs(float(model.upperPositionLimit[q])))
    return float(sum(offsets) + travel)


def geometry_kind(geometry: coal.CollisionGeometry) -> str:
    """capsule, sphere, box, ..., convex or mesh."""
    if isinstance(geometry, coal.Convex):
        return "convex"
    if isinstance(geometry, coal.BVHModelBase):
        return "mesh"
    return type(geometry).__name__.lower()
