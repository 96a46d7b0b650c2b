"""Obstacles from files (redundancy.model.obstacle_files): meshes as hulls, convex decompositions
and raw triangles, point clouds as octrees, a cell URDF's fixed geometry; their distances against
brute force, their gradients and pair derivatives against finite differences, their errors as
one line, a solve around one, and their drawing. Real coal, trimesh and CoACD; the mesh files
are made here."""

from __future__ import annotations

import json

import coal
import numpy as np
import pinocchio as pin
import pytest
import trimesh
import yaml

import redundancy
from redundancy.cli import main
from redundancy.errors import ConfigError
from redundancy.io.build import load
from redundancy.kinematics.derivatives import KinematicDerivatives, pair_derivatives
from redundancy.model.build import world_obstacles
from redundancy.model.obstacle_files import decomposition, read_mesh
from redundancy.model.proximity import Proximity
from redundancy.model.urdf import load_robot
from redundancy.viz import figures, static_page
from redundancy.viz.meshcat_scene import MeshcatScene

from helpers import state_of

READY = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]
PROBE_RADIUS = 0.02
#: a probe: a sphere moved by three prismatic joints, q its centre (world, m)
PROBE_URDF = f"""<robot name="probe"><link name="base"/><link name="lx"/><link name="ly"/>
<link name="tip"><collision><geometry><sphere radius="{PROBE_RADIUS}"/></geometry></collision></link>
<joint name="px" type="prismatic"><parent link="base"/><child link="lx"/><axis xyz="1 0 0"/>
<limit lower="-5" upper="5" effort="1" velocity="1"/></joint>
<joint name="py" type="prismatic"><parent link="lx"/><child link="ly"/><axis xyz="0 1 0"/>
<limit lower="-5" upper="5" effort="1" velocity="1"/></joint>
<joint name="pz" type="prismatic"><parent link="ly"/><child link="tip"/><axis xyz="0 0 1"/>
<limit lower="-5" upper="5" effort="1" velocity="1"/></joint></robot>"""


def l_prism() -> trimesh.Trimesh:
    """A non-convex L: the polygon (0,0) (0.3,0) (0.3,0.1) (0.1,0.1) (0.1,0.3) (0,0.3) from
    z = 0 to 0.1 (m), its notch around (0.2, 0.2)."""
    outline = np.array([[0, 0], [0.3, 0], [0.3, 0.1], [0.1, 0.1], [0.1, 0.3], [0, 0.3]], dtype=float)
    vertices = np.vstack([np.c_[outline, np.zeros(6)], np.c_[outline, np.full(6, 0.1)]])
    fan = [[0, k, k + 1] for k in range(1, 5)]  # from the convex corner (0, 0): inside the L
    faces = [f[::-1] for f in fan] + [[i + 6 for i in f] for f in fan]
    faces += [f for k in range(6) for f in ([k, (k + 1) % 6, (k + 1) % 6 + 6], [k, (k + 1) % 6 + 6, k + 6])]
    mesh = trimesh.Trimesh(vertices, np.array(faces), process=True)
    mesh.fix_normals()
    assert mesh.is_watertight and mesh.volume == pytest.approx(0.005)
    return mesh


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """Mesh and point files: a unit box (STL), the L (OBJ), an icosphere (STL), a cloud (.npy, .ply)."""
    root = tmp_path_factory.mktemp("obstacle_files")
    trimesh.creation.box([1.0, 1.0, 1.0]).export(root / "unit_box.stl")
    l_prism().export(root / "l.obj")
    trimesh.creation.icosphere(subdivisions=2, radius=0.06).export(root / "ball.stl")
    cloud = np.random.default_rng(3).uniform([-0.05, -0.1, -0.03], [0.05, 0.1, 0.03], (400, 3))
    np.save(root / "cloud.npy", cloud)
    trimesh.PointCloud(cloud).export(root / "cloud.ply")
    return root


@pytest.fixture(scope="module")
def probe():
    robot = load_robot(urdf_text=PROBE_URDF, end_effector="tip", task=["x", "y", "z"], srdf=None)
    return robot


@pytest.fixture(scope="module")
def panda():
    return load_robot(
        example_robot_data="panda_collision", end_effector="panda_hand_tcp", task=["x", "y", "z"], locked_joints=FINGERS
    )


def probe_snapshots(probe, obstacles, positions):
    """The probe's pairs at each position: (clearance (M, O), snapshots)."""
    prox = Proximity(probe, obstacles, self_pairs=())
    snaps = []
    for p in positions:
        state_of(probe).update(np.asarray(p, dtype=float))
        snaps.append(prox.compute(state_of(prox.robot), 0.0))
    return np.array([s.clearance for s in snaps]), snaps


