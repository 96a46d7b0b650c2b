"""The robot model: a URDF (or an example-robot-data name) loaded into Pinocchio.

It holds the kinematic model and its data, the collision geometry, the end-effector frame and
the task rows, and evaluates per configuration q:

* ``x_e``  the task coordinates of the end-effector (thesis eq. 1), e.g. ``[x, y]``;
* ``J_e``  their Jacobian, rows of the frame Jacobian in LOCAL_WORLD_ALIGNED (thesis eq. 2).

Collision geometry is loaded as the URDF gives it, except that every cylinder becomes a capsule
of the same radius and length (as example-robot-data's ``panda_collision`` loader intends). A
cylinder of radius 0 is then a segment, the thesis' model of a link.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from .errors import ModelError

__all__ = ["RobotModel", "TASK_AXES", "load_robot"]

#: Names of the task rows, in the order of Pinocchio's 6D frame Jacobian (linear, then angular).
TASK_AXES = ("x", "y", "z", "rx", "ry", "rz")


@dataclass(eq=False)
class RobotModel:
    """A Pinocchio model with its collision geometry, end-effector frame and task rows."""

    name: str
    model: pin.Model
    collision_model: pin.GeometryModel
    visual_model: pin.GeometryModel | None
    end_effector: str
    task: tuple[str, ...]
    source: str
    data: pin.Data = field(init=False, repr=False)
    ee_frame_id: int = field(init=False)
    task_rows: np.ndarray = field(init=False, repr=False)
    point_rows: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not self.model.existFrame(self.end_effector):
            raise ModelError(
                f"unknown frame {self.end_effector!r} in {self.source}; "
                f"frames: {', '.join(_frame_names(self.model))}",
                field="robot.end_effector",
            )
        unknown = [a for a in self.task if a not in TASK_AXES]
        if unknown or not self.task or len(set(self.task)) != len(self.task):
            raise ModelError(
                f"task rows must be distinct names from {list(TASK_AXES)}, got {list(self.task)}",
                field="robot.task",
            )
        if any(a in ("rx", "ry", "rz") for a in self.task):
            raise ModelError(
                "orientation rows (rx, ry, rz) are not supported yet; use position rows x, y, z",
                field="robot.task",
            )
        if len(self.task) > self.model.nv:
            raise ModelError(
                f"{len(self.task)} task rows but only {self.model.nv} joints: not redundant",
                field="robot.task",
            )
        self.ee_frame_id = self.model.getFrameId(self.end_effector)
        self.task_rows = np.array([TASK_AXES.index(a) for a in self.task])
        # Rows of a collidable point x_k (and of its costate) are the task's position rows.
        self.point_rows = np.array([i for i in self.task_rows if i < 3])
        self.data = self.model.createData()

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
        names: list[str] = []
        for geom in self.collision_model.geometryObjects:
            name = self.model.frames[geom.parentFrame].name
            if name not in names:
                names.append(name)
        return names

    def reach(self) -> float:
        """Length of the kinematic chain from the base to the end-effector at q = neutral, model
        units: the sum of the joint-to-joint offsets, a scale for tolerances."""
        q = pin.neutral(self.model)
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        joint = self.model.frames[self.ee_frame_id].parentJoint
        points = [self.data.oMf[self.ee_frame_id].translation]
        while joint > 0:
            points.append(self.data.oMi[joint].translation)
            joint = self.model.parents[joint]
        points.append(np.zeros(3))
        return float(sum(np.linalg.norm(a - b) for a, b in zip(points[:-1], points[1:])))

    # --- kinematics -------------------------------------------------------------------------
    def update(self, q: np.ndarray) -> None:
        """Forward kinematics, joint Jacobians and frame placements at q (one pass)."""
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)

    def task_position(self) -> np.ndarray:
        """x_e: the task rows of the end-effector position (after :meth:`update`)."""
        return self.data.oMf[self.ee_frame_id].translation[self.task_rows]

    def ee_position(self) -> np.ndarray:
        """The end-effector position in 3D (after :meth:`update`)."""
        return self.data.oMf[self.ee_frame_id].translation.copy()

    def task_jacobian(self) -> np.ndarray:
        """J_e = d x_e / d q, m x nv (thesis eq. 2), after :meth:`update`."""
        J = pin.getFrameJacobian(self.model, self.data, self.ee_frame_id, pin.LOCAL_WORLD_ALIGNED)
        return J[self.task_rows]

    def forward(self, q: np.ndarray) -> np.ndarray:
        """x_e(q) for one configuration (convenience, not for the hot path)."""
        self.update(q)
        return self.task_position().copy()

    def point_jacobian(self, joint: int, point: np.ndarray) -> np.ndarray:
        """3 x nv Jacobian of the point ``point`` (world coordinates) fixed on the body of ``joint``:
        ``J_lin - skew(p - o_j) J_ang`` (after :meth:`update`)."""
        J = pin.getJointJacobian(self.model, self.data, joint, pin.LOCAL_WORLD_ALIGNED)
        r = point - self.data.oMi[joint].translation
        w = J[3:]
        return J[:3] + np.array([w[1] * r[2] - w[2] * r[1], w[2] * r[0] - w[0] * r[2], w[0] * r[1] - w[1] * r[0]])

    def joint_origins(self) -> np.ndarray:
        """World positions of the joint origins along the chain to the end-effector, then the
        end-effector itself (after :meth:`update`); used to draw the arm."""
        joint = self.model.frames[self.ee_frame_id].parentJoint
        chain = []
        while joint > 0:
            chain.append(self.data.oMi[joint].translation.copy())
            joint = self.model.parents[joint]
        return np.array([*reversed(chain), self.ee_position()])

    def set_limits(self, limits: dict[str, Sequence[float]], *, field: str = "robot.limits") -> None:
        """Replace the position limits (rad) of the named joints."""
        names = self.joint_names
        for name, (lower, upper) in limits.items():
            if name not in names:
                raise ModelError(f"unknown joint {name!r}; joints: {', '.join(names)}", field=f"{field}.{name}")
            if not lower < upper:
                raise ModelError(f"lower limit {lower:g} must be below upper limit {upper:g}",
                                 field=f"{field}.{name}")
            i = names.index(name)
            self.model.lowerPositionLimit[i] = lower
            self.model.upperPositionLimit[i] = upper

    def check_configuration(self, q: np.ndarray, *, field: str = "robot.q0") -> None:
        """Raise ModelError if q has the wrong size, is not finite or leaves the joint limits."""
        if q.shape != (self.nq,):
            raise ModelError(f"expected {self.nq} values (joints {', '.join(self.joint_names)}), "
                             f"got {q.size}", field=field)
        if not np.all(np.isfinite(q)):
            raise ModelError("values must be finite", field=field)
        low, high = self.lower_limits, self.upper_limits
        bad = np.flatnonzero((q < low - 1e-12) | (q > high + 1e-12))
        if bad.size:
            i = int(bad[0])
            raise ModelError(
                f"joint {self.joint_names[i]} = {q[i]:.6g} rad ({np.degrees(q[i]):.6g} deg) is "
                f"outside its limits [{low[i]:.6g}, {high[i]:.6g}] rad",
                field=field,
            )


# --- loading ---------------------------------------------------------------------------------
def load_robot(
    *,
    urdf: Path | None = None,
    example_robot_data: str | None = None,
    package_dirs: Sequence[Path] = (),
    end_effector: str,
    task: Sequence[str],
) -> RobotModel:
    """Load a robot from a URDF file or an example-robot-data name (exactly one of the two)."""
    if (urdf is None) == (example_robot_data is None):
        raise ModelError("give exactly one of robot.urdf and robot.example_robot_data", field="robot")
    if urdf is not None:
        model, collision, visual = _load_urdf(Path(urdf), [Path(p) for p in package_dirs])
        name, source = Path(urdf).stem, str(urdf)
    else:
        model, collision, visual = _load_example_robot_data(str(example_robot_data))
        name, source = str(example_robot_data), f"example-robot-data {example_robot_data!r}"
    _cylinders_to_capsules(collision)
    return RobotModel(name=name, model=model, collision_model=collision, visual_model=visual,
                      end_effector=end_effector, task=tuple(task), source=source)


def _load_urdf(path: Path, package_dirs: list[Path]) -> tuple[pin.Model, pin.GeometryModel, pin.GeometryModel]:
    if not path.is_file():
        raise ModelError(f"URDF file not found: {path}", field="robot.urdf")
    _validate_urdf(path)
    dirs = [str(p) for p in (package_dirs or [path.parent])]
    try:
        model = pin.buildModelFromUrdf(str(path))
        collision = pin.buildGeomFromUrdf(model, str(path), pin.COLLISION, package_dirs=dirs)
        visual = pin.buildGeomFromUrdf(model, str(path), pin.VISUAL, package_dirs=dirs)
    except (ValueError, RuntimeError) as exc:
        raise ModelError(f"cannot load URDF {path}: {exc}", field="robot.urdf") from None
    return model, collision, visual


def _validate_urdf(path: Path) -> None:
    """Check the URDF before Pinocchio sees it, so that a broken file gives one clear line
    (urdfdom would print to stderr and may drop elements silently)."""
    from lxml import etree
    import yourdfpy

    try:
        root = etree.parse(str(path)).getroot()
    except etree.XMLSyntaxError as exc:
        raise ModelError(f"{path} is not valid XML: {exc}", field="robot.urdf") from None
    if root.tag != "robot":
        raise ModelError(f"{path}: root element is <{root.tag}>, expected <robot>", field="robot.urdf")
    for link in root.iter("link"):
        for element in link.findall("collision"):
            geometry = element.find("geometry")
            kinds = [c.tag for c in geometry] if geometry is not None else []
            if not any(k in ("box", "cylinder", "sphere", "mesh") for k in kinds):
                raise ModelError(
                    f"{path}: link {link.get('name')!r} has a <collision> without a box, cylinder, "
                    f"sphere or mesh geometry (found {kinds or 'none'})", field="robot.urdf")
    try:
        robot = yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False,
                                   build_collision_scene_graph=False, load_collision_meshes=False)
    except Exception as exc:  # yourdfpy raises several types for malformed files
        raise ModelError(f"{path} is not a valid URDF: {exc}", field="robot.urdf") from None
    if not robot.validate():
        raise ModelError(f"{path} is not a valid URDF: {robot.errors[0]}", field="robot.urdf")


def _load_example_robot_data(name: str) -> tuple[pin.Model, pin.GeometryModel, pin.GeometryModel]:
    import example_robot_data as erd

    try:
        robot = erd.load(name)
    except ValueError:
        known = ", ".join(sorted(erd.robots_loader.ROBOTS))
        raise ModelError(f"unknown example-robot-data robot {name!r}; known: {known}",
                         field="robot.example_robot_data") from None
    return robot.model, robot.collision_model, robot.visual_model


def _cylinders_to_capsules(geometry_model: pin.GeometryModel) -> None:
    """Replace each cylinder by the capsule of the same radius and length, in place.

    coal.Capsule(radius, length) takes the full length; a Cylinder stores halfLength.
    """
    for geom in geometry_model.geometryObjects:
        if isinstance(geom.geometry, coal.Cylinder):
            geom.geometry = coal.Capsule(geom.geometry.radius, 2.0 * geom.geometry.halfLength)


def _frame_names(model: pin.Model) -> list[str]:
    return [f.name for f in model.frames if f.name != "universe"]
