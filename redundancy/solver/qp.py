"""The library's one quadratic program: ``min 1/2 x^T P x`` s.t. ``A x = b``, ``G x <= h``,
``lb <= x <= ub``, by daqp through qpsolvers (qp-dampers' step, the verdict's task check)."""

from __future__ import annotations

import numpy as np

__all__ = ["solve_qp", "SOLVER"]

SOLVER = "daqp"  #: the QP solver, through qpsolvers


def solve_qp(P, A, b, G=None, h=None, lb=None, ub=None) -> np.ndarray | None:
    """The QP's solution, or None when daqp finds none (infeasible)."""
    import qpsolvers  # here: it imports scipy.sparse (seconds under load), which nothing else needs

    problem = qpsolvers.Problem(P, np.zeros(P.shape[0]), G, h, A, b, lb, ub)
    solution = qpsolvers.solve_problem(problem, solver=SOLVER)
    if not solution.found or solution.x is None or not np.all(np.isfinite(solution.x)):
        return None
    return np.asarray(solution.x, dtype=float)