def point_triangle_distances(points, triangles):
    """(M,) exact distance from each point to the nearest of the triangles (T, 3, 3), brute force."""
    a, b, c = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    n = np.cross(b - a, c - a)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    out = []
    for p in points:
        height = ((p - a) * n).sum(axis=1)
        foot = p - height[:, None] * n
        inside = np.ones(len(a), dtype=bool)
        edges = []
        for u, v in ((a, b), (b, c), (c, a)):
            inside &= (np.cross(v - u, foot - u) * n).sum(axis=1) >= 0
            s = np.clip(((p - u) * (v - u)).sum(axis=1) / ((v - u) ** 2).sum(axis=1), 0.0, 1.0)
            edges.append(np.linalg.norm(p - (u + s[:, None] * (v - u)), axis=1))
        out.append(np.where(inside, np.abs(height), np.min(edges, axis=0)).min())
    return np.array(out)


def box_signed_distance(points, center, rotation, size):
    """Signed distance from points to a box (full edges ``size``), analytic."""
    local = np.abs((points - center) @ rotation) - 0.5 * np.asarray(size)
    outside = np.linalg.norm(np.maximum(local, 0.0), axis=1)
    return outside + np.minimum(local.max(axis=1), 0.0)


def samples(n, low, high, seed):
    return np.random.default_rng(seed).uniform(low, high, (n, 3))


# --- distances --------------------------------------------------------------------------------
def test_a_box_mesh_as_its_hull_is_the_box_scaled_turned_and_placed(files, probe):
    """mode convex of a unit box with scale (0.2, 0.3, 0.1): the analytic box distance, outside
    and in penetration; the witness point on the probe and the obstacle's on the box."""
    rotation, center, size = pin.rpy.rpyToMatrix(0.3, -0.2, 0.7), np.array([0.4, -0.1, 0.3]), [0.2, 0.3, 0.1]
    mesh = redundancy.obstacle(
        "mesh", name="crate", file=files / "unit_box.stl", scale=size, center=center, rotation=rotation
    )
    assert mesh.shape == "mesh" and isinstance(mesh.geometry, coal.Convex) and len(mesh.pieces) == 1
    positions = samples(150, center - 0.35, center + 0.35, seed=1)
    clearance, snaps = probe_snapshots(probe, [mesh], positions)
    truth = box_signed_distance(positions, center, rotation, size) - PROBE_RADIUS
    np.testing.assert_allclose(clearance[:, 0], truth, atol=1e-6)
    assert (truth < 0).sum() >= 3 and (truth > 0).sum() >= 100  # both sides were probed
    for p, s in zip(positions, snaps):
        assert np.linalg.norm(s.witness[0] - p) == pytest.approx(PROBE_RADIUS, abs=1e-6)
        assert box_signed_distance(s.obstacle_witness[:1], center, rotation, size)[0] == pytest.approx(0, abs=1e-6)


@pytest.mark.parametrize("suffix", ["obj", "dae", "ply"])
def test_every_mesh_format_gives_the_same_obstacle(files, probe, suffix):
    """The unit box as OBJ, DAE (trimesh through pycollada) and PLY: the STL's distances."""
    trimesh.creation.box([1.0, 1.0, 1.0]).export(files / f"unit_box.{suffix}")
    positions = samples(30, -0.6, 0.6, seed=13)
    given = [redundancy.obstacle("mesh", name=s, file=files / f"unit_box.{s}", scale=0.5) for s in ("stl", suffix)]
    clearance, _ = probe_snapshots(probe, given, positions)
    np.testing.assert_allclose(clearance[:, 1], clearance[:, 0], atol=1e-9)
    np.testing.assert_allclose(
        clearance[:, 0], box_signed_distance(positions, 0, np.eye(3), [0.5] * 3) - PROBE_RADIUS, atol=1e-6
    )


