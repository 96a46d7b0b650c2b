"""Loading a robot: a URDF (or an example-robot-data name) into a :class:`RobotModel`.

The file is read once and parsed once with lxml; the same text is checked by yourdfpy (so a
broken file gives one clear line instead of urdfdom's stderr) and handed to Pinocchio. An
example-robot-data name is resolved to the URDF file its loader reads (its Python loaders are
not used: ``panda_collision``'s halves its capsules). Then, in this order:

* continuous joints become revolute joints limited to +-2 pi, so that q is one angle per joint
  and ``q + dq`` stays a configuration (``nq == nv``);
* ``locked_joints`` are removed with ``pin.buildReducedModel``, from the kinematic model and the
  geometry models together, fixed at the given values (default: 0 clamped into the limits);
* every cylinder becomes the capsule of the same radius and length (URDF has no capsule), and a
  sphere contained in a capsule of the same link is dropped (URDFs write a capsule as a cylinder
  and two end spheres);
* meshes become their convex hulls (``meshes="convex"``, the default: a distance query on a
  hull costs far less than one on the raw triangles, benchmarks/obstacle_queries.py), or stay
  raw (``meshes="raw"``);
* the link pairs checked for self-collision come from an SRDF (given, beside the URDF, or
  example-robot-data's) or are generated (:mod:`redundancy.model.self_collision`).

A cylinder of radius 0 is then a segment, the thesis' model of a link.
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from ..errors import ModelError
from .robot import MESH_MODES, RobotModel
from .self_collision import (
    DEFAULT_SAMPLES,
    DEFAULT_SEED,
    adjacent_pairs,
    disabled_pairs,
    geometry_links,
    resolve_self_pairs,
)

__all__ = ["load_robot", "robot_from_models", "generate_srdf", "CONTINUOUS_LIMIT"]

#: Limits given to a continuous joint once loaded as a revolute one (rad).
CONTINUOUS_LIMIT = 2.0 * np.pi


def load_robot(
    *,
    urdf: Path | None = None,
    example_robot_data: str | None = None,
    urdf_text: str | None = None,
    package_dirs: Sequence[Path] = (),
    end_effector: str,
    task: Sequence[str],
    locked_joints: Sequence[str] | Mapping[str, float] = (),
    meshes: str = "convex",
    limits: Mapping[str, Sequence[float]] | None = None,
    srdf: Path | str | None = "auto",
    self_collision: bool = True,
) -> RobotModel:
    """Load a robot from a URDF file, a URDF text or an example-robot-data name (exactly one).

    ``locked_joints``: names (fixed at 0 clamped into their limits) or names -> values (rad or
    m). ``meshes``: ``"convex"`` (hulls, the default) or ``"raw"``. ``limits``: joint name ->
    (lower, upper) replacing the URDF's position limits (rad or m). ``srdf``: the SRDF whose
    disabled pairs are not checked for self-collision; ``"auto"``: the URDF's stem + ``.srdf``
    beside it, else example-robot-data's SRDF for its robots, else a generated list; None: a
    generated list (:mod:`redundancy.model.self_collision`). ``self_collision=False``: no self
    pairs. See the module docstring."""
    if meshes not in MESH_MODES:
        raise ModelError(f"must be one of {list(MESH_MODES)} (got {meshes!r})", field="robot.meshes")
    src = _load_source(urdf=urdf, example_robot_data=example_robot_data, urdf_text=urdf_text, package_dirs=package_dirs)
    model, xml, dirs = src.model, src.xml, src.dirs
    locked = _locked_values(model, locked_joints)
    reduced_model, collision = _lock(model, src.collision, locked)
    _cylinders_to_capsules(collision)
    _drop_spheres_inside_capsules(collision)
    if meshes == "convex":
        _meshes_to_convex_hulls(collision)
    if limits:
        _set_limits(reduced_model, limits)
    where, pairs = resolve_self_pairs(
        (model, src.collision),
        (reduced_model, collision),
        srdf=srdf,
        self_collision=self_collision,
        beside=src.beside,
        example_robot_data=src.example_srdf,
    )

    def visual() -> pin.GeometryModel | None:
        try:
            geometry = pin.buildGeomFromUrdfString(model, xml, pin.VISUAL, package_dirs=dirs)
        except (ValueError, RuntimeError):
            return None
        return _lock(model, geometry, locked)[1]

    return RobotModel(
        name=src.name,
        model=reduced_model,
        collision_model=collision,
        end_effector=end_effector,
        task=tuple(task),
        source=src.source,
        locked_joints=locked,
        meshes=meshes,
        visual_loader=visual,
        srdf=where,
        self_pairs_source=pairs,
    )


@dataclass(frozen=True, eq=False)
class _Source:
    """A URDF read and built: the Pinocchio model and collision geometry before any change."""

    name: str
    source: str
    xml: str
    dirs: list[str]
    model: pin.Model
    collision: pin.GeometryModel
    robot_name: str  #: the URDF's <robot name>
    beside: Path | None  #: the URDF's stem + .srdf, for a file
    example_srdf: Path | None  #: example-robot-data's SRDF of the robot, if it names one


def _load_source(*, urdf, example_robot_data, urdf_text, package_dirs) -> _Source:
    """Read and build exactly one of a URDF file, text or example-robot-data name."""
    from lxml import etree

    if sum(x is not None for x in (urdf, example_robot_data, urdf_text)) != 1:
        raise ModelError("give exactly one of robot.urdf and robot.example_robot_data", field="robot")
    text, beside, example_srdf = None, None, None
    if urdf_text is not None:
        text = urdf_text.encode()
        path, dirs, source = Path("<URDF text>"), [Path(p) for p in package_dirs], "URDF text"
        name = None
    elif urdf is not None:
        path, dirs = Path(urdf), [Path(p) for p in package_dirs]
        if not path.is_file():
            raise ModelError(f"URDF file not found: {path}", field="robot.urdf")
        name, source, beside = path.stem, str(path), path.with_suffix(".srdf")
    else:
        path, dirs, example_srdf = _example_robot_data_urdf(str(example_robot_data))
        name, source = str(example_robot_data), f"example-robot-data {example_robot_data!r}"
    xml = _read_urdf(path, validate=example_robot_data is None, text=text)
    robot_name = etree.fromstring(xml.encode()).get("name") or "robot"
    if text is None:
        dirs = [*dirs, path.parent]  # relative mesh paths resolve from the URDF's folder
    dirs = [str(p) for p in dirs]
    try:
        model = pin.buildModelFromXML(xml)
        collision = pin.buildGeomFromUrdfString(model, xml, pin.COLLISION, package_dirs=dirs)
    except (ValueError, RuntimeError) as exc:
        raise ModelError(f"cannot load URDF {path}: {exc}", field="robot.urdf") from None
    return _Source(name or robot_name, source, xml, dirs, model, collision, robot_name, beside, example_srdf)


def generate_srdf(
    *,
    urdf: Path | None = None,
    example_robot_data: str | None = None,
    package_dirs: Sequence[Path] = (),
    samples: int = DEFAULT_SAMPLES,
    seed: int = DEFAULT_SEED,
) -> tuple[str, list[str], list[tuple[str, str, str]]]:
    """(the URDF's robot name, its links with collision geometry, its disabled pairs (link1,
    link2, reason)) by MoveIt's method
    (:func:`redundancy.model.self_collision.disabled_pairs`), on the geometry as
    :func:`load_robot` makes it (capsules, convex hulls), no joint locked."""
    src = _load_source(urdf=urdf, example_robot_data=example_robot_data, urdf_text=None, package_dirs=package_dirs)
    collision = src.collision
    _cylinders_to_capsules(collision)
    _drop_spheres_inside_capsules(collision)
    _meshes_to_convex_hulls(collision)
    adjacent = adjacent_pairs(src.model, collision)
    disabled = disabled_pairs(src.model, collision, adjacent=adjacent, samples=samples, seed=seed)
    return src.robot_name, geometry_links(src.model, collision), disabled


def _read_urdf(path: Path, *, validate: bool, text: bytes | None = None) -> str:
    """The URDF text, read and parsed once, with every continuous joint made revolute within
    +-CONTINUOUS_LIMIT (its own limits, if any, are ignored as ROS ignores them for continuous
    joints). With ``validate``, the file is checked first: XML, a <robot> root, collision
    geometry of a known kind, and yourdfpy's validation of the same text."""
    from lxml import etree

    try:
        text = path.read_bytes() if text is None else text
        root = etree.fromstring(text)
    except etree.XMLSyntaxError as exc:
        raise ModelError(f"{path} is not valid XML: {exc}", field="robot.urdf") from None
    except OSError as exc:
        raise ModelError(f"cannot read {path}: {exc.strerror or exc}", field="robot.urdf") from None
    if validate:
        _validate(path, root, text)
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


