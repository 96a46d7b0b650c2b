"""The robot model: a URDF (or an example-robot-data name) loaded into Pinocchio.

It holds the kinematic model and its data, the collision geometry, the end-effector frame and
the task rows, and evaluates per configuration q:

* ``x_e``  the task coordinates of the end-effector (thesis eq. 1), e.g. ``[x, y]``; a pose
  task ``[x, y, z, rx, ry, rz]`` records the orientation as the rotation vector ``log3(R)``;
* ``J_e``  their Jacobian, rows of the frame Jacobian in LOCAL_WORLD_ALIGNED (thesis eq. 2): the
  angular rows are the world angular velocity, so the orientation error that J_e+ closes is the
  world-frame ``log3(R_des R^T)``.

Loading (:func:`load_robot`): a URDF, or an example-robot-data name resolved to the URDF file its
loader reads (its Python loaders are not used: ``panda_collision``'s halves its capsules). Then,
in this order:

* continuous joints become revolute joints limited to +-2 pi, so that q is one angle per joint
  and ``q + dq`` stays a configuration (``nq == nv``);
* ``locked_joints`` are removed with ``pin.buildReducedModel``, from the kinematic model and the
  geometry models together, fixed at the given values (default: 0 clamped into the limits);
* every cylinder becomes the capsule of the same radius and length (URDF has no capsule), and a
  sphere contained in a capsule of the same link is dropped (URDFs write a capsule as a cylinder
  and two end spheres);
* meshes become their convex hulls (``meshes="convex"``, the default: 0.2-0.3 us a distance
  query instead of 10-25 us for the raw triangles), or stay raw (``meshes="raw"``).

A cylinder of radius 0 is then a segment, the thesis' model of a link.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from .errors import ModelError

__all__ = ["RobotModel", "TASK_AXES", "load_robot"]

#: Names of the task rows, in the order of Pinocchio's 6D frame Jacobian (linear, then angular).
TASK_AXES = ("x", "y", "z", "rx", "ry", "rz")
ORIENTATION_AXES = ("rx", "ry", "rz")
#: How mesh collision geometry is used: its convex hull, or the raw triangles.
MESH_MODES = ("convex", "raw")
#: Limits given to a continuous joint once loaded as a revolute one (rad).
CONTINUOUS_LIMIT = 2.0 * np.pi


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
    data: pin.Data = field(init=False, repr=False)
    _visual_model: pin.GeometryModel | None = field(default=None, init=False, repr=False)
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
        orientation = [a for a in self.task if a in ORIENTATION_AXES]
        if orientation and (list(self.task[-3:]) != list(ORIENTATION_AXES)
                            or len(orientation) != 3):
            raise ModelError(
                "orientation rows come as the three rx, ry, rz, last (e.g. [x, y, z, rx, ry, rz]); "
                f"got {list(self.task)}", field="robot.task")
        if orientation and len(self.task) == 3:
            raise ModelError("a task needs at least one position row (x, y or z)", field="robot.task")
        if len(self.task) > self.model.nv:
            raise ModelError(
                f"{len(self.task)} task rows but only {self.model.nv} joints: not redundant",
                field="robot.task",
            )
        self.ee_frame_id = self.model.getFrameId(self.end_effector)
        self.task_rows = np.array([TASK_AXES.index(a) for a in self.task])
        # Rows of a collidable point x_k (and of its costate) are the task's position rows.
        self.point_rows = np.array([i for i in self.task_rows if i < 3])
        #: columns of x_e that are positions (model units) / the rotation vector (rad)
        self.position_columns = np.flatnonzero(self.task_rows < 3)
        self.orientation_columns = np.flatnonzero(self.task_rows >= 3)
        self._n_position = len(self.position_columns)
        self._position_rows = self.task_rows[self.position_columns]
        self.data = self.model.createData()
        self._ee_view = (self.data, self.data.oMf[self.ee_frame_id])

    def _ee_placement(self) -> pin.SE3:
        """data.oMf[ee], kept as a view into ``data`` (updated in place by :meth:`update`)."""
        data, placement = self._ee_view
        if data is not self.data:  # data replaced: take the view anew
            self._ee_view = (self.data, self.data.oMf[self.ee_frame_id])
            placement = self._ee_view[1]
        return placement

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

    @visual_model.setter
    def visual_model(self, value) -> None:
        self._visual_model = value

    def collision_geometry_kinds(self) -> dict[str, int]:
        """How many collision geometries of each kind the model holds (capsule, sphere, box,
        convex, mesh, ...): which geometry the distance queries use."""
        kinds: dict[str, int] = {}
        for geom in self.collision_model.geometryObjects:
            kind = _geometry_kind(geom.geometry)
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
        """x_e: the task coordinates of the end-effector (after :meth:`update`), a new array: the
        position rows, then for a pose task the rotation vector log3(R) (rad)."""
        placement = self._ee_placement()
        if not self.has_orientation:
            return placement.translation.take(self.task_rows)
        return np.concatenate([placement.translation[self._position_rows], pin.log3(placement.rotation)])

    def ee_rotation(self) -> np.ndarray:
        """The end-effector orientation R (3 x 3, world), after :meth:`update`."""
        return self.data.oMf[self.ee_frame_id].rotation.copy()

    def task_error(self, target: np.ndarray, target_rotation: np.ndarray | None = None) -> np.ndarray:
        """The task error to close, x_des - x_e on the position rows and, for a pose task, the
        world-frame rotation vector log3(R_des R^T) (rad) to ``target_rotation`` (after
        :meth:`update`). It is what the world-aligned J_e maps joint displacements to."""
        placement = self._ee_placement()
        if not self.has_orientation:
            return target - placement.translation.take(self.task_rows)
        error = np.empty(len(self.task_rows))
        n = self._n_position
        error[:n] = target[:n] - placement.translation[self._position_rows]
        error[n:] = pin.log3(target_rotation @ placement.rotation.T)
        return error

    def task_error_jacobian(self, error: np.ndarray, jacobian: np.ndarray) -> np.ndarray:
        """d(task error)/dq at fixed targets, from the error and J_e: ``-J_e`` on the position
        rows; ``-Jlog3(R_err) J_rot`` on the orientation rows, R_err = exp3(error_rot) =
        R_des R^T (the right Jacobian of log3: the error's rotation moves by -J_rot dq)."""
        if not self.has_orientation:
            return -jacobian
        n = self._n_position
        out = -jacobian
        out[n:] = -pin.Jlog3(pin.exp3(error[n:])) @ jacobian[n:]
        return out

    def ee_position(self) -> np.ndarray:
        """The end-effector position in 3D (after :meth:`update`)."""
        return self.data.oMf[self.ee_frame_id].translation.copy()

    def task_jacobian(self) -> np.ndarray:
        """J_e = d x_e / d q, m x nv (thesis eq. 2), after :meth:`update`."""
        J = pin.getFrameJacobian(self.model, self.data, self.ee_frame_id, pin.LOCAL_WORLD_ALIGNED)
        return J.take(self.task_rows, axis=0)

    def forward(self, q: np.ndarray) -> np.ndarray:
        """x_e(q) for one configuration (convenience, not for the hot path)."""
        self.update(q)
        return self.task_position().copy()

    def placement(self, q: np.ndarray, frame: str | None = None) -> pin.SE3:
        """World placement of ``frame`` (default: the end-effector) at q (convenience)."""
        frame_id = self.ee_frame_id if frame is None else self.model.getFrameId(frame)
        pin.framesForwardKinematics(self.model, self.data, q)
        return pin.SE3(self.data.oMf[frame_id])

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
    locked_joints: Sequence[str] | Mapping[str, float] = (),
    meshes: str = "convex",
) -> RobotModel:
    """Load a robot from a URDF file or an example-robot-data name (exactly one of the two).

    ``locked_joints``: names (fixed at 0 clamped into their limits) or names -> values (rad or
    m). ``meshes``: ``"convex"`` (hulls, the default) or ``"raw"``. See the module docstring."""
    if (urdf is None) == (example_robot_data is None):
        raise ModelError("give exactly one of robot.urdf and robot.example_robot_data", field="robot")
    if meshes not in MESH_MODES:
        raise ModelError(f"must be one of {list(MESH_MODES)} (got {meshes!r})", field="robot.meshes")
    if urdf is not None:
        path, dirs = Path(urdf), [Path(p) for p in package_dirs]
        if not path.is_file():
            raise ModelError(f"URDF file not found: {path}", field="robot.urdf")
        _validate_urdf(path)
        name, source = path.stem, str(path)
    else:
        path, dirs = _example_robot_data_urdf(str(example_robot_data))
        name, source = str(example_robot_data), f"example-robot-data {example_robot_data!r}"
    xml = _continuous_as_revolute(path)
    dirs = [str(p) for p in [*dirs, path.parent]]  # relative mesh paths resolve from the URDF's folder
    try:
        model = pin.buildModelFromXML(xml)
        collision = pin.buildGeomFromUrdfString(model, xml, pin.COLLISION, package_dirs=dirs)
    except (ValueError, RuntimeError) as exc:
        raise ModelError(f"cannot load URDF {path}: {exc}", field="robot.urdf") from None
    locked = _locked_values(model, locked_joints)
    reduced_model, collision = _lock(model, collision, locked)
    _cylinders_to_capsules(collision)
    _drop_spheres_inside_capsules(collision)
    if meshes == "convex":
        _meshes_to_convex_hulls(collision)

    def visual() -> pin.GeometryModel | None:
        try:
            geometry = pin.buildGeomFromUrdfString(model, xml, pin.VISUAL, package_dirs=dirs)
        except (ValueError, RuntimeError):
            return None
        return _lock(model, geometry, locked)[1]

    return RobotModel(name=name, model=reduced_model, collision_model=collision,
                      end_effector=end_effector, task=tuple(task), source=source,
                      locked_joints=locked, meshes=meshes, visual_loader=visual)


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