def test_a_moving_decomposed_mesh_moves_every_piece(files, probe):
    """A decomposed mesh with a motion is queried at c(t) with all its pieces (as a static one
    placed there), in the proximity and in dp's clearance."""
    from redundancy.model.obstacles import LinearMotion
    from redundancy.schemes.dp.oracle import node_clearance

    motion = LinearMotion(np.array([0.1, -0.2, 0.05]))
    moving = redundancy.obstacle("mesh", name="ell", file=files / "l.obj", mode="decomposed", motion=motion)
    positions = samples(20, [-0.1, -0.3, -0.1], [0.5, 0.4, 0.3], seed=17)
    for t in (0.0, 0.8):
        static = redundancy.obstacle(
            "mesh", name="ell", file=files / "l.obj", mode="decomposed", center=motion.offset(t)
        )
        prox_moving, prox_static = Proximity(probe, [moving], self_pairs=()), Proximity(probe, [static], self_pairs=())
        for p in positions:
            a = prox_moving.compute(state_of(probe).update(p), t).clearance
            b = prox_static.compute(state_of(probe).update(p), 0.0).clearance
            np.testing.assert_allclose(a, b, atol=1e-12)
    problem = redundancy.problem(
        robot=probe,
        q0=[0.0, -0.5, 0.0],
        path=[[0.0, -0.5, 0.0], [0.0, -0.6, 0.0]],
        dt=1.0,
        obstacles=[moving],
        motion_limits="off",
    )
    far = node_clearance(problem, np.array([0.0, -0.5, 0.0]), 0.0)
    for t in (0.0, 2.0):  # at t = 2 the L has moved 0.4 towards -y: dp sees it closer
        proximity = Proximity(probe, [moving], self_pairs=())
        truth = proximity.compute(state_of(probe).update(np.array([0.0, -0.5, 0.0])), t).clearance.min()
        assert node_clearance(problem, np.array([0.0, -0.5, 0.0]), t) == pytest.approx(truth, abs=1e-9)
    assert node_clearance(problem, np.array([0.0, -0.5, 0.0]), 2.0) < far - 0.1


def test_raw_triangles_give_the_distance_to_the_surface(files, probe):
    """mode raw of the non-convex L: the exact distance to its triangles (brute force), also in
    its notch, where its convex hull reads penetration."""
    raw = redundancy.obstacle("mesh", name="l", file=files / "l.obj", mode="raw")
    hull = redundancy.obstacle("mesh", name="hull", file=files / "l.obj")
    assert isinstance(raw.geometry, coal.BVHModelBase)
    mesh = l_prism()
    positions = np.vstack(
        [samples(120, [-0.15, -0.15, -0.1], [0.45, 0.45, 0.2], seed=2), [[0.17, 0.17, 0.05], [0.13, 0.22, 0.05]]]
    )  # in the notch, inside the hull
    brute = point_triangle_distances(positions, mesh.triangles) - PROBE_RADIUS
    keep = brute > 0.002  # outside contact
    inside_solid = mesh.contains(positions)
    keep &= ~inside_solid  # raw reads the distance to the surface from inside too: not compared here
    clearance, _ = probe_snapshots(probe, [raw, hull], positions)
    np.testing.assert_allclose(clearance[keep, 0], brute[keep], atol=1e-6)
    assert keep.sum() >= 60
    notch = slice(-2, None)
    np.testing.assert_allclose(clearance[notch, 0], [0.05, 0.01], atol=1e-6)
    assert np.all(clearance[notch, 1] < -0.05)


def test_the_hull_of_a_non_convex_mesh_is_its_convex_hull(files, probe):
    """mode convex of the L against brute force over the triangles of trimesh's convex hull."""
    hull_mesh = l_prism().convex_hull
    obstacle = redundancy.obstacle(
        "mesh", name="hull", file=files / "l.obj", center=[0.1, 0.0, 0.2], rotation=pin.rpy.rpyToMatrix(0.0, 0.0, 0.5)
    )
    positions = samples(100, [-0.3, -0.3, -0.1], [0.6, 0.6, 0.5], seed=5)
    local = (positions - [0.1, 0.0, 0.2]) @ pin.rpy.rpyToMatrix(0.0, 0.0, 0.5)
    outside = ~hull_mesh.contains(local)
    brute = point_triangle_distances(local, hull_mesh.triangles) - PROBE_RADIUS
    clearance, _ = probe_snapshots(probe, [obstacle], positions)
    np.testing.assert_allclose(clearance[outside, 0], brute[outside], atol=1e-6)
    assert outside.sum() >= 60


