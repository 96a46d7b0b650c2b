"""An exhaustive oracle for problems with one redundant degree of freedom: dynamic programming
over the discretised self-motion (in the spirit of Ferrentino et al.'s DP redundancy resolution,
2021-2023).

At every path point k = 0..N the self-motion (the configurations that put the end-effector
exactly on path point k) is sampled on a grid of a redundancy parameter:

* the planar 3R arm with a position task ``[x, y]`` (three revolute z joints, planar joint
  placements): closed form. The parameter is phi, the absolute angle of the last link (world,
  rad), ``resolution`` values over one turn starting at its value at q0; the wrist point is
  ``tip - l3 (cos phi, sin phi)`` and the 2-link inverse kinematics gives both elbow branches
  (up to 2 nodes per phi). Link lengths and angle offsets come from the model's joint and
  frame placements. Per path point the grid also gets the phi where the elbow is straight or
  folded (the ends of the two branches, where they meet: the only way from one to the other)
  and is halved wherever two neighbouring nodes of a branch are more than ``node_spacing``
  apart in joint space (near those ends the joints move fast with phi), so the graph does not
  depend on ``resolution`` much;
* any other chain with ``nv = m + 1`` (a 7-DOF arm with a pose task ``[x, y, z, rx, ry, rz]``;
  the planar arm too, with ``parameter_joint``): the parameter is the value of one joint
  (``parameter_joint``; default: the joint whose Jacobian column, removed, leaves the m x m
  Jacobian at q0 best conditioned), ``resolution`` values over its limits (through q0's
  value); the other m joints are solved by damped Newton on the task error
  (redundancy.schemes.dp.ik: position error and world rotation vector ``log3(R_des R^T)``,
  batched over a layer's seeds) by continuation (redundancy.schemes.dp.continuation): at k = 0
  from q0 and from ``seeds`` random configurations, each swept along the grid from its
  neighbour's solution; at k + 1 each node is seeded from the node of the same grid value at k,
  continued by its last step where it has one (``q_k + (q_k - q_{k-1})``: a first-order
  prediction, fewer Newton evaluations a node than from q_k, to the same graph),
  grid values left empty are filled from their neighbours at k + 1, every branch end is tried
  one grid value on (a branch whose domain grew into a value another branch holds), and
  ``reseeds`` random configurations look for branches that enter the limits mid-path (each new
  branch is swept along the grid). Branches closer than 1e-6 rad (max norm) are one; a branch is
  followed up to ``track_margin`` beyond the limits (its nodes there are seeds, not graph
  nodes). **This is exhaustive over the IK branches it tracks, not over all of them** (a 7-DOF
  arm has up to 16 per parameter value): branches no seed reaches are missed, so its "not
  reachable" is a statement about the tracked branches only (four times the default ``seeds``
  and ``reseeds`` add a few nodes where the refinement differs and no branch that changes the
  best clearance: ``tests/test_dp.py``). As for the planar arm, the grid of each path point is
  halved (up to 3 times, up to 4 times as many values) where neighbouring nodes are more than
  ``node_spacing`` apart; the values added stay for the later path points.

Nodes outside the joint limits are dropped. The start is the problem's q0 alone (layer 0 has
the one node q0), so the oracle answers "reachable from the given start"; with a free start
(``starts``: ``q0: free``) layer 0 holds every node of path point 0 (the continuation's also
seeded from those starts), so it answers "reachable from some start" and its motion begins at
the start it took. Consecutive nodes are
joined when every joint's change is within its step bound (:func:`step_bounds`: the problem's
step and speed limits at the path's timing, the bounds every scheme keeps, so dp and the other
schemes agree on what is feasible; acceleration couples three path points and is left to the
verdict); joints whose limits span a full turn or more
are circular (steps wrapped into [-pi, pi], node values kept within pi of q0, the trajectory
unwrapped from q0 and checked against the limits afterwards: ``joint_limit_violation``).

The clearance of a node is the smallest signed distance (coal, GJK tolerance 1e-9) over the
problem's (link, obstacle) pairs, with moving obstacles placed at c(t_k). Edges are
computed within the joint step of the parameter joint only (``banded_step_costs``: a
continuation layer is sorted on it). The search (:func:`redundancy.schemes.dp.graph.maximin_path`)
maximises the minimum clearance along the path and, among the motions within
``clearance_tolerance`` of the best, minimises ``sum_k |q_{k+1} - q_k|^2``. Between path
points nothing is checked (as for every scheme of this package).

Every motion of the graph is a real one (nodes on the path points: to rounding in closed form,
to 1e-10 reach and 1e-10 rad by Newton; inside the limits; steps within ``max_joint_step``), so
``best_clearance`` is a certified lower bound on the best minimum clearance achievable at the
path points; the grid (and, for the continuation, the branches tracked) keep it from being an
upper bound: ``reachable(d) == False`` means "not with this graph". Finer grids usually, not
always, give more (the continuation grids of two resolutions are not nested).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ...model.distance_queries import DistanceQueries
from ...tolerances import TOLERANCES
from .continuation import continuation_layers, parameter_grid
from .graph import TWO_PI, JointSpace, banded_step_costs, maximin_path, planar_layer, step_costs, wrap
from .ik import HeldJointIK

__all__ = ["DPSolution", "solve_dp", "step_bounds", "node_clearance", "planar_geometry"]

DEFAULT_STEP_ARM = np.radians(7.0)  #: default max_joint_step for the continuation method (rad)
DEFAULT_STEP_PLANAR = np.radians(15.0)  #: default max_joint_step for the planar arm (rad)
#: the most edges (summed M_k x M_{k+1}) whose costs are kept between maximin_path's two passes
#: (32 MB; the planar grids: 0.4 M at 72 values); beyond it they are computed once per pass
KEPT_EDGES = 4_000_000


@dataclass(eq=False)
class DPSolution:
    """The result of :func:`solve_dp`. Clearances in model units, joint values in rad."""

    feasible: bool  #: False: no motion joins the start (q0, or a free start's layer 0) to the last path point
    #: (N+1, nv) the motion (circular joints unwrapped from q0); None if infeasible
    trajectory: np.ndarray | None
    #: the best minimum clearance over all motions of the graph (-inf if infeasible)
    best_clearance: float
    #: the minimum clearance of ``trajectory`` (>= best_clearance - clearance_tolerance)
    min_clearance: float
    clearance: np.ndarray | None  #: (N+1,) clearance at each path point of the motion
    cost: float  #: sum_k |q_{k+1} - q_k|^2 of the motion (rad^2)
    grid_sizes: np.ndarray  #: (N+1,) nodes per path point in the graph (1 at k = 0: q0, unless the start is free)
    break_point: int | None  #: infeasible: the first path point no motion from the start reaches
    method: str  #: "planar" (closed form) or "continuation"
    parameter: str  #: "phi" (planar) or the parameter joint's name
    resolution: int
    max_joint_step: float  #: rad, the largest of the joints' step bounds
    clearance_tolerance: float
    joint_limit_violation: float  #: rad, largest excursion of the trajectory beyond its limits
    wall_time_s: float
    #: per path point, the graph's nodes (M_k, nv), their clearances (M_k,), their parameter
    #: values (M_k,) and branch labels (M_k,) (planar: elbow sign +-1; continuation: 0, 1, ...)
    layers: list[np.ndarray] = field(repr=False, default_factory=list)
    layer_clearance: list[np.ndarray] = field(repr=False, default_factory=list)
    layer_parameter: list[np.ndarray] = field(repr=False, default_factory=list)
    layer_branch: list[np.ndarray] = field(repr=False, default_factory=list)

    def reachable(self, target: float) -> bool:
        """Whether some motion from q0 keeps every clearance >= ``target`` (model units)."""
        return bool(self.feasible and self.best_clearance >= target)


# --- clearance ---------------------------------------------------------------------------------
class _Clearance:
    """Own GeometryData over the geometry model of the pairs the verdict checks (every link with
    every obstacle, and the self pairs: Problem.checked); min signed distance over them (exact;
    costly pairs where the broad phase cannot rule them out: redundancy.model.distance_queries)."""

    def __init__(self, problem) -> None:
        problem = problem.checked()
        proximity = problem.proximity
        self.model = problem.robot.model
        self.data = self.model.createData()
        gm = proximity.geometry_model
        self.gm = gm
        self.gd = pin.GeometryData(gm)  # after every pair exists
        for request in self.gd.distanceRequests:
            request.gjk_tolerance = 1e-9
        self.obstacles = [
            (gid, ob) for ob, ids in zip(problem.obstacles, proximity.obstacle_geometry_ids) for gid in ids
        ]  # every piece of each obstacle
        self.queries = DistanceQueries(
            gm,
            self.gd,
            [p.collision_pairs for p in proximity.pairs],
            moving=[gid for gid, ob in self.obstacles if ob.moving],
            margin=TOLERANCES.broad_phase * problem.reach,
            broad_phase=proximity.broad_phase,
        )

    def __call__(self, q: np.ndarray, t: float) -> float:
        return float(self.layer(q[None, :], t)[0])

    def layer(self, qs: np.ndarray, t: float) -> np.ndarray:
        """The clearance at each of ``qs`` (M, nq), all at time ``t`` (the obstacles placed once)."""
        if not self.queries.size:
            return np.full(len(qs), np.inf)
        placed = [(gid, ob.placement(t)) for gid, ob in self.obstacles]
        out = np.empty(len(qs))
        for n, q in enumerate(qs):
            pin.updateGeometryPlacements(self.model, self.data, self.gm, self.gd, q)
            for gid, placement in placed:
                self.gd.oMg[gid] = placement
            out[n] = self.queries.least()
        return out


def node_clearance(problem, q: np.ndarray, t: float = 0.0) -> float:
    """The smallest signed distance (model units) over the checked pairs at q and time t."""
    return _Clearance(problem)(np.asarray(q, dtype=float), t)


# --- kinematics ----------------------------------------------------------------------------------
def planar_geometry(problem):
    """(p1, lengths, betas, alphas) of a planar 3R chain with a task [x, y], or None."""
    robot, model = problem.robot, problem.robot.model
    if model.nv != 3 or list(robot.task_rows) != [0, 1] or model.njoints != 4:
        return None
    for j in (1, 2, 3):
        if model.joints[j].shortname() != "JointModelRZ" or model.parents[j] != j - 1:
            return None
        if abs(model.jointPlacements[j].rotation[2, 2] - 1.0) > 1e-12:
            return None
    frame = model.frames[robot.ee_frame_id]
    if frame.parentJoint != 3:
        return None
    vectors = [model.jointPlacements[2].translation, model.jointPlacements[3].translation, frame.placement.translation]
    lengths = np.array([np.hypot(v[0], v[1]) for v in vectors])
    if np.any(lengths <= 0.0):
        return None
    betas = np.array([np.arctan2(v[1], v[0]) for v in vectors])
    alphas = np.array(
        [
            np.arctan2(model.jointPlacements[j].rotation[1, 0], model.jointPlacements[j].rotation[0, 0])
            for j in (1, 2, 3)
        ]
    )
    return model.jointPlacements[1].translation[:2].copy(), lengths, betas, alphas


# --- the oracle --------------------------------------------------------------------------------
def step_bounds(problem, max_joint_step: float | None, default: float) -> np.ndarray:
    """The largest change of each joint between path points (rad): with the problem's limits
    on, min(its step bound, its speed limit x dt) (redundancy.model.limits: the bounds every
    scheme keeps), and ``max_joint_step`` below that if given; with ``limits: off``,
    ``max_joint_step`` or ``default`` for every joint."""
    limits = problem.limits
    if not limits.enforced:
        return np.full(problem.robot.nv, default if max_joint_step is None else float(max_joint_step))
    bounds = limits.step_speed(problem.path.dt) * problem.path.dt
    if max_joint_step is not None:
        bounds = np.minimum(bounds, float(max_joint_step))
    if not np.all(np.isfinite(bounds)):
        bounds = np.where(np.isfinite(bounds), bounds, default)
    return bounds


def _planar_layers(
    geometry, joints: JointSpace, targets: np.ndarray, resolution: int, spacing: float, *, free: bool = False
):
    """:func:`solve_dp`'s layers on the planar arm, over phi: (layers, their phi, their branch),
    layer 0 = {q0}, or (``free``) the whole self-motion at path point 0."""
    layers, params, branches = [joints.q0[None, :].copy()], [], []
    betas = geometry[2]
    theta = np.cumsum(geometry[3] + joints.q0)
    phi0 = theta[2] + betas[2]
    phi = phi0 + TWO_PI * np.arange(resolution) / resolution
    params.append(np.array([phi0]))
    branches.append(np.array([1 if wrap(theta[1] + betas[1] - theta[0] - betas[0]) >= 0 else -1]))
    if free:
        layers[0], params[0], branches[0] = planar_layer(geometry, targets[0, :2], phi, joints, spacing)
    for k in range(1, len(targets)):
        q, ph, br = planar_layer(geometry, targets[k, :2], phi, joints, spacing)
        layers.append(q), params.append(ph), branches.append(br)
    return layers, params, branches


def _branch_layers(
    problem,
    joints: JointSpace,
    parameter_joint: str | None,
    resolution: int,
    spacing: float,
    *,
    seeds: int,
    reseeds: int,
    max_branches: int,
    track_margin: float,
    starts=None,
):
    """:func:`solve_dp`'s layers by continuation over the parameter joint j: (j, its name, layers,
    their q[j], their branch), layer 0 = {q0} (or, with ``starts``, the continuation's nodes of
    path point 0, explored from them too), the nodes beyond the joint limits dropped."""
    robot = problem.robot
    nv, N = robot.model.nv, len(problem.path.targets) - 1
    task = HeldJointIK(problem)
    names = robot.joint_names
    if parameter_joint is None:
        j = task.best_conditioned_joint(joints.q0)
    elif parameter_joint in names:
        j = names.index(parameter_joint)
    else:
        raise ValueError(f"unknown joint {parameter_joint!r}; joints: {', '.join(names)}")
    parameter = names[j]
    values = parameter_grid(joints, j, resolution)
    grid = continuation_layers(
        task.newton,
        joints,
        j,
        values,
        N + 1,
        seeds=seeds,
        reseeds=reseeds,
        max_branches=max_branches,
        track_margin=track_margin,
        spacing=spacing,
        starts=starts or (),
    )
    fixed = starts is None  # layer 0 = {q0}; else the continuation's, as every later one
    layers, params, branches = (
        ([joints.q0[None, :].copy()], [np.array([joints.q0[j]])], [np.array([0])]) if fixed else ([], [], [])
    )
    for layer in grid[1 if fixed else 0 :]:
        qs = np.array([q for slot in layer.slots for q in slot]).reshape(-1, nv)
        ps = np.array([value for value, slot in zip(layer.values, layer.slots) for _ in slot])
        bs = np.array([b for slot in layer.slots for b in range(len(slot))], dtype=int)
        inside = joints.inside(qs)
        layers.append(qs[inside]), params.append(ps[inside]), branches.append(bs[inside])
    return j, parameter, layers, params, branches


def solve_dp(  # long: the checks, the layers and their clearances, the two passes sharing kept step costs
    problem,
    *,
    resolution: int = 360,
    max_joint_step: float | None = None,
    parameter_joint: str | None = None,
    clearance_tolerance: float | None = None,
    node_spacing: float | None = None,
    seeds: int = 8,
    reseeds: int = 2,
    max_branches: int = 8,
    track_margin: float = 0.5,
    starts=None,
) -> DPSolution:
    """The motion along the problem's path, from q0, that maximises the minimum clearance, by
    dynamic programming over the discretised self-motion (see the module docstring).

    ``resolution``: grid values of the redundancy parameter per path point (planar: phi over
    one turn, 360 -> 1 deg; continuation: the parameter joint's range). ``max_joint_step``
    (rad): the largest joint change between consecutive path points, below the problem's own
    bounds (:func:`step_bounds`: its step and speed limits; with ``limits: off``, default 15 deg
    for the planar arm, 7 deg otherwise). ``parameter_joint``: the joint whose value parameterises the
    self-motion (forces the continuation method, also on the planar arm; default: best
    conditioned at q0). ``clearance_tolerance`` (model units, default 1e-6 reach): motions
    within it of the best minimum clearance count as optimal, and the one with the least
    ``sum |dq|^2`` is returned. ``node_spacing`` (rad, default the largest step bound / 4): the grid
    is refined towards neighbouring nodes this close. ``seeds``, ``reseeds``,
    ``max_branches``, ``track_margin``: continuation only, the random start configurations at
    k = 0 and at every later path point, the branches kept per grid value, and how far (rad)
    beyond the joint limits a branch is still tracked (as a seed, not a node) in case it comes
    back. ``starts``: a free start (configurations on path point 0, q0 among them): layer 0 is
    every node of path point 0, not q0 alone, and the motion begins at the node it takes. Returns
    a :class:`DPSolution` (infeasible, with ``break_point``, if no motion joins the start to the
    last path point); raises ValueError for a problem without exactly one redundant DOF or an
    unknown ``parameter_joint``.

    The planar default step, 15 deg, is about what the thesis' own motions take (its global
    costate scheme steps up to 7.2, 15.3 and 11.5 deg on its horizontal, vertical and diagonal
    paths; the first segment of the horizontal path cannot be done below about 6.5 deg).

    Recurrence (layers k = 0..N, layer 0 = {q0} or, with ``starts``, path point 0's nodes; c = node
    clearance)::

        b_0(i) = c_0(i),   b_{k+1}(j) = min(c_{k+1}(j), max_{i: |q_j - q_i|_inf <= step} b_k(i))
        V* = max_j b_N(j);  then least sum |dq|^2 over motions through nodes with c >= V* - tol
    """
    started = time.perf_counter()
    if track_margin < 0:
        raise ValueError("track_margin must be >= 0")
    robot = problem.robot
    m, nv = len(robot.task_rows), robot.model.nv
    if nv != m + 1:
        raise ValueError(f"dp needs exactly one redundant DOF: {nv} joints, {m} task rows")
    if resolution < 2:
        raise ValueError("resolution must be >= 2")
    joints = JointSpace(robot.lower_limits, robot.upper_limits, problem.q0)
    targets = problem.path.targets
    N = len(targets) - 1
    times = problem.path.times
    reach = problem.reach
    tol = 1e-6 * reach if clearance_tolerance is None else float(clearance_tolerance)
    planar = planar_geometry(problem)
    geometry = planar if parameter_joint is None else None
    bounds = step_bounds(problem, max_joint_step, DEFAULT_STEP_ARM if planar is None else DEFAULT_STEP_PLANAR)
    step = float(bounds.max())
    spacing = step / 4.0 if node_spacing is None else float(node_spacing)
    if geometry is not None:
        method, parameter = "planar", "phi"
        layers, params, branches = _planar_layers(
            geometry, joints, targets, resolution, spacing, free=starts is not None
        )
    else:
        method = "continuation"
        j, parameter, layers, params, branches = _branch_layers(
            problem,
            joints,
            parameter_joint,
            resolution,
            spacing,
            seeds=seeds,
            reseeds=reseeds,
            max_branches=max_branches,
            track_margin=track_margin,
            starts=starts,
        )
    clear = _Clearance(problem)
    layer_clearance = [clear.layer(layer, times[k]) for k, layer in enumerate(layers)]
    sizes = np.array([len(layer) for layer in layers])
    common = dict(
        grid_sizes=sizes,
        method=method,
        parameter=parameter,
        resolution=resolution,
        max_joint_step=step,
        clearance_tolerance=tol,
        layers=layers,
        layer_clearance=layer_clearance,
        layer_parameter=params,
        layer_branch=branches,
    )

    def infeasible(k):
        return DPSolution(
            False,
            None,
            -np.inf,
            -np.inf,
            None,
            np.inf,
            break_point=k,
            joint_limit_violation=0.0,
            wall_time_s=time.perf_counter() - started,
            **common,
        )

    kept = {} if np.dot(sizes[:-1], sizes[1:]) <= KEPT_EDGES else None

    def costs(k):  # M_k x M_{k+1}: kept from the first pass to the second where small, else computed per pass
        if kept is not None and k in kept:
            return kept.pop(k)
        if method == "continuation":  # the layers are sorted on the parameter joint j
            cost = banded_step_costs(layers[k], layers[k + 1], j, max_step=bounds, circular=joints.circular)
        else:
            cost = step_costs(layers[k], layers[k + 1], max_step=bounds, circular=joints.circular)
        if kept is not None:
            kept[k] = cost
        return cost

    best = maximin_path(layer_clearance, costs, tol=tol)  # stops at the first unreachable point
    if not best.feasible:
        return infeasible(best.break_layer)
    chosen = np.array([layers[k][i] for k, i in enumerate(best.nodes)])
    trajectory = chosen.copy()
    for k in range(N):  # unwrap the circular joints from q0
        trajectory[k + 1] = trajectory[k] + joints.difference(trajectory[k], chosen[k + 1])
    violation = float(np.max(np.maximum(joints.lower - trajectory, trajectory - joints.upper).clip(0.0)))
    clearance = np.array([layer_clearance[k][i] for k, i in enumerate(best.nodes)])
    return DPSolution(
        True,
        trajectory,
        best.bottleneck,
        float(clearance.min()),
        clearance,
        best.cost,
        break_point=None,
        joint_limit_violation=violation,
        wall_time_s=time.perf_counter() - started,
        **common,
    )
