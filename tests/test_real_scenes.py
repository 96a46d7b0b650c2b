"""The real-style scenes of configs/, whose obstacles come from files in configs/scenes/ (made by
configs/scenes/make_scene_files.py): a shelf mesh (panda_table_shelf), a cell URDF
(kinova_bin), a point cloud (panda_point_cloud). Each claim of their header comments: least
norm collides; the global scheme with only a clearance target passes every check. And each is
drawn whole in the offline meshcat page."""

from __future__ import annotations

import base64
import dataclasses
import re

import numpy as np
import pytest
import umsgpack

import redundancy
from redundancy.io.build import builtin_configs
from redundancy.model.build import obstacle
from redundancy.model.proximity import Proximity
from redundancy.solver.checks import check_motion
from redundancy.viz import static_page

pytestmark = pytest.mark.slow  # each scene solved, and its page decoded

SCENES = ["panda_table_shelf", "kinova_bin", "panda_point_cloud"]
TARGET = 0.02  # the scenes' clearance target


@pytest.fixture(scope="module")
def solved():
    cache = {}

    def get(name, scheme=None):
        if (name, scheme) not in cache:
            problem = redundancy.load(name)
            cache[name, scheme] = (problem, redundancy.solve(problem, scheme=scheme))
        return cache[name, scheme]

    return get


def assert_least_norm_collides_and_the_global_scheme_passes(solved, name, *, least_norm_below):
    problem, ln = solved(name, "least-norm")
    _, gc = solved(name)
    assert problem.settings.clearance_target == TARGET
    assert not ln.verdict.passed and ln.verdict["clearance"].value < least_norm_below
    assert ln.verdict.status().code == redundancy.ExitCode.COLLISION
    assert gc.verdict.passed, gc.verdict
    assert gc.verdict["clearance"].value >= TARGET
    for check in ("speed", "acceleration", "step", "joint_limits", "self_clearance"):
        assert gc.verdict[check].bound is not None and gc.verdict[check].passed, check
    print(
        f"{name}: least norm {ln.min_clearance:.4f} m, global scheme {gc.min_clearance:.4f} m, {gc.wall_time_s:.1f} s"
    )
    return problem, ln, gc


def test_panda_table_shelf(solved):
    """The shelf is a concave mesh: decomposed into pieces, the global scheme passes where
    least norm runs link 7 into the top board; its motion clears the raw triangles as well; as
    the convex hull the shelf fills the compartment the path ends in, and every motion collides."""
    problem, ln, gc = assert_least_norm_collides_and_the_global_scheme_passes(
        solved, "panda_table_shelf", least_norm_below=-0.03
    )
    shelf = next(ob for ob in problem.obstacles if ob.name == "shelf")
    assert shelf.shape == "mesh" and shelf.sizes["mode"] == "decomposed" and len(shelf.pieces) > 5
    assert ln.verdict["clearance"].where["pair"].startswith("panda_link7")
    # the decomposition is read from its cache beside the file, shipped with it
    assert (builtin_configs()["panda_table_shelf"].parent / "scenes" / "shelf.obj.coacd.npz").is_file()
    # the same motion against the mesh's raw triangles (its surface itself)
    raw = obstacle("mesh", name="shelf", file=shelf.sizes["file"], mode="raw", center=shelf.center)
    others = [ob for ob in problem.obstacles if ob.name != "shelf"]
    assert check_motion(with_obstacles(problem, *others, raw), gc.trajectory.q)["clearance"].value >= TARGET
    hull = obstacle("mesh", name="shelf", file=shelf.sizes["file"], mode="convex", center=shelf.center)
    for motion in (ln, gc):
        assert check_motion(with_obstacles(problem, *others, hull), motion.trajectory.q)["clearance"].value < -0.1


def with_obstacles(problem, *obstacles):
    return dataclasses.replace(problem, obstacles=obstacles, proximity=Proximity(problem.robot, obstacles))