def test_the_decomposition_lies_between_the_hull_and_the_mesh_and_is_near_the_mesh(files, probe, tmp_path):
    """mode decomposed of the L: one obstacle of convex pieces whose distance, outside the L, is
    at least the hull's and at most the surface's, within 5 mm of the surface's (CoACD's
    concavity 0.05 of the L's 0.3 m); in the notch it is clear, as the surface is; a pair's
    clearance is that of its nearest piece."""
    path = tmp_path / "l.obj"
    path.write_bytes((files / "l.obj").read_bytes())
    dec = redundancy.obstacle("mesh", name="dec", file=path, decompose=True)
    hull = redundancy.obstacle("mesh", name="hull", file=path)
    raw = redundancy.obstacle("mesh", name="raw", file=path, mode="raw")
    assert dec.sizes["mode"] == "decomposed" and len(dec.pieces) >= 2
    assert all(isinstance(p, coal.Convex) for p in dec.pieces)
    mesh = l_prism()
    positions = np.vstack(
        [
            samples(100, [-0.15, -0.15, -0.1], [0.45, 0.45, 0.2], seed=7),
            [[0.2, 0.2, 0.05], [0.16, 0.24, 0.05], [0.25, 0.15, 0.05]],
        ]
    )
    clear = point_triangle_distances(positions, mesh.triangles) > PROBE_RADIUS + 0.002  # no contact
    positions = positions[clear & ~mesh.contains(positions)]
    clearance, snaps = probe_snapshots(probe, [dec, hull, raw], positions)
    d_dec, d_hull, d_raw = clearance.T
    # CoACD's pieces are hulls of a remeshed copy in single precision: within 1e-5 of the L
    assert np.all(d_hull <= d_dec + 1e-6) and np.all(d_dec <= d_raw + 1e-5)
    np.testing.assert_allclose(d_dec, d_raw, atol=0.005)
    assert len(positions) >= 60
    assert np.all(d_dec[-3:] > 0.02) and np.all(d_hull[-3:] < d_dec[-3:] - 0.02)
    prox = Proximity(probe, [dec], self_pairs=())
    ids = prox.obstacle_geometry_ids[0]
    assert len(ids) == len(dec.pieces)
    request = coal.DistanceRequest()
    for p, snap in zip(positions[:20], snaps[:20]):
        each = []
        for piece in dec.pieces:
            result = coal.DistanceResult()
            each.append(
                coal.distance(
                    coal.Sphere(PROBE_RADIUS),
                    coal.Transform3s(np.eye(3), p),
                    piece,
                    coal.Transform3s(),
                    request,
                    result,
                )
            )
        assert snap.clearance[0] == pytest.approx(min(each), abs=1e-7)
        assert prox.compute(state_of(probe).update(p), 0.0).other_geometry[0] == ids[int(np.argmin(each))]


def test_the_decomposition_is_cached_beside_the_file_keyed_by_its_content(files, tmp_path):
    """<file>.coacd.npz holds the pieces: a cache whose key matches is used as it is (a stand-in
    tetrahedron comes back), a changed file is decomposed again."""
    path = tmp_path / "l.obj"
    path.write_bytes((files / "l.obj").read_bytes())
    vertices, faces = read_mesh(path)
    first = decomposition(path, vertices, faces)
    cache = tmp_path / "l.obj.coacd.npz"
    assert cache.is_file() and len(first) >= 2
    with np.load(cache) as data:
        key = str(data["key"])
    tetrahedron = (
        np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float),
        np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]),
    )
    np.savez(cache, key=np.array(key), counts=np.array([[4, 4]]), vertices=tetrahedron[0], faces=tetrahedron[1])
    again = decomposition(path, vertices, faces)
    assert len(again) == 1 and np.array_equal(again[0][0], tetrahedron[0])
    path.write_text(path.read_text() + "\n# changed\n")
    redone = decomposition(path, *read_mesh(path))
    assert len(redone) == len(first) and not np.array_equal(redone[0][0], tetrahedron[0])
    assert str(np.load(cache)["key"]) != key


@pytest.mark.parametrize("source", ["array", "cloud.npy", "cloud.ply"])
def test_an_octree_is_within_its_resolution_of_the_points(files, probe, source):
    """shape points: the distance to the octree's cells is at most the distance to the nearest
    point and at least that less a cell's diagonal; the witness point is on the probe (coal
    gives the octree's first: put back) and the normal goes from the probe to the cells."""
    cloud = np.load(files / "cloud.npy")
    resolution, center = 0.02, np.array([0.1, 0.2, -0.05])
    given = {"points": cloud} if source == "array" else {"file": files / source}
    points = redundancy.obstacle("points", name="cloud", resolution=resolution, center=center, **given)
    assert isinstance(points.geometry, coal.OcTree) and points.sizes["points"] == len(cloud)
    positions = samples(80, center - 0.25, center + 0.25, seed=11)
    clearance, snaps = probe_snapshots(probe, [points], positions)
    nearest = np.array([np.linalg.norm(cloud + center - p, axis=1).min() for p in positions]) - PROBE_RADIUS
    outside = nearest > resolution * np.sqrt(3)
    assert outside.sum() >= 40
    d = clearance[outside, 0]
    assert np.all(d <= nearest[outside] + 1e-9) and np.all(d >= nearest[outside] - resolution * np.sqrt(3) - 1e-9)
    for p, snap in zip(positions[outside], np.array(snaps, dtype=object)[outside]):
        assert np.linalg.norm(snap.witness[0] - p) == pytest.approx(PROBE_RADIUS, abs=1e-9)
        gap = snap.obstacle_witness[0] - snap.witness[0]
        assert snap.normal[0] @ gap == pytest.approx(snap.clearance[0], abs=1e-9)


