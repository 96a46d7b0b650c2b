"""The three views of a 3D arm (redundancy.viz.views, arm.png of a 3D robot): each shape's
silhouette against its closed form, the links where Pinocchio places them, the closest-approach
row at the path point of smallest clearance (capsule-sphere distances in closed form), the
moving obstacle drawn where it is, the figure written for scenes with a sphere, a point cloud and
a decomposed mesh, and the planar arm's figure unchanged."""

from __future__ import annotations

import dataclasses

import coal
import numpy as np
import pinocchio as pin
import pytest
import trimesh
from matplotlib.collections import PolyCollection
from PIL import Image

import redundancy
from redundancy.model.obstacles import LinearMotion, sphere
from redundancy.model.proximity import Proximity
from redundancy.viz import figures, views

from panda_scene import panda_problem

#: a drawn round outline is a 48-gon inscribed in the circle: its support falls short by this
ROUND = 1.0 - np.cos(np.pi / 48)
FRONT, SIDE, TOP = views.VIEWS
BALL = {"center": np.array([0.127, 0.321, 0.692]), "radius": 0.06, "velocity": np.array([0.0, -0.2, 0.0])}


@pytest.fixture(scope="module")
def moving_ball():
    """panda_line_sphere's Panda (capsules) and path, least norm, with its ball moving along -y at
    0.2 m/s: the closest approach (-0.111 m, link 5) comes at path point 37 of 100."""
    problem = redundancy.load("panda_line_sphere", scheme="least-norm")
    ball = (sphere("ball", BALL["center"], BALL["radius"], motion=LinearMotion(BALL["velocity"])),)
    proximity = Proximity(problem.robot, ball, links=problem.proximity.links, self_pairs=())
    return redundancy.solve(dataclasses.replace(problem, obstacles=ball, proximity=proximity))


def panels(fig) -> np.ndarray:
    return np.array(fig.axes).reshape(3, 3)


def drawn(ax, gid):
    return next(a for a in ax.get_children() if a.get_gid() == gid)


def placements(robot, q) -> list[pin.SE3]:
    """The collision geometries' world placements at q, from Pinocchio alone."""
    data, gdata = robot.model.createData(), pin.GeometryData(robot.collision_model)
    pin.forwardKinematics(robot.model, data, q)
    pin.updateGeometryPlacements(robot.model, data, robot.collision_model, gdata)
    return [pin.SE3(m) for m in gdata.oMg]


def capsule_ends(geometry, placement) -> np.ndarray:
    return np.array([placement.act(np.array([0.0, 0.0, s * geometry.halfLength])) for s in (-1.0, 1.0)])


def segment_distance(points, a, b) -> np.ndarray:
    """Distances of ``points`` (..., d) to the segment from a to b."""
    ab = b - a
    s = np.clip(((points - a) @ ab) / max(float(ab @ ab), 1e-300), 0.0, 1.0)
    return np.linalg.norm(points - (a + s[..., None] * ab), axis=-1)


def closed_form_clearance(result) -> np.ndarray:
    """(N+1,) the smallest clearance between the moving ball and any of the robot's capsules,
    |c(t) - axis segment| - r - R."""
    robot, tr = result.problem.robot, result.trajectory
    out = []
    for q, t in zip(tr.q, tr.times):
        c = BALL["center"] + BALL["velocity"] * t
        gaps = [
            segment_distance(c, *capsule_ends(g.geometry, m)) - g.geometry.radius - BALL["radius"]
            for g, m in zip(robot.collision_model.geometryObjects, placements(robot, q))
        ]
        out.append(min(gaps))
    return np.array(out)


def assert_convex_hull(polygon, points, tol=1e-12):
    """``polygon`` is the convex hull of ``points`` (2D): its vertices are points, it turns
    left at every vertex, and every point is on the inner side of every edge."""
    assert all(np.min(np.linalg.norm(points - v, axis=1)) < tol for v in polygon)
    edges = np.roll(polygon, -1, axis=0) - polygon
    turns = edges[:, 0] * np.roll(edges, -1, axis=0)[:, 1] - edges[:, 1] * np.roll(edges, -1, axis=0)[:, 0]
    assert np.all(turns > 0)
    rel = points[None, :, :] - polygon[:, None, :]
    cross = edges[:, None, 0] * rel[..., 1] - edges[:, None, 1] * rel[..., 0]
    assert cross.min() > -tol


