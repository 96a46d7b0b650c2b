"""The broad phase and the queries it leaves out (redundancy.model.broad_phase,
redundancy.model.distance_queries): its bounds hold against coal at random configurations of the
Panda and the Kinova; leaving pairs out changes no motion, no verdict and no oracle value; a
capsule deep inside a cylinder reads its penetration, not coal's -DBL_MAX."""

from __future__ import annotations

import dataclasses

import coal
import numpy as np
import pinocchio as pin
import pytest

import redundancy
from redundancy.compat import distance_checked
from redundancy.kinematics.state import KinematicState
from redundancy.model.broad_phase import BroadPhase, segment_distances
from redundancy.model.obstacle_files import mesh_obstacle, points_obstacle
from redundancy.model.obstacles import box, capsule, cylinder, sphere
from redundancy.model.proximity import Proximity
from redundancy.model.urdf import load_robot
from redundancy.schemes import make_scheme
from redundancy.schemes.dp.oracle import node_clearance
from redundancy.solver.checks import check_motion
from redundancy.solver.rollout import rollout

from helpers import CONFIGS

FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]
ROBOTS = {
    "panda capsules": dict(example_robot_data="panda_collision", end_effector="panda_hand_tcp", locked_joints=FINGERS),
    "panda convex": dict(example_robot_data="panda", end_effector="panda_hand_tcp", locked_joints=FINGERS),
    "kinova": dict(urdf=str(CONFIGS.parent / "urdf" / "kinova_gen3_7dof.urdf"), end_effector="end_effector_link"),
}
SHELF = CONFIGS / "scenes" / "shelf.obj"
TURN = pin.rpy.rpyToMatrix


def every_shape():
    """Spheres, boxes (a crate, a thin board), a capsule, a cylinder, a mesh as its hull, as
    convex pieces and as raw triangles, and a point cloud, about the arm's workspace."""
    post = np.load(CONFIGS / "scenes" / "post.npy")
    return [
        sphere("ball", [0.45, 0.25, 0.55], 0.06),
        sphere("pebble", [-0.2, -0.3, 0.3], 0.02),
        box("crate", [0.1, -0.45, 0.5], [0.2, 0.1, 0.3], rotation=TURN(0.3, 0.2, 0.5)),
        box("board", [0.45, 0.15, 0.25], [0.6, 0.9, 0.02]),
        capsule("bar", [-0.3, 0.3, 0.7], 0.03, 0.3, rotation=TURN(1.0, 0.0, 0.4)),
        cylinder("can", [0.5, -0.2, 0.2], 0.05, 0.2, rotation=TURN(0.2, 0.5, 0.0)),
        mesh_obstacle("hull", file=SHELF, center=[0.3, 0.5, 0.1], rotation=TURN(0.0, 0.0, 0.7)),
        mesh_obstacle("pieces", file=SHELF, center=[-0.4, -0.3, 0.1], decompose=True),
        mesh_obstacle("triangles", file=SHELF, center=[0.5, -0.5, 0.0], mode="raw"),
        points_obstacle("post", resolution=0.02, center=[-0.5, 0.2, 0.0], points=post),
    ]


@pytest.mark.parametrize("name", ROBOTS)
def test_bounds_bracket_coal_at_random_configurations(name):
    """At 40 random configurations, every pair's lower bound (where it is positive: the only
    place it is used) is at most coal's clearance, for the link geometries (capsules; convex
    hulls and boxes; the Kinova's capsules) against every shape and each other (the self pairs);
    where both sides are round (capsules, spheres) it is the clearance itself."""
    robot = load_robot(task=["x", "y", "z"], **ROBOTS[name])
    proximity = Proximity(robot, every_shape(), broad_phase=False)
    broad = BroadPhase(proximity.geometry_model, proximity.geometry_data, [p.collision_pairs for p in proximity.pairs])
    state, rng = KinematicState(robot), np.random.default_rng(1)
    used = 0
    for _ in range(40):
        q = robot.lower_limits + (robot.upper_limits - robot.lower_limits) * rng.uniform(0.05, 0.95, robot.nq)
        q = np.where(np.isfinite(q), q, rng.uniform(-np.pi, np.pi, robot.nq))  # the Kinova's continuous joints
        clearance = proximity.compute(state.update(q)).clearance
        lower = broad.bounds()
        positive = lower > 0.0
        assert np.all(lower[positive] <= clearance[positive] + 1e-12)
        used += positive.sum()
    assert used > 40 * proximity.size // 4  # most pairs are apart, and bounded
    if name == "panda capsules":  # capsules against spheres and capsules: closed form, so tight
        round_ = [
            i for i, p in enumerate(proximity.pairs) if p.kind == "self" or p.obstacle in ("ball", "pebble", "bar")
        ]
        np.testing.assert_allclose(lower[round_], clearance[round_], atol=1e-9)