# --- gradients and derivatives ----------------------------------------------------------------
def mesh_obstacles(files):
    return [
        redundancy.obstacle(
            "mesh",
            name="ball",
            file=files / "ball.stl",
            center=[0.45, 0.25, 0.55],
            rotation=pin.rpy.rpyToMatrix(0.2, 0.5, 0.1),
        ),
        redundancy.obstacle(
            "mesh",
            name="ell",
            file=files / "l.obj",
            mode="decomposed",
            center=[0.1, -0.5, 0.4],
            rotation=pin.rpy.rpyToMatrix(0.4, 0.1, 0.3),
        ),
        redundancy.obstacle(
            "mesh", name="raw", file=files / "ball.stl", mode="raw", center=[-0.35, 0.3, 0.6], scale=[1.5, 1.0, 0.8]
        ),
        redundancy.obstacle(
            "points", name="cloud", file=files / "cloud.npy", resolution=0.02, center=[0.5, -0.25, 0.25]
        ),
    ]


def configurations(robot, n, seed):
    rng = np.random.default_rng(seed)
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    return [READY + rng.uniform(-0.4, 0.4, robot.nq).clip(lo - READY, hi - READY) for _ in range(n)]


@pytest.mark.slow
def test_point_jacobians_and_clearance_gradients_on_file_obstacles(files, panda):
    """On the Panda's capsules against a hull, a decomposed mesh, a raw mesh and an octree: J_k
    is the Jacobian of the body-fixed point at x_k and d clearance / dq = -normal^T J_k."""
    links = ["panda_link4", "panda_link5", "panda_link6", "panda_link7", "panda_hand"]
    prox = Proximity(panda, mesh_obstacles(files), links=links, self_pairs=())
    h, h_clear = 1e-6, 1e-5
    checked = set()
    for q in configurations(panda, n=3, seed=4):
        snap = prox.compute(state_of(panda).update(q), 0.0)
        for i, pair in enumerate(prox.pairs):
            if snap.clearance[i] < 0.01:
                continue
            joint = int(snap.joint[i])
            local = state_of(panda).update(q).data.oMi[joint].actInv(snap.witness[i])
            fd_point, fd_clear = np.empty((3, panda.nv)), np.empty(panda.nv)
            for j, e in enumerate(np.eye(panda.nv)):
                points = [state_of(panda).update(q + s * h * e).data.oMi[joint].act(local) for s in (1, -1)]
                fd_point[:, j] = (points[0] - points[1]) / (2 * h)
                clear = [prox.compute(state_of(panda).update(q + s * h_clear * e), 0.0).clearance[i] for s in (1, -1)]
                fd_clear[j] = (clear[0] - clear[1]) / (2 * h_clear)
            np.testing.assert_allclose(snap.jacobian[i], fd_point, atol=1e-7, err_msg=pair.label)
            np.testing.assert_allclose(
                -snap.normal[i] @ snap.jacobian[i], fd_clear, rtol=1e-3, atol=5e-6, err_msg=pair.label
            )
            checked.add(pair.obstacle)
    assert checked == {"ball", "ell", "raw", "cloud"}


def central(f, q, h=1e-6):
    return np.stack([(f(q + h * e) - f(q - h * e)) / (2 * h) for e in np.eye(len(q))], axis=-1)


def test_pair_derivatives_on_file_obstacles_match_central_differences(files, panda):
    """pair_derivatives (rigid-motion differences of the query with the nearest piece) for a
    hull, a decomposed mesh and an octree: d x_k, d clearance, d n and d J_k / dq."""
    obstacles = [ob for ob in mesh_obstacles(files) if ob.name != "raw"]
    prox = Proximity(panda, obstacles, links=["panda_link5", "panda_link6", "panda_hand"], self_pairs=())
    kin = KinematicDerivatives(panda.model)
    q = configurations(panda, n=1, seed=8)[0]

    def snap(x):
        return prox.compute(state_of(panda).update(x), 0.0)

    s = snap(q)
    assert s.clearance.min() > 0.01
    S = state_of(panda).data.J.copy()
    der = pair_derivatives(prox, s, kin, S, kin.twist_derivatives(S), 0.0)
    np.testing.assert_allclose(der.clearance, central(lambda x: snap(x).clearance, q), atol=1e-6)
    np.testing.assert_allclose(der.witness, central(lambda x: snap(x).witness, q), atol=1e-6)
    np.testing.assert_allclose(der.away, central(lambda x: -snap(x).normal, q), atol=1e-5)
    np.testing.assert_allclose(der.jacobian.transpose(0, 2, 3, 1), central(lambda x: snap(x).jacobian, q), atol=1e-6)
    assert np.abs(der.witness - s.jacobian).max() > 1e-3  # the witness points slide


