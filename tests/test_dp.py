"""The dynamic-programming oracle (redundancy.dp): its robot-free core against brute force, its
nodes on the path and inside the limits, and its motions re-evaluated with pinocchio and coal
independently of it."""

from __future__ import annotations

import itertools

import numpy as np
import pinocchio as pin
import pytest
import yaml

import redundancy
from redundancy.harness.cppflow import cppflow_check
from redundancy.schemes.dp.graph import banded_step_costs, maximin_path, step_costs
from redundancy.schemes.dp.ik import HeldJointIK
from redundancy.schemes.dp.oracle import solve_dp

from helpers import CONFIGS, planar_problem, read_config

DATA = CONFIGS.parent / "tests" / "data" / "dp"


# --- the robot-free core ----------------------------------------------------------------------
def _random_graph(rng, layers=5, size=4, edge_probability=0.6, levels=None):
    sizes = [1 if rng.random() < 0.3 else size] + [size] * (layers - 1)
    if levels is None:  # continuous clearances
        clearance = [rng.normal(size=s) for s in sizes]
    else:  # few distinct values: many ties in the bottleneck
        clearance = [rng.integers(0, levels, size=s).astype(float) for s in sizes]
    costs = []
    for a, b in zip(sizes[:-1], sizes[1:]):
        c = rng.uniform(0.0, 1.0, size=(a, b))
        c[rng.random((a, b)) > edge_probability] = np.inf
        costs.append(c)
    return clearance, costs


def _brute_force(clearance, costs, tol):
    """(best bottleneck, least cost within tol of it, first layer no motion reaches) by listing
    every motion."""
    motions = []
    for nodes in itertools.product(*[range(len(c)) for c in clearance]):
        steps = [costs[k][nodes[k], nodes[k + 1]] for k in range(len(costs))]
        if np.all(np.isfinite(steps)):
            motions.append((min(clearance[k][n] for k, n in enumerate(nodes)), sum(steps)))
    if not motions:
        for k in range(1, len(clearance) + 1):  # the first layer no prefix reaches
            prefixes = itertools.product(*[range(len(c)) for c in clearance[:k]])
            if not any(all(np.isfinite(costs[i][p[i], p[i + 1]]) for i in range(k - 1)) for p in prefixes):
                return -np.inf, np.inf, k - 1
    best = max(m[0] for m in motions)
    return best, min(c for b, c in motions if b >= best - tol), None


@pytest.mark.parametrize("seed", range(40))
def test_maximin_path_agrees_with_brute_force(seed):
    rng = np.random.default_rng(seed)
    levels = None if seed % 2 else 3
    tol = 0.0 if seed % 4 < 2 else (1.0 if levels else 0.5)
    clearance, costs = _random_graph(rng, levels=levels, edge_probability=0.4 if seed % 5 == 0 else 0.7)
    result = maximin_path(clearance, costs, tol=tol)
    on_demand = maximin_path(clearance, lambda k: costs[k], tol=tol)  # costs as a function
    assert (on_demand.feasible, on_demand.bottleneck, on_demand.cost, on_demand.break_layer) == (
        result.feasible,
        result.bottleneck,
        result.cost,
        result.break_layer,
    )
    assert np.array_equal(on_demand.nodes, result.nodes) or result.nodes is None
    best, cost, broken = _brute_force(clearance, costs, tol)
    assert result.feasible == (broken is None)
    if broken is not None:
        assert result.break_layer == broken and result.nodes is None
        return
    assert result.bottleneck == best
    assert result.cost == pytest.approx(cost, abs=1e-12)
    nodes = result.nodes  # the motion returned has the figures it claims
    assert min(c[n] for c, n in zip(clearance, nodes)) >= best - tol
    assert sum(costs[k][nodes[k], nodes[k + 1]] for k in range(len(costs))) == pytest.approx(result.cost)


def test_maximin_path_checks_shapes_and_reports_the_break():
    with pytest.raises(ValueError):
        maximin_path([np.zeros(2), np.zeros(3)], [np.zeros((3, 2))])
    costs = [np.zeros((1, 2)), np.full((2, 2), np.inf), np.zeros((2, 1))]
    result = maximin_path([np.zeros(1), np.zeros(2), np.zeros(2), np.zeros(1)], costs)
    assert not result.feasible and result.break_layer == 2