# --- silhouettes in closed form ------------------------------------------------------------------
def test_a_box_and_a_cylinder_project_to_their_rectangles_and_circles():
    turn = pin.utils.rotate("z", np.pi / 6)
    box = pin.SE3(turn, np.array([1.0, 2.0, 3.0]))
    top = views.outline(coal.Box(0.2, 0.4, 0.6), box, TOP)
    corners = np.array([[1.0, 2.0] + turn[:2, :2] @ [sx * 0.1, sy * 0.2] for sx in (-1, 1) for sy in (-1, 1)])
    assert len(top) == 4
    np.testing.assert_allclose(np.sort(top, axis=0), np.sort(corners, axis=0), rtol=0, atol=1e-12)
    front = views.outline(coal.Box(0.2, 0.4, 0.6), box, FRONT)
    half_x = 0.1 * np.cos(np.pi / 6) + 0.2 * np.sin(np.pi / 6)
    np.testing.assert_allclose(
        [front.min(axis=0), front.max(axis=0)], [[1 - half_x, 2.7], [1 + half_x, 3.3]], rtol=0, atol=1e-12
    )
    upright = pin.SE3(np.eye(3), np.array([0.5, -0.2, 0.4]))
    cylinder = coal.Cylinder(0.1, 0.5)  # radius, full length
    top = views.outline(cylinder, upright, TOP)
    np.testing.assert_allclose(np.linalg.norm(top - [0.5, -0.2], axis=1), 0.1, rtol=0, atol=1e-12)
    for view in (FRONT, SIDE):
        side = views.outline(cylinder, upright, view)
        across = upright.translation[view.axes[0]]
        np.testing.assert_allclose(
            [side.min(axis=0), side.max(axis=0)], [[across - 0.1, 0.15], [across + 0.1, 0.65]], rtol=0, atol=1e-12
        )
        x, y = side[:, 0], side[:, 1]  # shoelace: the rectangle's area, 2 r x length
        assert 0.5 * abs(x @ np.roll(y, -1) - y @ np.roll(x, -1)) == pytest.approx(0.2 * 0.5, abs=1e-12)
    # lying along y: its front view (looking along y) is the circle
    lying = pin.SE3(pin.utils.rotate("x", np.pi / 2), np.array([0.5, -0.2, 0.4]))
    np.testing.assert_allclose(
        np.linalg.norm(views.outline(cylinder, lying, FRONT) - [0.5, 0.4], axis=1), 0.1, rtol=0, atol=1e-12
    )


def test_a_mesh_and_its_convex_piece_project_to_the_hull_of_their_vertices():
    mesh = trimesh.creation.icosphere(subdivisions=1, radius=0.1)
    mesh.vertices *= [1.0, 0.5, 2.0]  # an ellipsoid: no two views alike
    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(len(mesh.faces), len(mesh.vertices))
    bvh.addVertices(np.ascontiguousarray(mesh.vertices, dtype=float))
    bvh.addTriangles(np.ascontiguousarray(mesh.faces, dtype=np.int64))
    bvh.endModel()
    bvh.buildConvexRepresentation(False)
    placement = pin.SE3(pin.utils.rotate("y", 0.4) @ pin.utils.rotate("z", 0.3), np.array([0.3, 0.1, 0.5]))
    world = mesh.vertices @ placement.rotation.T + placement.translation
    for geometry in (bvh, bvh.convex):
        for view in views.VIEWS:
            assert_convex_hull(views.outline(geometry, placement, view), world[:, list(view.axes)])


def test_an_octree_is_drawn_as_its_cells_squares_or_turned_cubes():
    points = np.random.default_rng(3).normal(scale=0.1, size=(400, 3))
    octree = coal.makeOctree(points, 0.04)
    boxes = np.asarray(octree.toBoxes()).reshape(-1, 6)
    where = np.array([0.2, 0.3, 0.1])
    cells = views.cell_outlines(octree, pin.SE3(np.eye(3), where), TOP)
    assert cells.shape[:2] == (len(boxes), 4)
    np.testing.assert_allclose(cells.min(axis=1), boxes[:, :2] + where[:2] - 0.5 * boxes[:, 3:4], rtol=0, atol=1e-12)
    np.testing.assert_allclose(cells.max(axis=1), boxes[:, :2] + where[:2] + 0.5 * boxes[:, 3:4], rtol=0, atol=1e-12)
    xy = points[:, :2] + where[:2]  # every point lies in a drawn cell
    inside = np.all(
        (xy[:, None] >= cells.min(axis=1)[None] - 1e-12) & (xy[:, None] <= cells.max(axis=1)[None] + 1e-12), axis=2
    )
    assert inside.any(axis=1).all()
    # turned by 45 degrees about z: a cell's top view is a diamond, its front view s sqrt(2) wide
    turned = pin.SE3(pin.utils.rotate("z", np.pi / 4), where)
    centres = boxes[:, :3] @ turned.rotation.T + where
    top = views.cell_outlines(octree, turned, TOP)
    np.testing.assert_allclose(
        np.abs(top - centres[:, None, :2]).sum(axis=2),
        np.repeat(boxes[:, 3:4] / np.sqrt(2), 4, axis=1),
        rtol=0,
        atol=1e-12,
    )
    front = views.cell_outlines(octree, turned, FRONT)
    np.testing.assert_allclose(
        front.max(axis=1) - front.min(axis=1), boxes[:, 3:4] * [np.sqrt(2), 1.0], rtol=0, atol=1e-12
    )


