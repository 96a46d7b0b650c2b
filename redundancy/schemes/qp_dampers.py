"""One QP per step with NEO's velocity dampers (Haviland and Corke 2021)."""

from __future__ import annotations

import numpy as np

from ..errors import InfeasibleStep
from ..settings import SchemeSettings
from ..solver.evaluate import StepState
from ..solver.limits import JointLimitGuard
from .local import LocalScales, LocalScheme, clearance_gradients

__all__ = ["QPDampers", "SOLVER"]

SOLVER = "daqp"  #: the QP solver, through qpsolvers


class QPDampers(LocalScheme):
    """Per step of h seconds (J. Haviland and P. Corke, "NEO: A novel expeditious optimisation
    algorithm for reactive motion control of manipulators", IEEE RA-L 6(2), 2021: its velocity
    dampers in a minimum-norm QP without NEO's task slack and manipulability term)::

        min_dq  1/2 |dq|^2
        s.t.    J_e dq = e                                      (the task, exactly)
                -g_j dq <= r (d_j - d_s)                        every pair with d_j < d_i
                lower + m - q <= dq <= upper - m - q            (joint position limits)
                |dq_i| <= max_step                              (a trust region, 0.3 rad)
                |dq_i| <= v_max,i h                             (with local.velocity_limits)

    g_j = -n_j^T J_kj is pair j's clearance gradient and r = min(gain h, 1), so a damper row lets
    the clearance fall by at most the fraction r of its excess over the stopping distance d_s per step (and
    demands it rise when d_j < d_s): NEO's ``xi = gain (d_i - d_s)``, model units per second, with
    gain defaulting to 10 / T. m is ``joint_limits.margin`` when joint limits are asked for, else
    0; these bounds replace the null-space correction of the other schemes. Velocity limits are
    off by default: the thesis' scenes run on a pseudo-time (19 ms paths) where the URDF's
    velocity limits exclude every step. The trust region keeps the dampers' linearisation honest:
    without it a QP can swing a link through an obstacle between two path points (planar problem
    8 of the shipped set: 1.3 rad in one step, the clearance between the points -0.64).

    Solved with daqp through qpsolvers. A QP without a solution raises
    :class:`~redundancy.errors.InfeasibleStep` naming the path segment, the time and which
    constraints exclude the task (the bounds, the dampers or only both together), never relaxed.
    """

    name = "qp-dampers"
    GAIN = 10.0

    def __init__(self, settings: SchemeSettings | None = None, *, limits: JointLimitGuard | None = None,
                 scales: LocalScales | None = None, chosen: list[str] | None = None,
                 bounds: tuple[np.ndarray, np.ndarray, np.ndarray | None] | None = None) -> None:
        super().__init__(settings, limits=limits, scales=scales, chosen=chosen)
        #: (lower, upper, velocity or None): joint bounds (rad or m) and limits (per s)
        self.bounds = bounds

    def for_problem(self, problem) -> "QPDampers":
        base = super().for_problem(problem)
        robot = problem.robot
        margin = self.limits.margin if self.limits is not None else 0.0
        lower = np.where(np.isfinite(robot.lower_limits), robot.lower_limits + margin, -np.inf)
        upper = np.where(np.isfinite(robot.upper_limits), robot.upper_limits - margin, np.inf)
        velocity = None
        if base.scales.velocity_limits:
            v = np.asarray(robot.model.velocityLimit, dtype=float)
            velocity = np.where((v > 0) & np.isfinite(v), v, np.inf)
        return QPDampers(self.settings, limits=self.limits, scales=base.scales, chosen=base.chosen,
                         bounds=(lower, upper, velocity))

    def step(self, state: StepState, costate: np.ndarray | None) -> tuple[np.ndarray, None]:
        sc, snapshot = self._scales(), state.proximity
        if self.bounds is None:
            raise InfeasibleStep(f"{self.name} has no joint bounds: build it with make_scheme(problem)")
        n = len(state.q)
        lower, upper, velocity = self.bounds
        lb, ub = lower - state.q, upper - state.q
        if velocity is not None:
            lb, ub = np.maximum(lb, -velocity * state.dt), np.minimum(ub, velocity * state.dt)
        lb, ub = np.maximum(lb, -sc.max_step), np.minimum(ub, sc.max_step)  # finite: the trust region
        near = np.flatnonzero(snapshot.clearance < sc.influence)
        G = h = None
        if near.size:
            G = -clearance_gradients(snapshot)[near]
            h = self._rate(state) * (snapshot.clearance[near] - sc.stopping)
        dq = _solve(np.eye(n), state.jacobian, state.error, G, h, lb, ub)
        if dq is None:
            raise InfeasibleStep(self._diagnosis(state, G, h, lb, ub, near))
        return dq, None

    def _diagnosis(self, state, G, h, lb, ub, near) -> str:
        n = len(state.q)
        bounds_alone = _solve(np.eye(n), state.jacobian, state.error, None, None, lb, ub) is not None
        dampers_alone = G is None or _solve(np.eye(n), state.jacobian, state.error, G, h, None, None) is not None
        if not bounds_alone:
            why = ("the joint bounds (limits, max_step, velocity limits) exclude the task step"
                   + ("" if dampers_alone else " (and so do the dampers)"))
        elif not dampers_alone:
            why = f"the velocity dampers of {near.size} pair(s) exclude the task step"
        else:
            why = "the joint bounds and the velocity dampers together exclude the task step"
        return (f"{self.name}: the QP of the step from path point {state.k} (t = {state.t:.6g} s) is "
                f"infeasible: {why}")


def _solve(P, A, b, G, h, lb, ub) -> np.ndarray | None:
    """The QP's solution, or None when daqp finds none (infeasible)."""
    import qpsolvers  # here: it imports scipy.sparse (seconds under load), which nothing else needs

    problem = qpsolvers.Problem(P, np.zeros(P.shape[0]), G, h, A, b, lb, ub)
    solution = qpsolvers.solve_problem(problem, solver=SOLVER)
    if not solution.found or solution.x is None or not np.all(np.isfinite(solution.x)):
        return None
    return np.asarray(solution.x, dtype=float)