def _example_robot_data_urdf(name: str) -> tuple[Path, list[Path]]:
    """The URDF file example-robot-data's loader ``name`` reads, and its package folder."""
    from example_robot_data import robots_loader

    loader = robots_loader.ROBOTS.get(name)
    if loader is None:
        known = ", ".join(sorted(robots_loader.ROBOTS))
        raise ModelError(f"unknown example-robot-data robot {name!r}; known: {known}",
                         field="robot.example_robot_data")
    if not loader.urdf_filename:
        raise ModelError(f"example-robot-data robot {name!r} has no URDF (SDF only)",
                         field="robot.example_robot_data")
    relative = Path(loader.path) / loader.urdf_subpath / loader.urdf_filename
    root = Path(robots_loader.getModelPath(str(relative)))
    return (root / relative).resolve(), [(root / ".." / "..").resolve()]


def _continuous_as_revolute(path: Path) -> str:
    """The URDF text with every continuous joint made revolute within +-CONTINUOUS_LIMIT (its
    own limits, if any, are ignored as ROS ignores them for continuous joints)."""
    from lxml import etree

    try:
        root = etree.parse(str(path)).getroot()
    except etree.XMLSyntaxError as exc:
        raise ModelError(f"{path} is not valid XML: {exc}", field="robot.urdf") from None
    for joint in root.iter("joint"):
        if joint.get("type") != "continuous":
            continue
        joint.set("type", "revolute")
        limit = joint.find("limit")
        if limit is None:
            limit = etree.SubElement(joint, "limit", effort="0", velocity="0")
        limit.set("lower", repr(-CONTINUOUS_LIMIT))
        limit.set("upper", repr(CONTINUOUS_LIMIT))
    return etree.tostring(root, encoding="unicode")