def _validate(path: Path, root, text: bytes) -> None:
    import yourdfpy

    if root.tag != "robot":
        raise ModelError(f"{path}: root element is <{root.tag}>, expected <robot>", field="robot.urdf")
    for link in root.iter("link"):
        for element in link.findall("collision"):
            geometry = element.find("geometry")
            kinds = [c.tag for c in geometry] if geometry is not None else []
            if not any(k in ("box", "cylinder", "sphere", "mesh") for k in kinds):
                raise ModelError(
                    f"{path}: link {link.get('name')!r} has a <collision> without a box, cylinder, "
                    f"sphere or mesh geometry (found {kinds or 'none'})",
                    field="robot.urdf",
                )
    try:
        robot = yourdfpy.URDF.load(
            io.BytesIO(text),
            build_scene_graph=False,
            load_meshes=False,
            build_collision_scene_graph=False,
            load_collision_meshes=False,
        )
    except Exception as exc:  # yourdfpy raises several types for malformed files
        raise ModelError(f"{path} is not a valid URDF: {exc}", field="robot.urdf") from None
    if not robot.validate():
        raise ModelError(f"{path} is not a valid URDF: {robot.errors[0]}", field="robot.urdf")


def _example_robot_data_urdf(name: str) -> tuple[Path, list[Path], Path | None]:
    """The URDF file example-robot-data's loader ``name`` reads, its package folder and the
    SRDF file the loader names (None if it names none)."""
    from example_robot_data import robots_loader

    loader = robots_loader.ROBOTS.get(name)
    if loader is None:
        known = ", ".join(sorted(robots_loader.ROBOTS))
        raise ModelError(f"unknown example-robot-data robot {name!r}; known: {known}", field="robot.example_robot_data")
    if not loader.urdf_filename:
        raise ModelError(f"example-robot-data robot {name!r} has no URDF (SDF only)", field="robot.example_robot_data")
    relative = Path(loader.path) / loader.urdf_subpath / loader.urdf_filename
    root = Path(robots_loader.getModelPath(str(relative)))
    srdf = None
    if getattr(loader, "srdf_filename", ""):
        srdf = (root / loader.path / loader.srdf_subpath / loader.srdf_filename).resolve()
    return (root / relative).resolve(), [(root / ".." / "..").resolve()], srdf