@pytest.mark.parametrize("block", [1, 5, 64])
def test_banded_step_costs_equal_the_dense_ones(block):
    """On rows sorted on joint 1 (a circular joint 2 among the others), the banded costs are
    the dense ones, value for value; unsorted rows fall back to the dense computation."""
    rng = np.random.default_rng(5)
    a, b = rng.uniform(-3, 3, size=(70, 3)), rng.uniform(-3, 3, size=(90, 3))
    a, b = a[np.argsort(a[:, 1])], b[np.argsort(b[:, 1])]
    b[:, 0] = a[rng.integers(len(a), size=len(b)), 0] + rng.normal(0, 0.1, len(b))  # some edges
    b[:, 2] = a[rng.integers(len(a), size=len(b)), 2] + rng.normal(0, 0.1, len(b))
    circular = np.array([False, False, True])
    for max_step in (0.05, 0.5, 10.0):
        dense = step_costs(a, b, max_step=max_step, circular=circular)
        banded = banded_step_costs(a, b, 1, max_step=max_step, circular=circular, block=block)
        np.testing.assert_array_equal(banded, dense)
    assert 0 < np.isfinite(step_costs(a, b, max_step=0.5, circular=circular)).sum() < len(a) * len(b) / 3
    shuffled = a[rng.permutation(len(a))]
    np.testing.assert_array_equal(
        banded_step_costs(shuffled, b, 1, max_step=0.5, circular=circular),
        step_costs(shuffled, b, max_step=0.5, circular=circular),
    )


def test_step_costs_wrap_circular_joints():
    a = np.array([[3.1, 0.0]])
    b = np.array([[-3.1, 0.1], [0.0, 0.0]])
    cost = step_costs(a, b, max_step=0.2, circular=np.array([True, False]))
    assert cost[0, 0] == pytest.approx((2 * np.pi - 6.2) ** 2 + 0.01)
    assert cost[0, 1] == np.inf


# --- independent re-evaluation ----------------------------------------------------------------
class _Check:
    """Own pinocchio and coal data: end-effector error and clearance of a configuration (over the
    pairs dp and the verdict judge: every link against every obstacle, and the self pairs)."""

    def __init__(self, problem):
        self.problem = problem
        self.model = problem.robot.model
        self.data = self.model.createData()
        self.gm = problem.checked().proximity.geometry_model
        self.gd = pin.GeometryData(self.gm)
        for request in self.gd.distanceRequests:
            request.gjk_tolerance = 1e-9

    def errors(self, q, k):
        """(position error, rotation error) at path point k (model units, rad)."""
        robot, path = self.problem.robot, self.problem.path
        pin.framesForwardKinematics(self.model, self.data, q)
        M = self.data.oMf[robot.ee_frame_id]
        rows = robot.task_rows
        n = int(np.sum(rows < 3))
        position = np.abs(M.translation[rows[:n]] - path.targets[k, :n]).max()
        rotation = 0.0 if path.rotations is None else np.linalg.norm(pin.log3(path.rotations[k].T @ M.rotation))
        return position, rotation

    def clearance(self, q, t):
        pin.updateGeometryPlacements(self.model, self.data, self.gm, self.gd, q)
        for ob in self.problem.obstacles:
            self.gd.oMg[self.gm.getGeometryId(ob.name)] = pin.SE3(ob.rotation, ob.center_at(t))
        pin.computeDistances(self.gm, self.gd)
        return min(
            self.gd.distanceResults[i].min_distance
            for pair in self.problem.checked().proximity.pairs
            for i in pair.collision_pairs
        )


def _inside_limits(problem, q):
    return np.all((q >= problem.robot.lower_limits - 1e-12) & (q <= problem.robot.upper_limits + 1e-12))


def _max_step(q):
    return np.abs(np.diff(q, axis=0)).max()


# --- the planar arm -----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def horizontal():
    problem = redundancy.load("thesis_horizontal")
    return problem, solve_dp(problem)


def test_planar_nodes_are_on_the_path_inside_the_limits_with_both_elbows(horizontal):
    problem, solution = horizontal
    assert solution.method == "planar" and solution.parameter == "phi"
    check = _Check(problem)
    for k, layer in enumerate(solution.layers):
        assert len(layer) == solution.grid_sizes[k] > 0
        for q in layer:
            assert check.errors(q, k)[0] < 1e-9
            assert _inside_limits(problem, q)
    branches = np.concatenate(solution.layer_branch[1:])
    assert set(branches) == {-1, 1}
    assert solution.grid_sizes[0] == 1 and np.array_equal(solution.layers[0][0], problem.q0)
    # every phi of the grid has at most two nodes: the elbow branches
    for phi, branch in zip(solution.layer_parameter[1:], solution.layer_branch[1:]):
        _, counts = np.unique(np.round(phi, 9), return_counts=True)
        assert counts.max() <= 2 and len(set(zip(np.round(phi, 9), branch))) == len(phi)