def _locked_values(model: pin.Model, locked: Sequence[str] | Mapping[str, float]) -> dict[str, float]:
    """Names -> values of the joints to lock, checked against the model."""
    values = dict(locked) if isinstance(locked, Mapping) else {name: None for name in locked}
    movable = [model.names[j] for j in range(1, model.njoints) if model.nqs[j] > 0]
    out = {}
    for i, (name, value) in enumerate(values.items()):
        key = f"robot.locked_joints.{name}" if isinstance(locked, Mapping) else f"robot.locked_joints[{i}]"
        if not model.existJointName(name) or name not in movable:
            raise ModelError(f"unknown joint {name!r}; joints: {', '.join(movable)}", field=key)
        j = model.getJointId(name)
        if model.nqs[j] != 1:
            raise ModelError(f"joint {name!r} has {model.nqs[j]} coordinates; only 1-DOF joints "
                             "can be locked at a value", field=key)
        low = float(model.lowerPositionLimit[model.idx_qs[j]])
        high = float(model.upperPositionLimit[model.idx_qs[j]])
        if value is None:
            value = min(max(0.0, low), high)
        elif not low - 1e-12 <= value <= high + 1e-12:
            raise ModelError(f"{value:.6g} is outside the limits [{low:.6g}, {high:.6g}] of {name!r}",
                             field=key)
        out[name] = float(value)
    return out