# --- the figure of a Panda and a moving ball -------------------------------------------------------
def test_the_closest_approach_row_is_the_path_point_of_smallest_clearance(moving_ball):
    result = moving_ball
    closed = closed_form_clearance(result)
    k = int(np.argmin(closed))
    n = len(closed) - 1
    assert 0 < k < n and closed[k] < -0.05  # a closest approach mid-path, not at an end
    assert views.closest_step(result) == k
    grid = panels(figures.views_figure(result))
    for row, (label, step) in zip(grid, [("start", 0), ("closest approach", k), ("end", n)]):
        title = row[1].get_title()
        assert title.startswith(f"{label}: path point {step},") and f"clearance {closed[step]:.4g} (" in title
    scene = views.instant(result, k)
    assert scene.clearance == pytest.approx(closed[k], abs=1e-9)
    # highlighted: the capsule nearest the ball in closed form, and the ball
    robot = result.problem.robot
    c = BALL["center"] + BALL["velocity"] * result.trajectory.times[k]
    gaps = [
        segment_distance(c, *capsule_ends(g.geometry, m)) - g.geometry.radius
        for g, m in zip(robot.collision_model.geometryObjects, placements(robot, result.trajectory.q[k]))
    ]
    nearest = robot.collision_model.geometryObjects[int(np.argmin(gaps))].name
    assert {g.name for g in scene.geometries if g.nearest} == {nearest, "ball"}
    assert {a.get_gid() for a in grid[1, 0].patches if a.get_linewidth() > 1.0} == {nearest, "ball"}
    # the shortest segment: between the witness points (|clearance| apart), drawn projected
    segment = np.column_stack(drawn(grid[1, 2], "segment").get_data())
    assert np.linalg.norm(scene.witness[1] - scene.witness[0]) == pytest.approx(abs(closed[k]), abs=1e-9)
    np.testing.assert_allclose(segment, scene.witness[:, :2], rtol=0, atol=1e-12)


def test_a_sphere_is_drawn_as_its_circle_where_it_is_at_each_row(moving_ball):
    result = moving_ball
    tr = result.trajectory
    grid = panels(figures.views_figure(result))
    for row, step in zip(grid, (0, views.closest_step(result), len(tr.times) - 1)):
        centre = BALL["center"] + BALL["velocity"] * tr.times[step]
        for ax, view in zip(row, views.VIEWS):
            circle = drawn(ax, "ball")
            np.testing.assert_allclose(circle.center, centre[list(view.axes)], rtol=0, atol=1e-12)
            assert circle.radius == BALL["radius"]


def test_a_capsule_link_is_its_axis_segment_thickened_by_its_radius(moving_ball):
    result = moving_ball
    k = views.closest_step(result)
    robot = result.problem.robot
    grid = panels(figures.views_figure(result))
    for geom, placement in zip(robot.collision_model.geometryObjects, placements(robot, result.trajectory.q[k])):
        capsule = geom.geometry
        assert isinstance(capsule, coal.Capsule)
        ends = capsule_ends(capsule, placement)
        for ax, view in zip(grid[1], views.VIEWS):
            polygon = drawn(ax, geom.name).get_xy()
            a, b = ends[:, list(view.axes)]
            gap = segment_distance(polygon, a, b)  # on the rim: at r, or where two caps' samples meet just inside
            assert gap.max() <= capsule.radius + 1e-12 and gap.min() >= (1.0 - ROUND) * capsule.radius - 1e-12
            length = float(np.linalg.norm(b - a))
            if length > 1e-6:  # it reaches both end caps: its extent along the axis
                u = (b - a) / length
                along = (polygon - 0.5 * (a + b)) @ u
                assert along.max() == pytest.approx(0.5 * length + capsule.radius, abs=ROUND * capsule.radius)
                assert along.min() == pytest.approx(-0.5 * length - capsule.radius, abs=ROUND * capsule.radius)