def test_planar_dp_clears_the_ball_least_norm_does_not(horizontal):
    problem, solution = horizontal
    assert solution.feasible and solution.min_clearance > 0.0
    q = solution.trajectory
    assert q.shape == (len(problem.path.targets), problem.robot.nv)
    assert np.array_equal(q[0], problem.q0)
    assert _max_step(q) <= solution.max_joint_step + 1e-12
    assert solution.joint_limit_violation == 0.0 and _inside_limits(problem, q)
    check = _Check(problem)
    times = problem.path.times
    clearance = np.array([check.clearance(qk, t) for qk, t in zip(q, times)])
    np.testing.assert_allclose(clearance, solution.clearance, atol=1e-9)
    assert clearance.min() == pytest.approx(solution.min_clearance, abs=1e-9)
    assert max(check.errors(qk, k)[0] for k, qk in enumerate(q)) < 1e-9
    assert solution.min_clearance >= solution.best_clearance - solution.clearance_tolerance
    assert solution.reachable(0.0) and solution.reachable(solution.best_clearance)
    assert not solution.reachable(solution.best_clearance + 1e-6)
    assert sum(np.sum(np.diff(q, axis=0) ** 2, axis=1)) == pytest.approx(solution.cost)

    least_norm = redundancy.solve(problem, scheme="least-norm")
    costate = redundancy.solve(problem, scheme="global-costate")
    assert least_norm.min_clearance < 0.0 < costate.min_clearance
    # the oracle's best is at least the costate scheme's, up to the grid (1 deg of phi on a link
    # of length 6 moves the arm by about 0.1)
    assert solution.best_clearance >= costate.min_clearance - 0.1


@pytest.mark.parametrize("scene", ["thesis_vertical", "thesis_diagonal", "planar_3r_two_obstacles"])
def test_planar_dp_beats_the_costate_scheme_on_every_planar_scene(scene):
    problem = redundancy.load(scene)
    solution = solve_dp(problem)
    assert solution.feasible and solution.min_clearance > 0.0
    check = _Check(problem)
    q = solution.trajectory
    clearance = [check.clearance(qk, t) for qk, t in zip(q, problem.path.times)]
    np.testing.assert_allclose(clearance, solution.clearance, atol=1e-9)
    assert max(check.errors(qk, k)[0] for k, qk in enumerate(q)) < 1e-9
    assert _max_step(q) <= solution.max_joint_step + 1e-12
    costate = redundancy.solve(problem, scheme="global-costate")
    assert solution.best_clearance >= costate.min_clearance - 0.1


@pytest.mark.slow
def test_planar_graph_hardly_depends_on_the_resolution(horizontal):
    problem, fine = horizontal
    for resolution in (90, 720):
        solution = solve_dp(problem, resolution=resolution, max_joint_step=np.radians(7.0))
        assert solution.best_clearance == pytest.approx(fine.best_clearance, abs=1e-3)
        assert solution.cost == pytest.approx(0.151, rel=0.02)


@pytest.mark.slow
def test_planar_continuation_agrees_with_the_closed_form(horizontal):
    problem, closed = horizontal
    for joint in ("joint1", "joint2"):
        solution = solve_dp(problem, parameter_joint=joint, resolution=180)
        assert solution.method == "continuation" and solution.parameter == joint
        assert solution.best_clearance == pytest.approx(closed.best_clearance, abs=0.05)
        check = _Check(problem)
        worst = max(check.errors(q, k)[0] for k, layer in enumerate(solution.layers) for q in layer)
        assert worst < 1e-9 * problem.reach  # the Newton's tolerance: 1e-10 reach


def test_planar_infeasible_when_steps_are_too_small(horizontal):
    problem, _ = horizontal
    solution = solve_dp(problem, max_joint_step=np.radians(1.0))
    assert not solution.feasible and solution.break_point == 1
    assert solution.trajectory is None and not solution.reachable(-np.inf)