def test_segment_distances_match_dense_sampling():
    """The closed form of two segments' distance (points, parallel and crossing segments
    included) against the least distance over 2000 x 2000 points on them."""
    rng = np.random.default_rng(2)
    p1, q1, p2, q2 = (rng.normal(size=(3, 40)) for _ in range(4))
    q1[:, 0] = p1[:, 0]  # a point against a segment
    q2[:, 1], q1[:, 1] = p2[:, 1], p1[:, 1]  # two points
    q2[:, 2] = p2[:, 2] + 2.0 * (q1[:, 2] - p1[:, 2])  # parallel
    closed = segment_distances(p1, q1, p2, q2)
    s = np.linspace(0.0, 1.0, 2000)
    for i in range(40):
        a = p1[:, i, None] + s * (q1[:, i] - p1[:, i])[:, None]
        b = p2[:, i, None] + s * (q2[:, i] - p2[:, i])[:, None]
        dense = np.sqrt(((a[:, :, None] - b[:, None, :]) ** 2).sum(axis=0)).min()
        assert dense - 2e-3 <= closed[i] <= dense + 1e-12


def without_leaving_out(problem):
    """``problem`` with every pair queried at every step (no broad phase)."""
    p = problem.proximity
    return dataclasses.replace(
        problem,
        proximity=Proximity(
            problem.robot,
            problem.obstacles,
            links=p.links,
            self_pairs=p.self_pairs,
            reach_margin=p.reach_margin,
            broad_phase=False,
        ),
    )


@pytest.fixture(scope="module")
def clutter():
    """panda_line_sphere with the clearance target, spheres within reach but away from the arm,
    a box beside it and the point cloud of the post (costly: octree queries) behind it."""
    base = redundancy.load("panda_line_sphere")
    extra = [
        sphere(f"near{i}", c, 0.06)
        for i, c in enumerate([[-0.4, 0.3, 0.6], [0.2, -0.55, 0.3], [-0.35, -0.35, 0.7], [0.55, -0.3, 0.8]])
    ]
    extra += [
        box("crate", [0.45, -0.35, 0.25], [0.2, 0.2, 0.3]),
        points_obstacle(
            "post", resolution=0.02, center=[-0.45, 0.0, 0.0], points=np.load(CONFIGS / "scenes" / "post.npy")
        ),
    ]
    obstacles = base.obstacles + tuple(extra)
    settings = dataclasses.replace(base.settings, clearance_target=0.02)
    problem = dataclasses.replace(
        base,
        obstacles=obstacles,
        settings=settings,
        proximity=Proximity(
            base.robot, obstacles, links=base.proximity.links, self_pairs=(), reach_margin=base.proximity.reach_margin
        ),
    )
    assert problem.proximity._queries.broad is not None  # the post's pairs are costly: the broad phase runs
    return problem


@pytest.mark.parametrize("scheme", ["gradient-projection", "maciejewski-klein", "task-priority", "qp-dampers"])
def test_local_schemes_move_the_same_with_pairs_left_out(clutter, scheme):
    """A local scheme's motion, minimum clearance and every clearance it needed exactly are bit
    for bit those of the rollout that queries every pair exactly (no ``beyond``, no broad
    phase), while most pairs had no witness points taken and some costly ones were not queried."""
    solver = make_scheme(clutter, scheme)
    result = solver.solve(clutter)
    problem = result.problem  # with the self pairs the local schemes push
    exact = rollout(
        without_leaving_out(problem),
        solver,
        integrator=solver.settings.integrator,
        substeps=solver.settings.steps_per_segment,
    ).trajectory
    tr = result.trajectory
    np.testing.assert_array_equal(tr.q, exact.q)
    assert result.min_clearance == float(exact.clearance.min())
    influence = solver.scales.influence
    below = exact.clearance < influence
    np.testing.assert_array_equal(tr.clearance[below], exact.clearance[below])
    assert np.all(tr.clearance[~below] >= influence) and np.all(tr.clearance <= exact.clearance + 1e-12)
    assert np.isnan(tr.witness[..., 0]).mean() > 0.5  # most pairs had no points taken
    assert np.any(tr.clearance < exact.clearance)  # some costly pairs read their lower bound


def test_the_verdict_is_the_same_with_pairs_left_out(clutter):
    """The verdict on a motion (least norm's, through the box: it fails) gives the same checks,
    the same least clearance to each obstacle at every path point (trajectory.csv's columns)
    and the same self clearance as with every pair queried, while some pairs read a bound."""
    motion = redundancy.solve(clutter, scheme="least-norm").trajectory.q
    left_out = check_motion(clutter, motion, clearance_target=0.02)
    exact = check_motion(without_leaving_out(clutter), motion, clearance_target=0.02)
    assert left_out.record() == exact.record() and not exact.passed
    checked = clutter.checked().proximity
    a, b = left_out.arrays["clearance"], exact.arrays["clearance"]
    for group in np.unique(checked.groups):
        columns = checked.groups == group
        np.testing.assert_array_equal(a[:, columns].min(axis=1), b[:, columns].min(axis=1))
    assert np.any(a < b)
    np.testing.assert_array_equal(a[b < 0.02], b[b < 0.02])  # every value below the target is exact