def test_kinova_bin(solved):
    """The cell URDF's fixed links are the obstacles, named by link; least norm lowers the
    wrist onto the bin's near wall, the global scheme passes over it."""
    problem, ln, gc = assert_least_norm_collides_and_the_global_scheme_passes(
        solved, "kinova_bin", least_norm_below=-0.02
    )
    assert {ob.name for ob in problem.obstacles} == {
        "table",
        "bin_floor",
        "bin_wall_near",
        "bin_wall_far",
        "bin_wall_left",
        "bin_wall_right",
    }
    assert all(ob.shape == "box" and not ob.moving for ob in problem.obstacles)
    assert ln.verdict["clearance"].where["pair"].endswith("bin_wall_near")
    assert ln.clearance_by_obstacle()["bin_floor"].min() > TARGET  # the hand stays above the floor


def test_panda_point_cloud(solved):
    """Least norm swings the arm through the post (well inside the solid cylinder the points
    are sampled on; the octree of its surface reads less); the global scheme clears its cells."""
    problem, ln, gc = assert_least_norm_collides_and_the_global_scheme_passes(
        solved, "panda_point_cloud", least_norm_below=-0.01
    )
    post = problem.obstacles[0]
    assert post.shape == "points" and post.sizes["resolution"] == 0.03 and post.sizes["points"] == 2000
    assert cylinder_clearance(problem, ln.trajectory.q, post.center) < -0.05
    assert cylinder_clearance(problem, gc.trajectory.q, post.center) > TARGET


def cylinder_clearance(problem, q, base, *, radius=0.05, height=0.8) -> float:
    """Smallest distance between the robot's capsules and the solid upright cylinder standing at
    ``base`` (m; negative: into it), through the capsules' and the cylinder's axes (the side's
    distance: the capsules pass beside the cylinder, not over its top)."""
    import coal
    import pinocchio as pin

    robot = problem.robot
    data, geometry = robot.model.createData(), pin.GeometryData(robot.collision_model)
    low, high = np.asarray(base, float), np.asarray(base, float) + [0.0, 0.0, height]
    s = np.linspace(0.0, 1.0, 64)[:, None]
    worst = np.inf
    for row in q:
        pin.forwardKinematics(robot.model, data, row)
        pin.updateGeometryPlacements(robot.model, data, robot.collision_model, geometry)
        for k, geom in enumerate(robot.collision_model.geometryObjects):
            capsule = geom.geometry
            assert isinstance(capsule, coal.Capsule)
            a = geometry.oMg[k].act(np.array([0.0, 0.0, -capsule.halfLength]))
            b = geometry.oMg[k].act(np.array([0.0, 0.0, capsule.halfLength]))
            points = a + s * (b - a)
            t = np.clip((points[:, 2] - low[2]) / height, 0.0, 1.0)[:, None]
            axis = low + t * (high - low)
            worst = min(worst, float(np.min(np.linalg.norm(points - axis, axis=1))) - capsule.radius - radius)
    return worst


_COMMAND = re.compile(r'redundancyCommand\("([A-Za-z0-9+/=]*)"\)')


@pytest.mark.parametrize("name", SCENES)
def test_the_offline_page_draws_every_file_obstacle(solved, name):
    """The page of ``redundancy run --html`` sets a geometry on every obstacle of the scene, one
    per convex piece of a decomposed mesh, the octree's occupied cells, each cell URDF box."""
    problem, ln = solved(name, "least-norm")
    page = static_page.page_html(ln, geometry="collision", playback_s=1.0)
    drawn = {}
    for encoded in _COMMAND.findall(page):
        command = umsgpack.unpackb(base64.b64decode(encoded))
        if command["type"] == "set_object" and "/redundancy/obstacles/" in command["path"]:
            drawn[command["path"].split("/redundancy/obstacles/", 1)[1]] = command["object"]["geometries"][0]
    for ob in problem.obstacles:
        nodes = (
            [f"{ob.name}/zone"] if len(ob.pieces) == 1 else [f"{ob.name}/piece{k}/zone" for k in range(len(ob.pieces))]
        )
        for node in nodes:
            assert node in drawn, (node, sorted(drawn))
            kind = {"box": "BoxGeometry"}.get(ob.shape, "BufferGeometry")
            assert drawn[node]["type"] == kind, (node, drawn[node]["type"])
        if ob.shape == "points":  # every occupied cell: 8 corners of 3 float32 (4 bytes) each
            cells = len(ob.geometry.toBoxes())
            assert len(drawn[nodes[0]]["data"]["attributes"]["position"]["array"].data) == 4 * 3 * 8 * cells