def test_planar_moving_obstacle_is_placed_at_its_time():
    problem = planar_problem(
        obstacles=[
            {
                "name": "ball",
                "shape": "sphere",
                "center": [6.0, 5.5, 0.0],
                "radius": 1.5,
                "motion": {"type": "linear", "velocity": [-200.0, 0.0, 0.0]},
            }
        ]
    )
    solution = solve_dp(problem, resolution=180)
    assert solution.feasible
    check = _Check(problem)
    clearance = [check.clearance(q, t) for q, t in zip(solution.trajectory, problem.path.times)]
    np.testing.assert_allclose(clearance, solution.clearance, atol=1e-9)
    static = _Check(redundancy.load("thesis_horizontal"))
    assert abs(static.clearance(solution.trajectory[-1], 0.0) - solution.clearance[-1]) > 1e-3


# --- a 7-DOF pose task --------------------------------------------------------------------------
def _panda_pose_problem(folder, *, ball=None):
    """panda_line_sphere with a pose task, 20 segments, the ball optionally replaced."""
    data = read_config("panda_line_sphere")
    data["name"] = "panda_pose"
    data["robot"]["task"] = ["x", "y", "z", "rx", "ry", "rz"]
    data["path"]["segments"] = 20
    data["obstacles"][0].update(ball or {})
    path = folder / "panda_pose.yaml"
    path.write_text(yaml.safe_dump(data))
    return redundancy.load(path)


@pytest.fixture(scope="module")
def panda_pose(tmp_path_factory):
    problem = _panda_pose_problem(tmp_path_factory.mktemp("dp"))
    return problem, solve_dp(problem, resolution=120)


@pytest.mark.slow
def test_panda_pose_nodes_meet_the_pose_inside_the_limits(panda_pose):
    problem, solution = panda_pose
    assert solution.method == "continuation" and solution.parameter in problem.robot.joint_names
    check = _Check(problem)
    for k, layer in enumerate(solution.layers):
        assert len(layer) > 0
        for q in layer:
            position, rotation = check.errors(q, k)
            assert position < 1e-6 and rotation < 1e-6
            assert _inside_limits(problem, q)
    assert max(len(np.unique(np.round(p, 9))) for p in solution.layer_parameter) > 60


@pytest.mark.slow
def test_panda_pose_motion(panda_pose):
    problem, solution = panda_pose
    assert solution.feasible
    q = solution.trajectory
    assert np.array_equal(q[0], problem.q0)
    assert _max_step(q) <= solution.max_joint_step + 1e-12
    check = _Check(problem)
    clearance = np.array([check.clearance(qk, t) for qk, t in zip(q, problem.path.times)])
    np.testing.assert_allclose(clearance, solution.clearance, atol=1e-9)
    for k, qk in enumerate(q):
        position, rotation = check.errors(qk, k)
        assert position < 1e-6 and rotation < 1e-6
    # least norm and the costate scheme make motions of (nearly) this graph: the oracle does at
    # least as well, up to the grid
    for scheme in ("least-norm", "global-costate"):
        assert solution.best_clearance >= redundancy.solve(problem, scheme=scheme).min_clearance - 0.01


@pytest.mark.slow
def test_panda_pose_more_seeds_find_no_more_branches(panda_pose):
    problem, solution = panda_pose
    more = solve_dp(problem, resolution=120, seeds=32, reseeds=8)
    # a few more nodes where the refinement differs, no new branch that matters
    assert np.all(np.abs(more.grid_sizes - solution.grid_sizes) <= 0.03 * solution.grid_sizes)
    assert more.best_clearance == pytest.approx(solution.best_clearance, abs=1e-6)


@pytest.mark.slow
def test_task_error_jacobian_matches_finite_differences(panda_pose):
    """de/dq of the batched task error (position rows, then log3(R_des R^T) with Jlog3) against
    central differences, at configurations away from the path (rotation errors up to ~1 rad)."""
    problem, _ = panda_pose
    task = HeldJointIK(problem)
    nv = problem.robot.model.nv
    qs = problem.q0 + 0.3 * np.random.default_rng(3).standard_normal((4, nv))
    e, D = task.errors(qs, 7, jacobian=True)
    assert e.shape == (4, 6) and D.shape == (4, 6, nv) and np.abs(e[:, 3:]).max() > 0.1
    h = 1e-6
    for i in range(nv):
        step = np.zeros(nv)
        step[i] = h
        fd = (task.errors(qs + step, 7)[0] - task.errors(qs - step, 7)[0]) / (2 * h)
        np.testing.assert_allclose(D[:, :, i], fd, atol=1e-7)