# --- a cell's URDF ------------------------------------------------------------------------------
CELL = """<robot name="cell"><link name="world"/>
<link name="table"><collision><origin xyz="0.5 0 0.2"/><geometry><box size="1 0.8 0.04"/></geometry></collision>
<collision><origin xyz="0.5 0.3 0.0"/><geometry><cylinder radius="0.02" length="0.4"/></geometry></collision></link>
<link name="bin"><collision><origin xyz="0 0 0.1" rpy="0 0 0.5"/>
<geometry><mesh filename="unit_box.stl" scale="0.2 0.3 0.1"/></geometry></collision></link>
<link name="lamp"><collision><geometry><sphere radius="0.05"/></geometry></collision></link>
<link name="arm"><collision><geometry><sphere radius="0.05"/></geometry></collision></link>
<joint name="j1" type="fixed"><parent link="world"/><child link="table"/><origin xyz="-0.5 0 -0.5"/></joint>
<joint name="j2" type="fixed"><parent link="table"/><child link="bin"/><origin xyz="0.3 0 0.24"/></joint>
<joint name="j3" type="fixed"><parent link="world"/><child link="lamp"/><origin xyz="0 0 1.5"/></joint>
<joint name="swing" type="revolute"><parent link="world"/><child link="arm"/><origin xyz="1 1 1"/>
<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"""


def test_a_cell_urdf_gives_a_static_obstacle_per_fixed_geometry_named_by_its_link(files):
    """Every collision geometry fixed to the world, at its URDF placement, named by its link
    (``link_k`` for several); the link moved by a joint is not one; meshes as hulls (or raw)."""
    (files / "cell.urdf").write_text(CELL)
    obstacles = {ob.name: ob for ob in world_obstacles(files / "cell.urdf")}
    assert set(obstacles) == {"table_0", "table_1", "bin", "lamp"}
    assert [obstacles[n].shape for n in ("table_0", "table_1", "bin", "lamp")] == ["box", "cylinder", "mesh", "sphere"]
    assert not any(ob.moving for ob in obstacles.values())
    np.testing.assert_allclose(obstacles["table_0"].center, [0.0, 0.0, -0.3])
    np.testing.assert_allclose(obstacles["table_0"].sizes["size"], [1.0, 0.8, 0.04])
    np.testing.assert_allclose(obstacles["table_1"].sizes["length"], 0.4)
    np.testing.assert_allclose(obstacles["lamp"].center, [0.0, 0.0, 1.5])
    bin_ = obstacles["bin"]
    assert isinstance(bin_.geometry, coal.Convex)
    np.testing.assert_allclose(bin_.center, [-0.2, 0.0, -0.16])
    np.testing.assert_allclose(bin_.rotation, pin.rpy.rpyToMatrix(0, 0, 0.5), atol=1e-12)
    point = np.array([0.3, 0.2, -0.1])  # a sphere of 1 cm at point against the bin: the analytic box
    result = coal.DistanceResult()
    d = coal.distance(
        coal.Sphere(0.01),
        coal.Transform3s(np.eye(3), point),
        bin_.geometry,
        coal.Transform3s(bin_.rotation, bin_.center),
        coal.DistanceRequest(),
        result,
    )
    assert d == pytest.approx(
        box_signed_distance(point[None], bin_.center, bin_.rotation, [0.2, 0.3, 0.1])[0] - 0.01, abs=1e-6
    )
    assert isinstance(
        {o.name: o for o in world_obstacles(files / "cell.urdf", meshes="raw")}["bin"].geometry, coal.BVHModelBase
    )


def panda_scene(obstacles, **extra):
    return {
        "robot": {
            "example_robot_data": "panda_collision",
            "locked_joints": FINGERS,
            "end_effector": "panda_hand_tcp",
            "task": ["x", "y", "z"],
            "q0": READY.tolist(),
            "collidable_links": ["panda_link5", "panda_link6", "panda_link7"],
        },
        "obstacles": obstacles,
        "limits": False,
        "path": {"type": "line", "end": [0.307, 0.4, 0.487], "segments": 40, "duration": 2.0},
        "scheme": {"name": "global-costate", "clearance_target": 0.01},
        **extra,
    }


def write(folder, data, name="scene.yaml"):
    path = folder / name
    path.write_text(yaml.safe_dump(data))
    return path