def _lock(model: pin.Model, geometry: pin.GeometryModel, locked: dict[str, float]):
    """(reduced model, reduced geometry): ``locked`` fixed, by pin.buildReducedModel."""
    if not locked:
        return model, geometry
    q_ref = pin.neutral(model)
    for name, value in locked.items():
        q_ref[model.idx_qs[model.getJointId(name)]] = value
    ids = [model.getJointId(name) for name in locked]
    reduced, geometries = pin.buildReducedModel(model, [geometry], ids, q_ref)
    return reduced, geometries[0]


def _geometry_kind(geometry: coal.CollisionGeometry) -> str:
    if isinstance(geometry, coal.Convex):
        return "convex"
    if isinstance(geometry, coal.BVHModelBase):
        return "mesh"
    return type(geometry).__name__.lower()


def _cylinders_to_capsules(geometry_model: pin.GeometryModel) -> None:
    """Replace each cylinder by the capsule of the same radius and length, in place.

    coal.Capsule(radius, length) takes the full length; a Cylinder stores halfLength.
    """
    for geom in geometry_model.geometryObjects:
        if isinstance(geom.geometry, coal.Cylinder):
            geom.geometry = coal.Capsule(geom.geometry.radius, 2.0 * geom.geometry.halfLength)


def _drop_spheres_inside_capsules(geometry_model: pin.GeometryModel, *, rtol: float = 2e-3) -> None:
    """Remove each sphere contained in a capsule of the same frame (it adds pairs, not shape),
    to within ``rtol`` of the capsule radius (URDF angles such as rpy="0 0 1.57" are rounded)."""
    objects = list(geometry_model.geometryObjects)
    drop = []
    for sphere in objects:
        if not isinstance(sphere.geometry, coal.Sphere):
            continue
        centre = sphere.placement.translation
        for capsule in objects:
            g = capsule.geometry
            if capsule.parentFrame != sphere.parentFrame or not isinstance(g, coal.Capsule):
                continue
            local = capsule.placement.actInv(centre)  # sphere centre in the capsule frame
            along = np.clip(local[2], -g.halfLength, g.halfLength)
            off_axis = np.linalg.norm(local - np.array([0.0, 0.0, along]))
            if off_axis + sphere.geometry.radius <= g.radius * (1.0 + rtol):
                drop.append(sphere.name)
                break
    for name in drop:
        geometry_model.removeGeometryObject(name)


def _meshes_to_convex_hulls(geometry_model: pin.GeometryModel) -> None:
    """Replace each triangle mesh by its convex hull (coal.Convex), in place."""
    for geom in geometry_model.geometryObjects:
        if isinstance(geom.geometry, coal.BVHModelBase):
            geom.geometry.buildConvexRepresentation(False)
            geom.geometry = geom.geometry.convex


def _frame_names(model: pin.Model) -> list[str]:
    return [f.name for f in model.frames if f.name != "universe"]