@pytest.mark.slow
def test_batched_newton_rows_are_solved_each_on_its_own(panda_pose):
    """One batch of Newton solves (five from nodes of the previous path point, which converge
    within 4 iterations; one from 2.5 rad away, which does not) gives, row by row, what each row
    gives alone: the batch is only a faster loop."""
    problem, solution = panda_pose
    task = HeldJointIK(problem)
    j = problem.robot.joint_names.index(solution.parameter)
    seeds = np.concatenate([solution.layers[4][:5], solution.layers[4][:1] + 2.5])
    values = seeds[:, j] + np.array([0.0, 0.01, -0.01, 0.02, 0.0, 0.0])
    batch = task.newton(seeds, 5, j, values, iterations=4)
    alone = np.concatenate(
        [task.newton(seeds[b : b + 1], 5, j, values[b : b + 1], iterations=4) for b in range(len(seeds))]
    )
    np.testing.assert_allclose(batch, alone, rtol=0, atol=1e-12, equal_nan=True)
    solved = np.isfinite(batch).all(axis=1)
    assert solved.tolist() == [True] * 5 + [False] and np.isnan(batch[5]).all()
    assert np.abs(task.errors(batch[solved], 5)[0]).max() < 1e-9
    np.testing.assert_allclose(batch[solved, j], values[solved], rtol=0, atol=0)


@pytest.mark.slow
@pytest.mark.parametrize("name, clearance", [("panda__1cube", 0.0594), ("panda__2cubes", 0.0203)])
def test_dp_meets_cppflows_criteria_at_the_configs_grid(name, clearance):
    """configs/cppflow/*.yaml with ``--scheme dp`` (36 grid values): the motion meets CppFlow's
    criteria and the clearance target 0.02 m. On panda__2cubes that is near the edge: 24 values
    give -0.019 m (into a cube); the Panda's speed limit on joints 1-4 (2.175 rad/s x 50 ms =
    6.2 deg a step, below CppFlow's 7) leaves 0.0203 m of the 0.0208 m at 7 deg alone."""
    problem = redundancy.load(CONFIGS / "cppflow" / f"{name}.yaml", scheme="dp")
    assert problem.settings.dp.resolution == 36
    result = redundancy.solve(problem)
    check = cppflow_check(result)
    assert check.passed, check
    assert result.verdict.failed() == [] or [c.name for c in result.verdict.failed()] == ["acceleration"]
    # dp's graph bounds steps and speeds; acceleration couples three path points and only the
    # verdict checks it (exit 8 where its grid's kinks exceed the Panda's)
    assert result.target.met and result.status().code in (0, 8)
    assert check.min_clearance_m == pytest.approx(clearance, abs=1e-4)


@pytest.mark.slow
def test_dp_follows_a_branch_into_a_value_another_branch_holds():
    """Seed-7 pose problem 038 (tests/data/dp, generated): its witness motion keeps 0.0408 m.
    With dp's default grid the witness's branch grows, for five path points, into grid values
    another branch holds; without trying every branch end one value on, dp lost it there and
    found 0.0076 m. Now its best is at least the witness's, and the witness is near its nodes
    at every path point."""
    problem = redundancy.load(DATA / "panda_pose_038.yaml")  # generated before the limits: limits off
    witness = np.load(DATA / "panda_pose_038.witness.npy")
    solution = solve_dp(problem)
    meta = yaml.safe_load((DATA / "panda_pose_038.yaml").read_text())["meta"]
    assert solution.best_clearance >= meta["witness_min_clearance"]
    assert solution.best_clearance == pytest.approx(0.04085, abs=1e-4)
    nearest = [np.abs(layer - w).max(axis=1).min() for layer, w in zip(solution.layers, witness)]
    assert np.degrees(max(nearest)) < 2.0


@pytest.mark.slow
def test_panda_pose_dp_clears_a_ball_both_schemes_hit(tmp_path):
    """The ball moved 5 cm towards -x and 6 cm up, radius 4 cm: least norm and the costate
    scheme (whose push the held orientation leaves little room for) go 4.5 cm into it; the
    oracle finds a motion that clears it."""
    problem = _panda_pose_problem(tmp_path, ball={"center": [0.077, 0.321, 0.752], "radius": 0.04})
    for scheme in ("least-norm", "global-costate"):
        assert redundancy.solve(problem, scheme=scheme).min_clearance < -0.04
    solution = solve_dp(problem, resolution=120)
    assert solution.feasible and solution.min_clearance > 0.005
    check = _Check(problem)
    q = solution.trajectory
    clearance = [check.clearance(qk, t) for qk, t in zip(q, problem.path.times)]
    np.testing.assert_allclose(clearance, solution.clearance, atol=1e-9)
    assert max(max(check.errors(qk, k)) for k, qk in enumerate(q)) < 1e-6
    assert _max_step(q) <= solution.max_joint_step + 1e-12 and _inside_limits(problem, q)