def test_the_views_replace_arm_png_for_a_3d_arm_and_keep_the_planar_one(moving_ball, tmp_path):
    assert not views.planar(moving_ball)
    names = figures.run_figures(moving_ball, tmp_path)
    assert names == ["arm.png", "clearance.png", "joints.png"]
    with Image.open(tmp_path / "arm.png") as image:
        assert image.size == (860, 920)  # the 3 x 3 views, not the 650 px top view
    thesis = redundancy.solve(redundancy.load("thesis_horizontal"), scheme="least-norm")
    assert views.planar(thesis)
    (tmp_path / "thesis").mkdir()
    figures.run_figures(thesis, tmp_path / "thesis")
    figures.arm_figure(thesis, tmp_path / "top.png")
    assert (tmp_path / "thesis" / "arm.png").read_bytes() == (tmp_path / "top.png").read_bytes()


# --- robots with meshes, obstacles from files -----------------------------------------------------------
def test_mesh_links_are_the_hulls_of_their_vertices_placed_by_pinocchio():
    """example-robot-data's Panda with its meshes' convex hulls (and boxes on the fingers)."""
    result = redundancy.solve(panda_problem(), scheme="least-norm")
    robot = result.problem.robot
    assert robot.collision_geometry_kinds()["convex"] > 5
    k = views.closest_step(result)
    grid = panels(figures.views_figure(result))
    for geom, placement in zip(robot.collision_model.geometryObjects, placements(robot, result.trajectory.q[k])):
        local = (
            np.asarray(geom.geometry.points()).reshape(-1, 3)
            if isinstance(geom.geometry, coal.ConvexBase)
            else np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * geom.geometry.halfSide
        )
        world = local @ placement.rotation.T + placement.translation
        for ax, view in zip(grid[1], views.VIEWS):
            assert_convex_hull(drawn(ax, geom.name).get_xy()[:-1], world[:, list(view.axes)], tol=1e-9)


@pytest.mark.parametrize("scene", ["panda_point_cloud", "panda_table_shelf"])
def test_the_views_of_file_obstacles_are_written(scene, tmp_path):
    result = redundancy.solve(redundancy.load(scene), scheme="least-norm")
    grid = panels(figures.views_figure(result, tmp_path / "arm.png"))
    with Image.open(tmp_path / "arm.png") as image:
        assert image.size == (860, 920)
    worst = result.verdict["clearance"]
    assert grid[1, 1].get_title().startswith(f"closest approach: path point {worst.where['point']},")
    assert f"clearance {worst.value:.4g} ({worst.where['pair']})" in grid[1, 1].get_title()
    for ax in grid.flat:
        if scene == "panda_point_cloud":  # the octree: one drawn cell per occupied cell
            cells = drawn(ax, "post")
            assert isinstance(cells, PolyCollection)
            assert len(cells.get_paths()) == len(result.problem.obstacles[0].geometry.toBoxes())
        else:  # the table and every piece of the shelf's decomposition
            pieces = len(result.problem.obstacles[1].pieces)
            gids = {a.get_gid() for a in ax.patches}
            assert {"table", *(f"shelf/piece{k}" for k in range(pieces))} <= gids
    nearest = {
        g.name.split("/")[0] for g in views.instant(result, worst.where["point"]).geometries if g.nearest and g.obstacle
    }
    assert nearest == {worst.where["pair"].rsplit("-", 1)[1]}


def test_without_an_obstacle_the_middle_row_is_the_middle_path_point():
    problem = redundancy.load("panda_line_sphere", scheme="least-norm")
    bare = dataclasses.replace(problem, obstacles=(), proximity=Proximity(problem.robot, (), self_pairs=()))
    result = redundancy.solve(bare)
    assert views.closest_step(result) is None
    grid = panels(figures.views_figure(result))
    assert grid[1, 1].get_title() == "midway: path point 50, t = 1 s, no link-obstacle pair"
    assert not any(a.get_linewidth() > 1.0 for a in grid[1, 0].patches)  # nothing highlighted