def _set_limits(model: pin.Model, limits: Mapping[str, Sequence[float]], *, field: str = "robot.limits") -> None:
    """Replace the position limits (rad or m) of the named joints."""
    names = [model.names[j] for j in range(1, model.njoints) if model.nqs[j] > 0]
    for name, (lower, upper) in limits.items():
        if name not in names:
            raise ModelError(f"unknown joint {name!r}; joints: {', '.join(names)}", field=f"{field}.{name}")
        if not lower < upper:
            raise ModelError(f"lower limit {lower:g} must be below upper limit {upper:g}", field=f"{field}.{name}")
        i = model.idx_qs[model.getJointId(name)]
        model.lowerPositionLimit[i] = lower
        model.upperPositionLimit[i] = upper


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
            raise ModelError(
                f"joint {name!r} has {model.nqs[j]} coordinates; only 1-DOF joints can be locked at a value", field=key
            )
        low = float(model.lowerPositionLimit[model.idx_qs[j]])
        high = float(model.upperPositionLimit[model.idx_qs[j]])
        if value is None:
            value = min(max(0.0, low), high)
        elif not low - 1e-12 <= value <= high + 1e-12:
            raise ModelError(f"{value:.6g} is outside the limits [{low:.6g}, {high:.6g}] of {name!r}", field=key)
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


def robot_from_models(
    model: pin.Model,
    collision_model: pin.GeometryModel,
    *,
    end_effector: str,
    task: Sequence[str],
    locked_joints: Sequence[str] | Mapping[str, float] = (),
    meshes: str = "convex",
    limits: Mapping[str, Sequence[float]] | None = None,
    name: str | None = None,
    srdf: Path | str | None = "auto",
    self_collision: bool = True,
) -> RobotModel:
    """A robot from a Pinocchio model and its collision geometry, as a planner holds them (copied,
    never changed): ``locked_joints``, ``meshes``, ``limits``, ``srdf`` and ``self_collision``
    as :func:`load_robot` (``"auto"`` finds no file here: the self pairs are generated); the
    geometry is used as given otherwise (no cylinder is turned into a capsule). Every joint
    must have one coordinate per velocity (``nq == nv``: load continuous joints from the URDF)."""
    if not isinstance(model, pin.Model) or not isinstance(collision_model, pin.GeometryModel):
        raise ModelError(
            f"expected (pin.Model, pin.GeometryModel), got ({type(model).__name__}, {type(collision_model).__name__})",
            field="robot",
        )
    if meshes not in MESH_MODES:
        raise ModelError(f"must be one of {list(MESH_MODES)} (got {meshes!r})", field="robot.meshes")
    if model.nq != model.nv:
        odd = [model.names[j] for j in range(1, model.njoints) if model.nqs[j] != model.nvs[j]]
        raise ModelError(
            f"joints {', '.join(odd)} have nq != nv (continuous or free joints): load the "
            "robot from its URDF, which makes continuous joints revolute",
            field="robot",
        )
    model, full = pin.Model(model), collision_model.copy()
    locked = _locked_values(model, locked_joints)
    reduced_model, collision = _lock(model, full, locked)
    if meshes == "convex":
        _meshes_to_convex_hulls(collision)
    if limits:
        _set_limits(reduced_model, limits)
    where, pairs = resolve_self_pairs(
        (model, full), (reduced_model, collision), srdf=srdf, self_collision=self_collision
    )
    return RobotModel(
        name=name or model.name or "robot",
        model=reduced_model,
        collision_model=collision,
        end_effector=end_effector,
        task=tuple(task),
        source="pin.Model",
        locked_joints=locked,
        meshes=meshes,
        srdf=where,
        self_pairs_source=pairs,
    )