def test_dp_rejects_problems_without_one_redundant_dof():
    problem = redundancy.load("panda_line_sphere")  # 7 joints, 3 task rows
    with pytest.raises(ValueError, match="one redundant DOF"):
        solve_dp(problem)


def test_planar_closed_form_reads_offsets_from_the_model():
    """Link lengths, angle offsets and a base offset from the joint and frame placements."""
    from types import SimpleNamespace

    from redundancy.schemes.dp.graph import planar_ik
    from redundancy.schemes.dp.oracle import planar_geometry

    model = pin.Model()
    placements = [
        pin.SE3(pin.utils.rotate("z", 0.3), np.array([0.5, -0.2, 0.1])),
        pin.SE3(pin.utils.rotate("z", -0.7), np.array([4.0, 1.0, 0.0])),
        pin.SE3(pin.utils.rotate("z", 1.1), np.array([3.0, -0.5, 0.0])),
    ]
    parent = 0
    for i, placement in enumerate(placements):
        parent = model.addJoint(parent, pin.JointModelRZ(), placement, f"j{i}")
    frame = model.addFrame(
        pin.Frame("tip", parent, 0, pin.SE3(np.eye(3), np.array([2.0, 0.4, 0.0])), pin.FrameType.OP_FRAME)
    )
    problem = SimpleNamespace(robot=SimpleNamespace(model=model, task_rows=np.array([0, 1]), ee_frame_id=frame))
    geometry = planar_geometry(problem)
    assert geometry is not None
    data = model.createData()
    tip = np.array([4.5, 3.0])
    q, valid = planar_ik(geometry, tip, np.linspace(0.0, 2 * np.pi, 73))
    assert valid[:, 0].sum() > 10 and valid[:, 1].sum() > 10
    for qk in q[valid]:
        pin.framesForwardKinematics(model, data, qk)
        assert np.abs(data.oMf[frame].translation[:2] - tip).max() < 1e-9


@pytest.mark.slow
def test_dp_as_a_scheme_from_the_command_line(tmp_path, scene_file, capsys):
    """``--scheme dp`` runs the oracle like any scheme: its motion, recorded at every path point,
    on the path; with a target beyond its best clearance it exits 4 and says so."""
    from redundancy.cli import main

    out = tmp_path / "dp"
    assert main(["run", "thesis_horizontal", "--scheme", "dp", "--out", str(out), "--quiet", "--no-figures"]) == 0
    import json

    summary = json.loads((out / "summary.json").read_text())
    assert summary["scheme"] == "dp" and summary["min_clearance"] > 0.5 and summary["path_followed"]
    assert summary["min_clearance"] == pytest.approx(summary["dp_best_clearance"], abs=1e-6)
    data = read_config("thesis_horizontal")
    data["scheme"] = {"name": "dp", "clearance_target": 0.8}
    code = main(["run", str(scene_file(data)), "--out", str(tmp_path / "dp2"), "--quiet", "--no-figures"])
    err = capsys.readouterr().err
    assert code == 4 and "clearance target 0.8 not reached" in err


@pytest.mark.parametrize(
    "scheme, field",
    [
        ({"name": "dp"}, "scheme.name"),  # the Panda with a position task: 4 redundant DOF
        ({"name": "dp", "dp": {"parameter_joint": "elbow"}}, "scheme.dp.parameter_joint"),
        ({"name": "dp", "dp": {"resolution": 1}}, "scheme.dp.resolution"),
    ],
)
def test_dp_refuses_what_it_cannot_do_in_one_line(scheme, field, tmp_path, scene_file, capsys):
    from redundancy.cli import main

    data = read_config("panda_line_sphere")
    if scheme.get("dp"):
        data["robot"]["task"] = ["x", "y", "z", "rx", "ry", "rz"]
    data["scheme"] = scheme
    code = main(["run", str(scene_file(data)), "--out", str(tmp_path / "o"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and field in err and len(err.strip().splitlines()) == 1, err
