"""``dp``: the exhaustive oracle for one redundant DOF, as a scheme (redundancy.schemes.dp.oracle).

It finds, over the discretised self-motion, the motion from q0 (with ``q0: free``, from any
start on path point 0: the Result's ``free_start`` says which) that maximises the minimum
clearance along the path (and among those the least sum |dq|^2), so it answers whether a
clearance target is reachable at all (up to grid resolution and, on 7-DOF arms, the IK branches
it tracks). The result is that motion, recorded at every path point like any rollout; with a
clearance target it is marked met or not (exit 4 when not).
"""

from __future__ import annotations

import time

from ...errors import ExitCode, SolveError
from ...solver.results import Result
from ...solver.rollout import replay
from ...solver.sections import ClearanceTargetRecord, DPRecord, FreeStartRecord
from ...tolerances import TOLERANCES
from ..base import Progress, Scheme
from .oracle import DPSolution, solve_dp

__all__ = ["DynamicProgramming"]

#: how a free start is chosen, for the record (``Result.free_start``)
BY = "dp's first layer: every IK solution of path point 0 in its graph"


class DynamicProgramming(Scheme):
    """Dynamic programming over the self-motion (Ferrentino et al.'s DP redundancy resolution):
    ``max over motions of min_k clearance(q_k)``, then ``min sum_k |q_{k+1} - q_k|^2``, over
    nodes exactly on the path, inside the joint limits, joined where every joint's change is
    within its step bound (the problem's step and speed limits at the path's timing, and
    ``scheme.dp``: resolution, max_joint_step_deg, parameter_joint). Its graph cannot hold an
    acceleration limit (it couples three path points): the verdict checks it and says where."""

    name = "dp"

    def record(self) -> dict:
        d = self.settings.dp
        return {
            "resolution": d.resolution,
            "max_joint_step": d.max_joint_step,
            "parameter_joint": d.parameter_joint,
            "clearance_target": self.settings.clearance_target,
        }

    def oracle(self, problem) -> DPSolution:
        """The oracle's whole answer (graph sizes, best clearance, where the graph breaks)."""
        d = self.settings.dp
        return solve_dp(
            problem,
            resolution=d.resolution,
            max_joint_step=d.max_joint_step,
            parameter_joint=d.parameter_joint,
            starts=problem.free_starts or None,
        )

    def solve(self, problem, *, progress: Progress | None = None) -> Result:
        start = time.perf_counter()
        solution = self.oracle(problem)
        free = bool(problem.free_starts)
        if not solution.feasible:
            raise SolveError(
                f"dp: no motion from {'any start' if free else 'q0'} reaches path point "
                f"{solution.break_point} with joint steps <= {solution.max_joint_step:.4g} rad "
                f"(grid of {solution.resolution})",
                exit_code=ExitCode.TARGET_NOT_MET,
            )
        if free:  # the start its motion took
            problem = problem.with_start(solution.trajectory[0])
        result = Result(
            self.name,
            problem,
            replay(problem, solution.trajectory),
            converged=True,
            path_tolerance=TOLERANCES.path_followed * problem.reach,
            wall_time_s=time.perf_counter() - start,
            settings=self.record(),
        )
        result.dp = DPRecord(
            solution.method, solution.parameter, solution.best_clearance, int(solution.grid_sizes.sum()), solution.cost
        )
        if free:
            result.free_start = FreeStartRecord(problem.q0.tolist(), int(solution.grid_sizes[0]), BY)
        target = self.settings.clearance_target
        if target is not None:
            result.target = ClearanceTargetRecord(target, bool(solution.reachable(target)))
        return result
