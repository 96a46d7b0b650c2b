"""The thesis' global scheme: a null-space motion driven by a costate found by shooting."""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from ..costs import CostModel, ThesisCost
from ..errors import SolveError
from ..results import Result
from ..rollout import StepState, rollout
from ..shooting import RolloutOutcome, shoot
from .base import Progress, Scheme

__all__ = ["GlobalCostate"]


class GlobalCostate(Scheme):
    """Khadem's global obstacle-avoidance scheme, one costate block per collidable pair j.

    Joint velocity, eq. (32):  ``qdot = J_e+ xdot_e + (I - J_e+ J_e) R1^-1 sum_j J_kj^T lambda_j``
    Costate, eq. (26):         ``lambda_j' = dl/dx_kj`` (``-Q1 (x_kj - c_j)`` for the thesis' cost)
    Boundary, eq. (23):        ``lambda(t1) = 0``, or ``-w dl/dx_k(t1)`` with a terminal weight w
                               (eq. A.1-4b with h = w l)

    discretised per step of length h as the thesis' program does (appendix C):

        dq          = J_e+ (x_target - x_e(q)) + h (I - J_e+ J_e) R1^-1 sum_j J_kj^T lambda_j
        lambda_j'   = lambda_j + h dl/dx_kj

    with one step per path segment (integrator ``thesis``) or several and a projection onto the
    path (``exact``, see redundancy.rollout); lambda(t0) comes from
    :func:`redundancy.shooting.shoot`. ``Q`` has one entry per row of x_k (the task's position
    rows), ``R`` one per joint; ``cost`` is a :mod:`redundancy.costs` model.

    With ``clearance_target`` the weights are raised along a continuation, Q <- growth Q
    (lambda0 warm-started, scaled alike), until the minimum clearance along the path reaches
    the target or the scale passes ``max_weight_scale``; then ``refinements`` bisections find
    the smallest scale that still meets the target.
    """

    name = "global-costate"

    def __init__(self, *, Q: Sequence[float], R: Sequence[float], cost: CostModel | None = None,
                 integrator: str = "thesis", substeps: int = 1, limits=None,
                 method: str = "newton", sensitivities: str = "exact", tol: float = 1e-10,
                 max_iterations: int = 50, fd_step: float = 1e-6, line_search: bool = True,
                 lambda0: Sequence[float] | None = None, terminal_weight: float = 0.0,
                 clearance_target: float | None = None, growth: float = 1.5,
                 max_weight_scale: float = 1e3, refinements: int = 4) -> None:
        self.Q = np.asarray(Q, dtype=float)
        self.R_inv = 1.0 / np.asarray(R, dtype=float)
        self.cost = cost or ThesisCost()
        self.integrator, self.substeps, self.limits = integrator, substeps, limits
        self.method, self.sensitivities, self.tol = method, sensitivities, tol
        self.max_iterations, self.fd_step, self.line_search = max_iterations, fd_step, line_search
        self.lambda0 = None if lambda0 is None else np.asarray(lambda0, dtype=float)
        self.terminal_weight = float(terminal_weight)
        self.clearance_target, self.growth, self.max_weight_scale = clearance_target, growth, max_weight_scale
        self.refinements = refinements
        self._weights = self.Q  # the Q of the rollout being run (continuation scales it)
        self._hessians: list[np.ndarray] | None = None
        self._rows_seen, self._rows_whole = None, False  # the last rows seen, and if they are x, y, z

    def settings(self) -> dict:
        return {"Q": self.Q.tolist(), "R": (1.0 / self.R_inv).tolist(), "cost": self.cost.name,
                "influence_distance": getattr(self.cost, "influence_distance", None),
                "integrator": self.integrator, "substeps": self.substeps,
                "method": self.method, "sensitivities": self.sensitivities if self.method == "newton" else None,
                "tol": self.tol, "max_iterations": self.max_iterations,
                "terminal_weight": self.terminal_weight, "clearance_target": self.clearance_target,
                "joint_limits": None if self.limits is None else {"margin": self.limits.margin}}

    def costate_size(self, problem) -> int:
        return problem.proximity.size * len(problem.robot.point_rows)

    def bind(self, problem) -> "GlobalCostate":
        """Fix the sizes of ``problem`` (rows of x_k, costate size) for :meth:`step`."""
        self._robot = problem.robot
        self._rows = problem.robot.point_rows
        self._size = self.costate_size(problem)
        self._weights = self.Q
        return self

    # --- one step and its Jacobian ------------------------------------------------------------
    def _stacked(self, state: StepState) -> tuple[np.ndarray, np.ndarray]:
        rows = self._rows
        jacobian = state.proximity.jacobian
        if rows is not self._rows_seen:  # rows [0, 1, 2] in order: every row, no copy to make
            self._rows_seen, self._rows_whole = rows, np.array_equal(rows, np.arange(jacobian.shape[1]))
        if self._rows_whole:
            return rows, jacobian.reshape(-1, state.q.size)
        return rows, jacobian[:, rows, :].reshape(-1, state.q.size)  # (P p) x nv

    def step(self, state: StepState, costate: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        rows, Jk = self._stacked(state)
        inv = state.inverse
        dq = inv.pinv @ state.error + state.dt * (inv.null_projector @ (self.R_inv * (Jk.T @ costate)))
        if self.limits is not None:
            dq = self.limits.correct(state.q, dq, inv.null_projector)
        rate = self.cost.rate(state.proximity, rows, self._weights)
        if self._hessians is not None:
            self._hessians.append((Jk * self.R_inv) @ Jk.T)
        return dq, costate + state.dt * rate.reshape(-1)

    def step_jacobian(self, state: StepState, costate: np.ndarray):
        """d(dq, lambda')/d(q, lambda): (dq'/dq, dq'/dlambda, dlambda'/dq); dlambda'/dlambda = I."""
        rows, Jk = self._stacked(state)
        inv, der, h = state.inverse, state.derivatives, state.dt
        n = state.q.size
        z = self.R_inv * (Jk.T @ costate)
        dJk = der.pairs.jacobian  # (P, n_i, p, n)
        if not self._rows_whole:
            dJk = dJk[:, :, rows, :]
        P, p = dJk.shape[0], dJk.shape[2]
        # dz[i] = R^-1 sum_a dJk[a, i]^T lambda_a (a over the stacked pair rows)
        dz = self.R_inv[None, :] * (costate @ dJk.transpose(0, 2, 1, 3).reshape(P * p, n * n)).reshape(n, n)
        d_error = self._robot.task_error_jacobian(state.error, state.jacobian)
        Fqq = (np.eye(n) + (der.pinv @ state.error).T + inv.pinv @ d_error
               + h * ((der.null_projector @ z).T + inv.null_projector @ dz.T))
        Fql = h * (inv.null_projector @ (self.R_inv[:, None] * Jk.T))
        if self.limits is not None:
            dq = inv.pinv @ state.error + h * (inv.null_projector @ z)
            Fqq, Fql = self.limits.correction_jacobian(state.q, dq, inv.null_projector,
                                                       der.null_projector, Fqq, Fql)
        Flq = h * self.cost.rate_derivative(state.proximity, der.pairs, rows, self._weights).reshape(-1, n)
        return Fqq, Fql, Flq

    # --- solving ------------------------------------------------------------------------------
    def _terminal(self, final: StepState) -> tuple[np.ndarray, np.ndarray | None]:
        """lambda_f = -w dl/dx_k(t1) and, if derivatives are there, d lambda_f / dq (dim x nv)."""
        if self.terminal_weight == 0.0:
            return np.zeros(self._size), None
        w = self.terminal_weight
        lam_f = -w * self.cost.rate(final.proximity, self._rows, self._weights).reshape(-1)
        if final.derivatives is None:
            return lam_f, None
        D = self.cost.rate_derivative(final.proximity, final.derivatives.pairs, self._rows, self._weights)
        return lam_f, -w * D.reshape(self._size, -1)

    def _shoot(self, problem, guess: np.ndarray, progress: Progress | None):
        if progress is not None and hasattr(progress, "describe") and self.clearance_target is not None:
            scale = float(self._weights[0] / self.Q[0])
            progress.describe(f"{problem.name} {self.name} Q x{scale:.3g}")
        dt = problem.path.dt / (self.substeps if self.integrator == "exact" else 1)

        def run(lambda0: np.ndarray, jacobian: bool) -> RolloutOutcome:
            self._hessians = [] if self.method == "thesis" else None
            try:
                out = rollout(problem, self, costate0=lambda0, sensitivities=jacobian)
            except SolveError:  # a wild lambda0 threw the arm to non-finite values
                self._hessians = None
                return RolloutOutcome(np.full(self._size, np.inf))
            hessians, self._hessians = self._hessians, None
            lam_t1 = out.trajectory.costate[-1]
            lam_f, d_lam_f = self._terminal(out.final_state)
            residual_jacobian = None
            if jacobian:
                sens = out.sensitivity
                residual_jacobian = sens.costate - (d_lam_f @ sens.q if d_lam_f is not None else 0.0)
            return RolloutOutcome(lam_t1 - lam_f, lam_t1, residual_jacobian,
                                  None if hessians is None else np.array(hessians), dt,
                                  payload=out.trajectory)

        return shoot(run, guess, method=self.method, sensitivities=self.sensitivities, tol=self.tol,
                     max_iterations=self.max_iterations, fd_step=self.fd_step,
                     line_search=self.line_search, progress=progress)

    def solve(self, problem, *, progress: Progress | None = None) -> Result:
        start = time.perf_counter()
        self.bind(problem)
        guess = np.zeros(self._size) if self.lambda0 is None else self.lambda0
        scale = 1.0
        report = self._shoot(problem, guess, progress)
        history = [_continuation_entry(scale, report)]
        best_scale, best = scale, report
        target = self.clearance_target
        below = None  # the largest scale known to fall short of the target
        while (target is not None and report.converged and _min_clearance(report) < target
               and scale * self.growth <= self.max_weight_scale * (1 + 1e-12)):
            below = (scale, report)
            scale *= self.growth
            self._weights = scale * self.Q
            report = self._shoot(problem, report.lambda0 * self.growth, progress)
            history.append(_continuation_entry(scale, report))
            if report.converged and (not best.converged or _min_clearance(report) > _min_clearance(best)):
                best_scale, best = scale, report
        reached = target is not None and best.converged and _min_clearance(best) >= target
        if reached and below is not None:
            # bisect (in log scale) between the last scale short of the target and the first
            # that reaches it: the smallest weights that meet the target, within growth^(1/16)
            low, high = below[0], best_scale
            for _ in range(self.refinements):
                middle = np.sqrt(low * high)
                self._weights = middle * self.Q
                trial = self._shoot(problem, best.lambda0 * middle / best_scale, progress)
                history.append(_continuation_entry(middle, trial))
                if trial.converged and _min_clearance(trial) >= target:
                    high, best_scale, best = middle, middle, trial
                else:
                    low = middle
            scale = max(scale, best_scale)
        self._weights = self.Q
        if best.outcome.payload is None:
            raise SolveError(f"{self.name}: no finite rollout from lambda0 = {guess.tolist()}")
        settings = self.settings()
        extra = {}
        if target is not None:
            met = best.converged and _min_clearance(best) >= target
            extra = {"clearance_target": target, "clearance_target_met": bool(met),
                     "weight_scale": float(best_scale), "weight_scale_tried": float(scale),
                     "weights": (best_scale * self.Q).tolist(), "continuation": history}
        result = Result(self.name, problem, best.outcome.payload, converged=best.converged,
                        shooting=best, wall_time_s=time.perf_counter() - start, settings=settings)
        result.extra.update(extra)
        return result


def _min_clearance(report) -> float:
    c = report.outcome.payload.clearance
    return float(c.min()) if c.size else float("inf")


def _continuation_entry(scale: float, report) -> dict:
    return {"weight_scale": float(scale), "converged": bool(report.converged),
            "iterations": int(report.iterations), "min_clearance": _min_clearance(report)}