def test_clearances_are_exact_below_beyond_and_dp_nodes_exact(clutter):
    """Proximity.clearances with ``beyond`` (the active set's watch) is exact below it and at
    least it elsewhere; dp's node clearance (the least over every checked pair) is exact, also
    where least norm's motion runs a link into the box (a negative least)."""
    proximity, exact = clutter.proximity, without_leaving_out(clutter)
    state, rng = KinematicState(clutter.robot), np.random.default_rng(4)
    through = redundancy.solve(clutter, scheme="least-norm").trajectory.q[::10]
    assert node_clearance(clutter, through[np.argmin([node_clearance(clutter, q) for q in through])]) < 0.0
    for q in [*through, *(clutter.q0 + rng.normal(scale=0.3, size=(10, clutter.robot.nq)))]:
        full = exact.proximity.clearances(state.update(q))
        some = proximity.clearances(state.update(q), beyond=0.1)
        np.testing.assert_array_equal(some[full < 0.1], full[full < 0.1])
        assert np.all(some[full >= 0.1] >= 0.1) and np.all(some <= full + 1e-12)
        assert (
            node_clearance(clutter, q)
            == node_clearance(exact, q)
            == float(exact.checked().proximity.clearances(state.update(q)).min())
        )


def failing_cylinder(robot, link_geometry: str, radius: float, length: float):
    """A cylinder obstacle about the centre of ``link_geometry`` (a capsule) at the Panda's ready
    pose, turned so that coal's EPA fails on the pair at tolerance 1e-9 (the first of a seeded
    sequence of turns); with the capsule and what coal answered."""
    state = KinematicState(robot, np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]))
    gm = robot.collision_model
    gd = pin.GeometryData(gm)
    pin.updateGeometryPlacements(robot.model, state.data, gm, gd)
    gid = gm.getGeometryId(link_geometry)
    link, placement = gm.geometryObjects[gid].geometry, gd.oMg[gid]
    request = coal.DistanceRequest()
    request.gjk_tolerance = request.epa_tolerance = 1e-9  # the proximity's (TOLERANCES.distance)
    rng = np.random.default_rng(0)
    for _ in range(300):
        turn = pin.exp3(rng.normal(size=3))
        answer = coal.distance(
            link,
            coal.Transform3s(placement.rotation, placement.translation),
            coal.Cylinder(radius, length),
            coal.Transform3s(turn, placement.translation),
            request,
            coal.DistanceResult(),
        )
        if not answer > -1.0:
            return cylinder("drum", placement.translation.copy(), radius, length, rotation=turn), link, answer
    raise AssertionError("no turn found where coal's EPA fails")


def test_a_capsule_deep_inside_a_cylinder_reads_its_penetration():
    """Link 7's capsule (radius 0.07, half length 0.07) with its centre on the axis of a
    cylinder of radius 0.1 and length 2 (EPA fails more often the longer the cylinder): coal's
    EPA at tolerance 1e-9 answers -DBL_MAX; the proximity, the verdict and the checked query
    answer the penetration depth, closed form -(0.1 + 0.07) (the capsule leaves sideways: for
    concentric shapes the depth is min over directions n of the two support functions' sum,
    R |n_perp| + (L/2) |n_z| + h |a.n| + r, least at n across both axes as L/2 > R)."""
    base = redundancy.load("panda_line_sphere")
    drum, link, answer = failing_cylinder(base.robot, "panda_link7_0", 0.1, 2.0)
    assert answer == -np.finfo(float).max  # coal's failure, reproduced
    depth = -(0.1 + float(link.radius))
    proximity = Proximity(base.robot, [drum], links=["panda_link7"], self_pairs=())
    state = KinematicState(base.robot, base.q0)
    assert proximity.compute(state).clearance[0] == pytest.approx(depth, abs=1e-6)
    assert proximity.clearances(state)[0] == pytest.approx(depth, abs=1e-6)
    problem = dataclasses.replace(base, obstacles=(drum,), proximity=proximity)
    verdict = check_motion(problem, np.tile(base.q0, (len(base.path.targets), 1)))
    pairs = [p.label for p in verdict.arrays["pairs"]]
    column = verdict.arrays["clearance"][:, pairs.index("panda_link7#0-drum")]
    np.testing.assert_allclose(column, depth, atol=1e-6)
    assert -1.0 < verdict["clearance"].value <= depth + 1e-6 and not verdict.passed
    gm = base.robot.collision_model
    gd = pin.GeometryData(gm)
    pin.updateGeometryPlacements(base.robot.model, state.data, gm, gd)
    M = gd.oMg[gm.getGeometryId("panda_link7_0")]
    request = coal.DistanceRequest()
    request.gjk_tolerance = request.epa_tolerance = 1e-9
    checked = distance_checked(
        link,
        coal.Transform3s(M.rotation, M.translation),
        drum.geometry,
        coal.Transform3s(drum.rotation, drum.center),
        request,
        coal.DistanceResult(),
    )
    assert checked == pytest.approx(depth, abs=1e-6)