def test_a_config_world_and_file_obstacles_relative_to_it(files):
    """world: {urdf} and shape mesh / points in a config, their files relative to it; a link
    named like an obstacle of the config is an error naming world.urdf."""
    (files / "cell.urdf").write_text(CELL)
    obstacles = [
        {"name": "ball", "shape": "mesh", "file": "ball.stl", "center": [0.127, 0.321, 0.692]},
        {"name": "cloud", "shape": "points", "file": "cloud.npy", "resolution": 0.02, "center": [0.6, 0, 0.9]},
    ]
    problem = load(write(files, panda_scene(obstacles, world={"urdf": "cell.urdf"})))
    assert [ob.name for ob in problem.obstacles] == ["ball", "cloud", "table_0", "table_1", "bin", "lamp"]
    assert {p.obstacle for p in problem.proximity.pairs if p.kind == "obstacle"} >= {"ball", "bin", "cloud"}
    clash = panda_scene([{**obstacles[0], "name": "lamp"}], world={"urdf": "cell.urdf"})
    with pytest.raises(ConfigError, match="lamp") as info:
        load(write(files, clash, "clash.yaml"))
    assert info.value.field == "world.urdf"


# --- errors -----------------------------------------------------------------------------------
def bad_files(folder):
    (folder / "garbage.stl").write_text("this is not an STL file at all")
    (folder / "empty.obj").write_text("")
    (folder / "nan.obj").write_text("v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n")
    (folder / "points_only.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\n")
    np.save(folder / "flat.npy", np.zeros((10, 2)))
    np.save(folder / "nan.npy", np.full((4, 3), np.nan))
    (folder / "garbage.npy").write_bytes(b"\x93NUMPY garbage")
    (folder / "cloud.txt").write_text("0 0 0\n")
    (folder / "broken.urdf").write_text(CELL.replace("unit_box.stl", "missing.stl"))


