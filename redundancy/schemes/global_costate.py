"""The thesis' global scheme: a null-space motion driven by a costate found by shooting."""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from ..errors import NonFiniteRollout
from ..kinematics.state import task_error_jacobian
from ..solver.costs import CostModel, make_cost
from ..solver.evaluate import StepState
from ..solver.results import Result
from ..solver.rollout import rollout
from ..solver.shooting import RolloutOutcome, ShootingReport, shoot
from .base import Progress, Scheme

__all__ = ["GlobalCostate", "CostateDynamics", "START_SCALES", "STEP_ITERATIONS", "INFLUENCE_WIDENING"]

#: with a clearance target, the weight scales tried in turn when the shooting at 1 fails
START_SCALES = (1.0, 0.25, 1.0 / 16, 1.0 / 64)
#: Newton iterations allowed a continuation step (the first shooting has max_iterations): one
#: that needs more is better split into shorter steps
STEP_ITERATIONS = 25
#: a second attempt with the influence distance times this, when the first misses the target
#: and the distance was chosen (redundancy.schemes.defaults)
INFLUENCE_WIDENING = 2.0


@dataclasses.dataclass(eq=False)
class CostateDynamics:
    """One rollout's step of the global scheme, at fixed weights ``Q`` (the continuation's
    current scale): eq. (32) and eq. (26) discretised as the thesis' program does::

        dq          = J_e+ (x_target - x_e(q)) + h (I - J_e+ J_e) R1^-1 sum_j J_kj^T lambda_j
        lambda_j'   = lambda_j + h dl/dx_kj

    With ``hessians`` a list, each step appends A_k = J_k R1^-1 J_k^T (eqs. 66-68) for the
    influence-matrix shooting."""

    robot: object  #: the RobotModel (task rows, for d(task error)/dq)
    Q: np.ndarray  #: diag of Q1 in force, per row of x_k
    R_inv: np.ndarray  #: 1 / diag of R1, per joint
    cost: CostModel
    limits: object | None = None
    hessians: list | None = None

    def __post_init__(self) -> None:
        self.rows = self.robot.point_rows
        self.rows_whole = bool(np.array_equal(self.rows, np.arange(3)))  # x, y, z: no copy to make

    def _stacked(self, state: StepState) -> np.ndarray:
        jacobian = state.proximity.jacobian
        if self.rows_whole:
            return jacobian.reshape(-1, state.q.size)
        return jacobian[:, self.rows, :].reshape(-1, state.q.size)  # (P p) x nv

    def step(self, state: StepState, costate: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        Jk = self._stacked(state)
        inv = state.inverse
        dq = inv.pinv @ state.error + state.dt * (inv.null_projector @ (self.R_inv * (Jk.T @ costate)))
        if self.limits is not None:
            dq = self.limits.correct(state.q, dq, inv.null_projector)
        rate = self.cost.rate(state.proximity, self.rows, self.Q)
        if self.hessians is not None:
            self.hessians.append((Jk * self.R_inv) @ Jk.T)
        return dq, costate + state.dt * rate.reshape(-1)

    def step_jacobian(self, state: StepState, costate: np.ndarray):
        """d(dq, lambda')/d(q, lambda): (dq'/dq, dq'/dlambda, dlambda'/dq); dlambda'/dlambda = I."""
        Jk, rows = self._stacked(state), self.rows
        inv, der, h = state.inverse, state.derivatives, state.dt
        n = state.q.size
        z = self.R_inv * (Jk.T @ costate)
        dJk = der.pairs.jacobian  # (P, n_i, p, n)
        if not self.rows_whole:
            dJk = dJk[:, :, rows, :]
        P, p = dJk.shape[0], dJk.shape[2]
        # dz[i] = R^-1 sum_a dJk[a, i]^T lambda_a (a over the stacked pair rows)
        dz = self.R_inv[None, :] * (costate @ dJk.transpose(0, 2, 1, 3).reshape(P * p, n * n)).reshape(n, n)
        d_error = task_error_jacobian(self.robot, state.error, state.jacobian)
        Fqq = (np.eye(n) + (der.pinv @ state.error).T + inv.pinv @ d_error
               + h * ((der.null_projector @ z).T + inv.null_projector @ dz.T))
        Fql = h * (inv.null_projector @ (self.R_inv[:, None] * Jk.T))
        if self.limits is not None:
            dq = inv.pinv @ state.error + h * (inv.null_projector @ z)
            Fqq, Fql = self.limits.correction_jacobian(state.q, dq, inv.null_projector,
                                                       der.null_projector, Fqq, Fql)
        Flq = h * self.cost.rate_derivative(state.proximity, der.pairs, rows, self.Q).reshape(-1, n)
        return Fqq, Fql, Flq

    def terminal(self, final: StepState, weight: float, size: int):
        """lambda_f = -w dl/dx_k(t1) (eq. A.1-4b with h = w l) and, when derivatives are there,
        d lambda_f / dq (size x nv); (zeros, None) without a terminal weight."""
        if weight == 0.0:
            return np.zeros(size), None
        lam_f = -weight * self.cost.rate(final.proximity, self.rows, self.Q).reshape(-1)
        if final.derivatives is None:
            return lam_f, None
        D = self.cost.rate_derivative(final.proximity, final.derivatives.pairs, self.rows, self.Q)
        return lam_f, -weight * D.reshape(size, -1)


class GlobalCostate(Scheme):
    """Khadem's global obstacle-avoidance scheme, one costate block per collidable pair j.

    Joint velocity, eq. (32):  ``qdot = J_e+ xdot_e + (I - J_e+ J_e) R1^-1 sum_j J_kj^T lambda_j``
    Costate, eq. (26):         ``lambda_j' = dl/dx_kj`` (``-Q1 (x_kj - c_j)`` for the quadratic cost)
    Boundary, eq. (23):        ``lambda(t1) = 0``, or ``-w dl/dx_k(t1)`` with a terminal weight w
                               (eq. A.1-4b with h = w l)

    discretised by :class:`CostateDynamics`, with one step per path segment (integrator
    ``one-step``) or several and a projection onto the path (``exact``, see
    redundancy.solver.rollout); lambda(t0) comes from :func:`redundancy.solver.shooting.shoot`.

    With ``clearance_target`` the weights are raised along a continuation in log scale (from
    the first of START_SCALES whose shooting converges), in steps of ``growth``: each shooting starts from lambda0 predicted by the last two solutions
    (lambda0 / scale extrapolated linearly); a shooting that fails is tried once more with
    undamped Newton (it crosses valleys of |residual| the line search stops in), then its step is
    halved (down to growth^(1/16)); an easy one (<= 4 iterations) lengthens the step; until the minimum clearance
    along the path reaches the target or the scale reaches ``max_weight_scale``; then
    ``refinements`` bisections find the smallest scale that still meets the target.
    """

    name = "global-costate"

    def __init__(self, settings=None, *, limits=None, chosen: list[str] | None = None) -> None:
        super().__init__(settings, limits=limits)
        if self.settings.Q is None or self.settings.cost is None:  # weights left to the product
            raise ValueError("GlobalCostate needs complete settings: build it with make_scheme(problem)")
        self.chosen = list(chosen or [])  #: the settings chosen by redundancy.schemes.defaults

    def record(self) -> dict:
        s, sh = self.settings, self.settings.shooting
        return {"Q": list(s.Q), "R": None if s.R is None else list(s.R), "cost": s.cost,
                "influence_distance": s.influence_distance,
                "integrator": s.integrator, "substeps": s.steps_per_segment,
                "method": sh.method, "sensitivities": sh.sensitivities if sh.method.startswith("newton") else None,
                "tol": sh.tol, "max_iterations": sh.max_iterations,
                "terminal_weight": s.terminal_weight, "clearance_target": s.clearance_target,
                "joint_limits": None if self.limits is None else {"margin": self.limits.margin},
                "chosen": self.chosen}

    def costate_size(self, problem) -> int:
        return problem.proximity.size * len(problem.robot.point_rows)

    def dynamics(self, problem, *, scale: float = 1.0, hessians: list | None = None) -> CostateDynamics:
        """The step at the weights ``scale`` x Q (for one rollout of ``problem``)."""
        s = self.settings
        R = np.ones(problem.robot.nv) if s.R is None else np.asarray(s.R, dtype=float)
        Q = np.asarray(s.Q, dtype=float)
        return CostateDynamics(problem.robot, Q if scale == 1.0 else scale * Q, 1.0 / R,
                               make_cost(s.cost, influence_distance=s.influence_distance),
                               self.limits, hessians)

    def _shoot(self, problem, scale: float, guess: np.ndarray, progress: Progress | None, *,
               line_search: bool | None = None, max_iterations: int | None = None) -> ShootingReport:
        s, sh = self.settings, self.settings.shooting
        line_search = sh.line_search if line_search is None else line_search
        max_iterations = sh.max_iterations if max_iterations is None else min(max_iterations, sh.max_iterations)
        if progress is not None and hasattr(progress, "describe") and s.clearance_target is not None:
            progress.describe(f"{problem.name} {self.name} Q x{scale:.3g}")
        dt = problem.path.dt / s.steps_per_segment
        size = self.costate_size(problem)

        def run(lambda0: np.ndarray, jacobian: bool) -> RolloutOutcome:
            hessians = [] if sh.method == "influence" else None
            dynamics = self.dynamics(problem, scale=scale, hessians=hessians)
            try:
                out = rollout(problem, dynamics, integrator=s.integrator, substeps=s.steps_per_segment,
                              costate0=lambda0, sensitivities=jacobian)
            except NonFiniteRollout as exc:  # a wild lambda0 threw the arm to non-finite values
                return RolloutOutcome(np.full(size, np.inf), failure=str(exc))
            lam_t1 = out.trajectory.costate[-1]
            lam_f, d_lam_f = dynamics.terminal(out.final_state, s.terminal_weight, size)
            residual_jacobian = None
            if jacobian:
                sens = out.sensitivity
                residual_jacobian = sens.costate - (d_lam_f @ sens.q if d_lam_f is not None else 0.0)
            return RolloutOutcome(lam_t1 - lam_f, lam_t1, residual_jacobian,
                                  None if hessians is None else np.array(hessians), dt,
                                  payload=out.trajectory)

        return shoot(run, guess, method=sh.method, sensitivities=sh.sensitivities, tol=sh.tol,
                     max_iterations=max_iterations, fd_step=sh.fd_step,
                     line_search=line_search, progress=progress)

    def solve(self, problem, *, progress: Progress | None = None) -> Result:
        """The continuation below; when it misses the target and the influence distance was
        chosen by the product (not given), once more with it widened by INFLUENCE_WIDENING (the
        push then starts farther from the obstacle, which leads the continuation past the folds
        where the first one ends); the better of the two, ``attempts`` saying what each gave."""
        start = time.perf_counter()
        result = self._continuation(problem, progress)
        if result.extra.get("clearance_target_met") is not False or "influence_distance" not in self.chosen:
            return result
        s = self.settings
        wider = GlobalCostate(dataclasses.replace(s, influence_distance=INFLUENCE_WIDENING * s.influence_distance),
                              limits=self.limits, chosen=self.chosen)
        attempts = [result]
        try:
            attempts.append(wider._continuation(problem, progress))
        except NonFiniteRollout:
            pass
        best = max(attempts, key=lambda r: (bool(r.extra["clearance_target_met"]), r.converged, r.min_clearance))
        best.extra["attempts"] = [{"influence_distance": r.settings["influence_distance"],
                                   "clearance_target_met": r.extra["clearance_target_met"],
                                   "converged": r.converged, "min_clearance": r.min_clearance,
                                   "wall_time_s": r.wall_time_s} for r in attempts]
        best.wall_time_s = time.perf_counter() - start
        return best

    def _continuation(self, problem, progress: Progress | None) -> Result:
        start = time.perf_counter()
        s = self.settings
        lambda0 = s.shooting.lambda0
        guess = np.zeros(self.costate_size(problem)) if lambda0 is None else np.asarray(lambda0, dtype=float)
        target = s.clearance_target
        start_scale = 1.0
        report = self._shoot(problem, start_scale, guess, progress)
        history = [_continuation_entry(start_scale, report)]
        # with a target, a first shooting that fails starts the continuation lower: at small
        # weights the push is small and the extremal near least norm's (lambda = 0 at Q = 0)
        while target is not None and not report.converged and start_scale > START_SCALES[-1] * (1 + 1e-12):
            start_scale = next(v for v in START_SCALES if v < start_scale * (1 - 1e-12))
            report = self._shoot(problem, start_scale, guess * start_scale, progress)
            history.append(_continuation_entry(start_scale, report))
        best_scale, best = start_scale, report
        accepted = [(np.log(start_scale), report)] if report.converged else []  # (log scale, report)
        below, tried = None, 1.0  # the largest scale known short of the target; the largest tried
        step, smallest = np.log(s.growth), np.log(s.growth) / 16
        top = np.log(s.max_weight_scale)
        while target is not None and accepted and _min_clearance(accepted[-1][1]) < target \
                and accepted[-1][0] < top - 1e-12:
            below = (float(np.exp(accepted[-1][0])), accepted[-1][1])
            trial_log = min(accepted[-1][0] + step, top)
            scale = float(np.exp(trial_log))
            tried = max(tried, scale)
            guess = _predict(accepted, trial_log)
            report = self._shoot(problem, scale, guess, progress, max_iterations=STEP_ITERATIONS)
            if not report.converged and s.shooting.line_search:
                # past a valley of |residual| the globalised steps cannot cross: undamped Newton
                history.append(_continuation_entry(scale, report))
                report = self._shoot(problem, scale, guess, progress, line_search=False,
                                     max_iterations=STEP_ITERATIONS)
            history.append(_continuation_entry(scale, report))
            if report.converged:
                accepted.append((trial_log, report))
                if _min_clearance(report) > _min_clearance(best) or not best.converged:
                    best_scale, best = scale, report
                if report.iterations <= 4:  # easy: take longer steps
                    step = min(1.5 * step, 2.0 * np.log(s.growth))
            else:  # a shooting that fails at a step too long: halve it, from the last solution
                step /= 2.0
                if step < smallest:
                    break
        reached = target is not None and best.converged and _min_clearance(best) >= target
        if reached and below is not None:
            # bisect (in log scale) between the last scale short of the target and the first
            # that reaches it: the smallest weights that meet the target
            low, high = below[0], best_scale
            for _ in range(s.refinements):
                middle = float(np.sqrt(low * high))
                trial = self._shoot(problem, middle, best.lambda0 * middle / best_scale, progress,
                                    max_iterations=STEP_ITERATIONS)
                history.append(_continuation_entry(middle, trial))
                if trial.converged and _min_clearance(trial) >= target:
                    high, best_scale, best = middle, middle, trial
                else:
                    low = middle
        scale = tried
        if best.outcome.payload is None:
            raise NonFiniteRollout(f"{self.name}: no finite rollout from lambda0 = {guess.tolist()} "
                                   f"({best.message})")
        extra = {}
        if target is not None:
            met = best.converged and _min_clearance(best) >= target
            extra = {"clearance_target": target, "clearance_target_met": bool(met),
                     "weight_scale": float(best_scale), "weight_scale_tried": float(scale),
                     "weights": (best_scale * np.asarray(s.Q)).tolist(), "continuation": history}
        result = Result(self.name, problem, best.outcome.payload, converged=best.converged,
                        path_tolerance=self.path_tolerance(problem), shooting=best,
                        wall_time_s=time.perf_counter() - start, settings=self.record())
        result.extra.update(extra)
        return result


def _predict(accepted: list, trial_log: float) -> np.ndarray:
    """lambda0 at log scale ``trial_log`` from the converged ones: lambda0 / scale (the costate
    grows with the weights) extrapolated linearly in log scale from the last two, or held."""
    ell1, r1 = accepted[-1]
    g1 = r1.lambda0 / np.exp(ell1)
    if len(accepted) > 1:
        ell0, r0 = accepted[-2]
        g1 = g1 + (g1 - r0.lambda0 / np.exp(ell0)) * (trial_log - ell1) / (ell1 - ell0)
    return np.exp(trial_log) * g1


def _min_clearance(report: ShootingReport) -> float:
    """The smallest clearance along the report's trajectory; -inf when no rollout was finite."""
    trajectory = report.outcome.payload
    if trajectory is None:
        return float("-inf")
    c = trajectory.clearance
    return float(c.min()) if c.size else float("inf")


def _continuation_entry(scale: float, report: ShootingReport) -> dict:
    clearance = _min_clearance(report)
    return {"weight_scale": float(scale), "converged": bool(report.converged),
            "iterations": int(report.iterations), "rollouts": int(report.rollouts),
            "min_clearance": clearance if np.isfinite(clearance) else None}