MESH, POINTS = {"name": "m", "shape": "mesh"}, {"name": "p", "shape": "points", "resolution": 0.01}
BAD = {
    "missing mesh": ({**MESH, "file": "nowhere.stl"}, "obstacles[1].file", "nowhere.stl"),
    "garbage STL": ({**MESH, "file": "garbage.stl"}, "obstacles[1].file", "garbage.stl"),
    "empty OBJ": ({**MESH, "file": "empty.obj"}, "obstacles[1].file", "empty.obj"),
    "NaN vertex": ({**MESH, "file": "nan.obj"}, "obstacles[1].file", "nan.obj"),
    "no faces": ({**MESH, "file": "points_only.obj"}, "obstacles[1].file", "points_only.obj"),
    "missing points": ({**POINTS, "file": "nowhere.npy"}, "obstacles[1].file", "nowhere.npy"),
    "N x 2 array": ({**POINTS, "file": "flat.npy"}, "obstacles[1].file", "flat.npy"),
    "NaN points": ({**POINTS, "file": "nan.npy"}, "obstacles[1].file", "nan.npy"),
    "garbage npy": ({**POINTS, "file": "garbage.npy"}, "obstacles[1].file", "garbage.npy"),
    "unknown suffix": ({**POINTS, "file": "cloud.txt"}, "obstacles[1].file", "cloud.txt"),
    "decompose and mode": (
        {**MESH, "file": "garbage.stl", "mode": "raw", "decompose": True},
        "obstacles[1]",
        "contradicts",
    ),
    "no resolution": ({"name": "p", "shape": "points", "file": "flat.npy"}, "obstacles[1].resolution", "missing"),
    "missing world": ("world", "world.urdf", "nowhere.urdf"),
    "world mesh missing": ("broken", "world.urdf", "missing.stl"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_a_bad_file_is_one_line_naming_the_field_and_the_file(case, tmp_path, capsys):
    bad_files(tmp_path)
    obstacle, field, words = BAD[case]
    ball = {"name": "ball", "shape": "sphere", "center": [0.127, 0.321, 0.692], "radius": 0.06}
    if obstacle == "world":
        data = panda_scene([ball], world={"urdf": "nowhere.urdf"})
    elif obstacle == "broken":
        data = panda_scene([ball], world={"urdf": "broken.urdf"})
    else:
        data = panda_scene([ball, obstacle])
    config = write(tmp_path, data)
    code = main(["run", str(config), "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1 and "Traceback" not in err, err
    assert str(config) in lines[0] and field in lines[0] and words in lines[0], lines[0]
    assert not (tmp_path / "out").exists()


def test_the_api_names_the_argument_at_fault(files):
    with pytest.raises(ConfigError, match="a mesh has no radius") as info:
        redundancy.obstacle("mesh", name="m", file=files / "ball.stl", radius=0.1)
    assert info.value.field == "radius"
    with pytest.raises(ConfigError, match="needs its file") as info:
        redundancy.obstacle("mesh", name="m")
    assert info.value.field == "file"
    with pytest.raises(ConfigError, match="exactly one of points"):
        redundancy.obstacle("points", name="p", points=np.zeros((3, 3)), file=files / "cloud.npy", resolution=0.1)
    with pytest.raises(ConfigError, match="N x 3") as info:
        redundancy.obstacle("points", name="p", points=np.zeros((3, 2)), resolution=0.1)
    assert info.value.field == "points"
    with pytest.raises(ConfigError) as info:
        redundancy.obstacle("points", name="p", points=np.zeros((3, 3)), resolution=-1.0)
    assert info.value.field == "resolution"
    with pytest.raises(ConfigError) as info:
        redundancy.obstacle("mesh", name="m", file=files / "ball.stl", scale=[1.0, 0.0, 1.0])
    assert info.value.field == "scale"
    with pytest.raises(ConfigError, match="concavity goes with"):
        redundancy.obstacle("mesh", name="m", file=files / "ball.stl", concavity=0.1)
    with pytest.raises(ConfigError, match="sphere has no file"):
        redundancy.obstacle("sphere", name="s", center=[0, 0, 0], radius=0.1, file=files / "ball.stl")
    with pytest.raises(ConfigError) as info:
        world_obstacles(files / "nowhere.urdf")
    assert info.value.field == "world.urdf"


# --- solves and drawing -----------------------------------------------------------------------
@pytest.mark.slow
def test_a_panda_passes_a_mesh_obstacle_with_the_global_scheme(files, panda):
    """panda_line_sphere's ball as an icosphere mesh, mappings through redundancy.problem: the
    least-norm motion runs into it, the global scheme with only a clearance target clears it;
    both report finite clearances."""
    start = state_of(panda).update(READY).task_position()
    problem = redundancy.problem(
        robot=panda,
        q0=READY,
        path=np.linspace(start, start + [0.0, 0.4, 0.0], 41),
        dt=0.05,
        collidable_links=["panda_link5", "panda_link6", "panda_link7"],
        motion_limits="off",
        obstacles=[{"shape": "mesh", "name": "ball", "file": files / "ball.stl", "center": [0.127, 0.321, 0.692]}],
        settings=redundancy.SchemeSettings(clearance_target=0.01),
    )
    ln = redundancy.solve(problem, scheme="least-norm")
    gc = redundancy.solve(problem)
    assert np.isfinite(ln.min_clearance) and ln.min_clearance < -0.05
    assert np.isfinite(gc.min_clearance) and gc.min_clearance >= 0.01 - 1e-6
    assert gc.max_tracking_error < 1e-6
    summary = json.loads(json.dumps(gc.summary(), allow_nan=False))
    assert summary["min_clearance_by_obstacle"]["ball"] == pytest.approx(gc.min_clearance)


@pytest.mark.slow
def test_file_obstacles_are_drawn_in_meshcat_and_in_the_arm_figure(files, tmp_path):
    """A hull, a decomposed mesh (a node per piece) and an octree (its cells) in the meshcat
    scene; the arm figure draws their footprints."""
    obstacles = [
        {"name": "ball", "shape": "mesh", "file": str(files / "ball.stl"), "center": [0.127, 0.321, 0.692]},
        {
            "name": "ell",
            "shape": "mesh",
            "file": str(files / "l.obj"),
            "mode": "decomposed",
            "center": [0.3, -0.4, 0.3],
        },
        {
            "name": "cloud",
            "shape": "points",
            "file": str(files / "cloud.npy"),
            "resolution": 0.02,
            "center": [0.5, 0.3, 0.2],
        },
    ]
    data = panda_scene(obstacles)
    data["path"]["segments"] = 4
    result = redundancy.solve(load(write(tmp_path, data)), scheme="least-norm")
    vis = static_page.recording_visualizer()
    MeshcatScene(vis, result, playback_s=1.0).draw()
    tree = vis.window.tree
    import umsgpack

    def drawn(*path):
        node = tree
        for part in ("meshcat", "redundancy", "obstacles", *path):
            node = node[part]
        return umsgpack.unpackb(node.object)["object"]["geometries"][0]

    assert drawn("ball", "zone")["type"] == "BufferGeometry"
    assert {f"piece{k}" for k in range(len(result.problem.obstacles[1].pieces))} <= set(
        tree["meshcat"]["redundancy"]["obstacles"]["ell"].keys()
    )
    assert drawn("ell", "piece0", "zone")["type"] == "BufferGeometry"
    cells = len(result.problem.obstacles[2].geometry.toBoxes())
    positions = drawn("cloud", "zone")["data"]["attributes"]["position"]["array"]  # float32, packed
    assert len(positions.data) == 4 * 3 * 8 * cells
    fig = figures.arm_figure(result, tmp_path / "arm.png")
    patches = [p for p in fig.axes[0].patches if type(p).__name__ == "Polygon"]
    assert len(patches) == 2 * (1 + len(result.problem.obstacles[1].pieces) + 1)
    assert (tmp_path / "arm.png").stat().st_size > 10_000
