"""The thesis' global scheme: a null-space motion driven by a costate found by shooting."""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from ...errors import NonFiniteRollout
from ...solver.adjoint import CostEvaluation, evaluate_cost
from ...solver.costs import make_cost, pair_influence
from ...solver.results import Result, WarmStart
from ...solver.rollout import rollout
from ...solver.shooting import RolloutOutcome, ShootingReport, shoot
from ..base import Progress, Scheme
from .active_set import applies as active_set_applies, continuation_on_active_pairs
from .continuation import (
    FIRST_ITERATIONS,
    FIRST_ORDER_SCALE,
    INTERMEDIATE_TOL,
    TANGENT_AIM,
    TANGENT_ITERATIONS,
    TANGENT_MAX_STEP,
    TANGENT_MIN_STEP,
    TANGENT_STEPS,
    FirstSolutions,
    attempt_variants,
    check_seen,
    continuation_entry,
    first_order_costate,
    fit_warm_start,
    min_clearance,
    predict,
    tangent,
    warm_record,
    warm_savings,
)
from .dp_start import oracle_phase
from .dynamics import CostateDynamics
from .effort import meets_target
from .motion import motion_controls, own_cost, recorded_motion
from .race import Outrun, Race
from .starts import ATTEMPT_BUDGET, MOTION_START, motion_attempt

__all__ = ["GlobalCostate", "CostateDynamics", "START_SCALES", "STEP_ITERATIONS", "INFLUENCE_WIDENING",
           "WARM_ITERATIONS"]

#: with a clearance target, the weight scales tried in turn when the shooting at 1 fails
START_SCALES = (1.0, 0.25, 1.0 / 16, 1.0 / 64)
#: Newton iterations allowed a continuation step (the first shooting has max_iterations): one
#: that needs more is better split into shorter steps
STEP_ITERATIONS = 25
#: updates a warm start gets before the cold start takes over (one from a problem a little way
#: off converges in a few Broyden updates; one that stalls in a valley is better started afresh)
WARM_ITERATIONS = 10
#: a second attempt with the influence distance times this, when the first misses the target
#: and the distance was chosen (redundancy.schemes.defaults)
INFLUENCE_WIDENING = 2.0


class GlobalCostate(Scheme):
    """Khadem's global obstacle-avoidance scheme, one costate block per collidable pair j.

    Joint velocity, eq. (32):  ``qdot = J_e+ xdot_e + (I - J_e+ J_e) R1^-1 sum_j J_kj^T lambda_j``
    Costate, eq. (26):         ``lambda_j' = dl/dx_kj`` (``-Q1 (x_kj - c_j)`` for the quadratic cost)
    Boundary, eq. (23):        ``lambda(t1) = 0``, or ``-w dl/dx_k(t1)`` with a terminal weight w
                               (eq. A.1-4b with h = w l)

    discretised by :class:`CostateDynamics`, with one step per path segment (integrator
    ``one-step``) or several and a projection onto the path (``exact``, see
    redundancy.solver.rollout); lambda(t0) comes from :func:`redundancy.solver.shooting.shoot`.

    With ``clearance_target`` the weights are raised along a continuation in log scale, first
    along the tangent of the curve of extremals, then in fixed steps (redundancy.schemes.costate.continuation
    says how); where the library chose the weights, costates only for the pairs that come near
    (redundancy.schemes.costate.active_set).
    """

    name = "global-costate"

    def __init__(self, settings=None, *, limits=None, chosen: list[str] | None = None, watch=None,
                 effort=None) -> None:
        super().__init__(settings, limits=limits)
        if self.settings.Q is None or self.settings.cost is None or self.settings.shooting.method is None:
            raise ValueError("GlobalCostate needs complete settings: build it with make_scheme(problem)")
        self.chosen = list(chosen or [])  #: the settings chosen by redundancy.schemes.defaults
        self.untuned = "Q" in self.chosen  #: the library chose the weights: the untuned path's rules
        self.watch = watch  #: watch(report, scale) on each converged shooting (schemes.costate.active_set)
        self.effort = effort  #: the attempt's effort, counted at each shooting (schemes.costate.race)
        self.history_so_far: list[dict] = []  #: the running continuation's record, as it grows
        self.recording = False  #: each rollout's dynamics record its motion (RolloutOutcome.motion)

    def record(self) -> dict:
        s, sh = self.settings, self.settings.shooting
        return {"Q": list(s.Q), "R": None if s.R is None else list(s.R), "cost": s.cost,
                "influence_distance": s.influence_distance, "integrator": s.integrator, "substeps": s.steps_per_segment,
                "method": sh.method, "sensitivities": sh.sensitivities if sh.method.startswith("newton") else None,
                "tol": sh.tol, "max_iterations": sh.max_iterations, "terminal_weight": s.terminal_weight,
                "clearance_target": s.clearance_target, "effort_budget": s.effort_budget, "chosen": self.chosen}

    def costate_size(self, problem) -> int:
        return problem.proximity.size * len(problem.robot.point_rows)

    def dynamics(self, problem, *, scale: float = 1.0, hessians: list | None = None) -> CostateDynamics:
        """The step at the weights ``scale`` x Q (for one rollout of ``problem``)."""
        s = self.settings
        R = np.ones(problem.robot.nv) if s.R is None else np.asarray(s.R, dtype=float)
        Q = np.asarray(s.Q, dtype=float)
        influence = None if s.influence_distance is None else pair_influence(problem.proximity, s.influence_distance)
        return CostateDynamics(problem.robot, Q if scale == 1.0 else scale * Q, 1.0 / R,
                               make_cost(s.cost, influence_distance=influence),
                               self.limits, hessians, controls=[] if self.recording else None)

    def controls(self, problem, lambda0: np.ndarray, *, scale: float = 1.0, cheapest: bool = True) -> np.ndarray:
        """The alphas (one per rollout step) of the rollout from ``lambda0`` at the weights
        ``scale`` x Q: the motion as redundancy.solver.adjoint parametrises it; eq. (31)'s
        ``R1^-1 J_k^T lambda``, made the cheapest with the same N alpha unless not ``cheapest``."""
        dynamics = recorded_motion(self, problem, lambda0, scale)[1]
        return motion_controls(dynamics, problem.robot.nv)[0 if cheapest else 1]

    def cost(self, problem, alphas: np.ndarray, *, scale: float = 1.0, gradient: bool = False) -> CostEvaluation:
        """The discrete cost (redundancy.solver.adjoint.evaluate_cost) of the motion with
        ``alphas`` at the weights ``scale`` x Q: this scheme's cost, also the direct scheme's."""
        s = self.settings
        dynamics = self.dynamics(problem, scale=scale)
        return evaluate_cost(problem, alphas, Q=dynamics.Q, R=1.0 / dynamics.R_inv, cost=dynamics.cost,
                             integrator=s.integrator, substeps=s.steps_per_segment,
                             terminal_weight=s.terminal_weight, limits=self.limits, gradient=gradient)

    def _shoot(self, problem, scale: float, guess: np.ndarray, progress: Progress | None, *,
               line_search: bool | None = None, max_iterations: int | None = None, jacobian: np.ndarray | None = None,
               method: str | None = None, tol: float | None = None, outcome=None) -> ShootingReport:
        s, sh = self.settings, self.settings.shooting
        line_search = sh.line_search if line_search is None else line_search
        max_iterations = sh.max_iterations if max_iterations is None else min(max_iterations, sh.max_iterations)
        if progress is not None and hasattr(progress, "describe") and s.clearance_target is not None:
            progress.describe(f"{problem.name} {self.name} Q x{scale:.3g}")
        run = self.residual_map(problem, scale=scale)
        if self.effort is not None:  # counted rollout by rollout (schemes.costate.race)
            run = self.effort.counted(run, substeps=s.steps_per_segment)
        report = shoot(run, guess, method=method or sh.method,
                       sensitivities=sh.sensitivities, tol=sh.tol if tol is None else max(tol, sh.tol),
                       max_iterations=max_iterations, fd_step=sh.fd_step,
                       line_search=line_search, progress=progress, jacobian=jacobian, outcome=outcome)
        if self.watch is not None:
            self.watch(report, scale)
        return report

    def residual_map(self, problem, *, scale: float = 1.0):
        """run(lambda0, jacobian) -> RolloutOutcome: one rollout at the weights ``scale`` x Q,
        as the shooting sees it (with a clearance target, the Jacobian comes with the
        continuation's tangent data: d residual / d log s and d min clearance)."""
        s, sh = self.settings, self.settings.shooting
        dt = problem.path.dt / s.steps_per_segment
        size = self.costate_size(problem)

        def run(lambda0: np.ndarray, jacobian: bool) -> RolloutOutcome:
            hessians = [] if sh.method == "influence" else None
            dynamics = self.dynamics(problem, scale=scale, hessians=hessians)
            with_tangent = jacobian and s.clearance_target is not None  # the continuation's tangent too
            along = [] if with_tangent else None
            try:
                out = rollout(problem, dynamics, integrator=s.integrator, substeps=s.steps_per_segment,
                              costate0=lambda0, sensitivities=jacobian, scale_column=with_tangent, along=along)
            except NonFiniteRollout as exc:  # a wild lambda0 threw the arm to non-finite values
                return RolloutOutcome(np.full(size, np.inf), failure=str(exc))
            lam_t1 = out.trajectory.costate[-1]
            lam_f, d_lam_f = dynamics.terminal(out.final_state, s.terminal_weight, size)
            residual_jacobian, extra = None, None
            if jacobian:
                sens = out.sensitivity
                residual_jacobian = sens.costate - (d_lam_f @ sens.q if d_lam_f is not None else 0.0)
            if with_tangent:  # d residual / d log s (lambda_f grows with the weights too), d min clearance
                residual_jacobian, d_residual = residual_jacobian[:, :size], residual_jacobian[:, size] - lam_f
                clearance = out.trajectory.target_clearance
                if clearance.size:
                    k, j = np.unravel_index(np.argmin(clearance), clearance.shape)
                    S_q, gradients = along[k]
                    extra = {"d_residual": d_residual, "clearance": float(clearance[k, j]),
                             "d_clearance": gradients[j] @ S_q}
            return RolloutOutcome(lam_t1 - lam_f, lam_t1, residual_jacobian,
                                  None if hessians is None else np.array(hessians), dt, payload=out.trajectory,
                                  jacobian_extra=extra, motion=(out, dynamics) if self.recording else None)

        return run

    def solve(self, problem, *, progress: Progress | None = None,
              warm_start: Result | WarmStart | None = None) -> Result:
        """The continuation below and, where the library chose the settings, more attempts that
        change only what it chose, raced over the cores (redundancy.schemes.costate.race; the first to
        meet the target on the race's timeline of effort wins): on the planar arm a start fitted
        to dp's motion first (oracle_start), a start fitted to a local scheme's motion
        (motion_start), the influence distance widened by INFLUENCE_WIDENING, then lambda0 = 0
        and DEFAULT_SUBSTEPS. Where none meets it, the best; ``attempts`` says what each tried
        and gave, ``attempt_won`` which won; past the ``effort_budget`` none begins or steps on.

        ``warm_start`` (a previous result of a problem with the same pairs, or a WarmStart): the
        first shooting starts from its lambda(t0) and, with a clearance target, at its weight
        scale and influence distance; if that shooting fails, the cold start follows.
        ``extra["warm_start"]`` says what was used, ``extra["rollouts_total"]`` counts every
        attempt's (``jacobian_rollouts_total``: with sensitivities, about 4 plain ones each)."""
        start = time.perf_counter()
        # the robot's self pairs are pushed where the library chose the weights (the bounded cost, its
        # active set); where Q is given it weighs x_k - c of an obstacle (eq. 19): they are only checked
        problem = problem.with_self_pairs() if self.untuned else problem
        warm, note = fit_warm_start(warm_start, problem, self.costate_size(problem))
        s = settings = self.settings
        if (warm is not None and warm.influence_distance and "influence_distance" in self.chosen
                and s.clearance_target is not None and warm.influence_distance != s.influence_distance):
            settings = dataclasses.replace(s, influence_distance=warm.influence_distance)
        first = "first order" if self.untuned and s.shooting.lambda0 is None else "lambda0 given"
        variants = attempt_variants(s, self.chosen, self.costate_size(problem), INFLUENCE_WIDENING, first,
                                    MOTION_START) if settings is s and s.clearance_target is not None else []
        seen = FirstSolutions()  # an attempt whose first solution repeats an earlier one's stops there

        def attempt(settings_, begin, effort, seen_) -> Result:  # one of the others, in its process
            other = GlobalCostate(settings_, limits=self.limits, chosen=self.chosen, effort=effort)
            if begin == MOTION_START:
                return motion_attempt(other, problem, seen_)
            return other._continuation(problem, None, seen=seen_)

        race = Race(attempt, variants, seen, cores=s.start_processes, unit_substeps=settings.steps_per_segment,
                    first_round=2 if variants and variants[0][1] == MOTION_START else 1,  # and the next
                    budgets={MOTION_START: ATTEMPT_BUDGET}, deadline=s.effort_budget)
        scheme = GlobalCostate(settings, limits=self.limits, chosen=self.chosen, effort=race.counted_effort)
        try:
            phase, missed = oracle_phase(scheme, problem) if warm is None and variants else (None, None)
            if phase is not None:  # dp's motion gave a start that met the target, before any other began
                phase.wall_time_s = time.perf_counter() - start
                return race.stamp(phase)
            records, phase_missed = (missed.pop("continuation"), missed.pop("result")) if missed else ([], None)
            if warm is None:  # the motion start beside this one (a warm start is short: it waits, as the others)
                race.begin()
            try:
                result = scheme._continuation(problem, progress, warm, seen=None if warm else seen)
                if records:  # the dp phase's (redundancy.schemes.costate.dp_start), before it
                    result.extra["continuation"] = records + result.extra["continuation"]
                race.first_effort.settle(result)
                if warm_start is not None:
                    result.extra["warm_start"] = {**note, **result.extra.get("warm_start", {})}
            except Outrun as exc:  # another start met the target before
                result = str(exc)
            if not variants or not (race.started or race.offsets or not meets_target(result)):
                return race.stamp(result)
            outcomes = race.finish(problem, progress)
        finally:
            race.stop()
        best = race.stamp(race.answer(result, outcomes, [("warm start" if warm else first, settings)]
                                      + [(begin, st) for st, begin in variants], missed=phase_missed))
        best.extra["attempts"][:0] = [missed] if missed else []  # its effort is the first attempt's too
        if warm_start is not None:
            best.extra["warm_start"] = result.extra["warm_start"] if isinstance(result, Result) else note
        best.wall_time_s = time.perf_counter() - start
        return best

    def _continuation(self, problem, progress: Progress | None, warm: WarmStart | None = None, *,  # noqa: C901, PLR0912, PLR0915  one continuation: its stages (warm, first, lower scales, tangent, fixed steps, bisection, polish) share its history and best and accepted solutions; split, each would take and return them all
                      first: tuple | None = None, every_pair: bool = False, with_cost: bool = True,
                      seen: FirstSolutions | None = None, single: bool = False) -> Result:
        """The continuation over ``problem``'s pairs if ``every_pair``, else over its active set
        (redundancy.schemes.costate.active_set) where that applies; ``first``: (lambda0 / scale, its record
        or None[, scale]), the first-order costate when already known, or a start at its own
        scale (redundancy.schemes.costate.starts), which is ``single``: its first shooting (or the
        warm one) is the answer or none is, with no lower START_SCALES, no cold start, no steps;
        ``with_cost``: the cost reported; ``seen``: the solve's first solutions (check_seen)."""
        single = single or (first is not None and len(first) > 2)
        if not every_pair and warm is None and active_set_applies(self, problem):
            return continuation_on_active_pairs(self, problem, progress, seen, first=first)
        start, s = time.perf_counter(), self.settings
        lambda0, target, start_scale = s.shooting.lambda0, s.clearance_target, 1.0
        guess = np.zeros(self.costate_size(problem)) if lambda0 is None else np.asarray(lambda0, dtype=float)
        history, warm_note = [], {}
        self.history_so_far = history
        first_iterations = FIRST_ITERATIONS if self.untuned else None  # a failing one: lower weights
        spent = self.effort.spent if self.effort is not None else lambda: False  # the budget: no further step
        if warm is not None:  # from the previous solution: its lambda0 and (with a target) its scale
            warm_scale = float(warm.weight_scale) if target is not None else 1.0
            # with the previous solution's Jacobian: Broyden's updates from it (a plain rollout each)
            jacobian = warm.jacobian if np.shape(warm.jacobian) == (warm.lambda0.size,) * 2 else None
            report = self._shoot(problem, warm_scale, warm.lambda0, progress, max_iterations=WARM_ITERATIONS,
                                 jacobian=jacobian, method=None if jacobian is None else "newton-broyden")
            history.append(continuation_entry(warm_scale, report, "warm"))
            warm_note = warm_record(warm_scale, report)
            if report.converged:
                start_scale = warm_scale
        if warm is None or not (report.converged or single):
            warm_report = report if warm is not None else None
            if lambda0 is None and self.untuned:  # the costate to first order in the weights, or a start's
                guess, entry, *fitted = first or first_order_costate(
                    self.residual_map(problem, scale=FIRST_ORDER_SCALE), FIRST_ORDER_SCALE, guess.size)
                history += [entry] if entry else []
                start_scale = fitted[0] if fitted else start_scale
            report = self._shoot(problem, start_scale, guess * start_scale, progress,
                                 tol=self._loose(guess * start_scale), max_iterations=first_iterations)
            history.append(continuation_entry(start_scale, report))
            if warm_report is not None and not report.converged and target is None \
                    and warm_report.residual_norm < report.residual_norm:
                report = warm_report  # neither converged: the warm start's is the better iterate
        # with a target, a failed first shooting: lower weights (near least norm's extremal, lambda = 0 at Q = 0)
        while target is not None and not report.converged and start_scale > START_SCALES[-1] * (1 + 1e-12) \
                and not single and not spent():
            start_scale = next(v for v in START_SCALES if v < start_scale * (1 - 1e-12))
            report = self._shoot(problem, start_scale, guess * start_scale, progress,
                                 tol=self._loose(guess * start_scale), max_iterations=first_iterations)
            history.append(continuation_entry(start_scale, report))
        check_seen(seen, start_scale, report, history)
        best_scale, best = start_scale, report
        accepted = [(np.log(start_scale), report)] if report.converged else []  # (log scale, report)
        below, tried = None, max(1.0, start_scale)  # the largest scale known short of the target; the largest tried
        step, smallest = np.log(s.growth), np.log(s.growth) / 16
        top = np.log(s.max_weight_scale)
        # first along the tangent of the curve of extremals, Newton on min clearance = aim in
        # log scale; where it stops short, the fixed steps below go on from its last solution
        aim = None if target is None else target + TANGENT_AIM * abs(target) + 1e-3 * problem.reach
        tangent_steps, longest = 0, TANGENT_MAX_STEP  # a step at most twice the last accepted one
        while target is not None and accepted and min_clearance(accepted[-1][1]) < target and not single \
                and accepted[-1][0] < top - 1e-12 and tangent_steps < TANGENT_STEPS and not spent():
            ell, last = accepted[-1]
            point = last.jacobian_point
            if point is None or not np.array_equal(point[0], last.lambda0):  # sensitivities at the solution
                outcome = self.residual_map(problem, scale=float(np.exp(ell)))(last.lambda0, True)
                last.jacobian_point = point = (last.lambda0, outcome)
                history.append({**continuation_entry(float(np.exp(ell)), last, "sensitivities"),
                                "iterations": 0, "rollouts": 1, "jacobian_rollouts": 1})
            tangent_ = tangent(last)
            if tangent_ is None or not tangent_[1] > 0:  # the clearance does not grow with the weights here
                break
            direction, slope = tangent_
            below = (float(np.exp(ell)), last)
            delta = min(float(np.clip((aim - min_clearance(last)) / slope, TANGENT_MIN_STEP, longest)), top - ell)
            for _ in range(3):  # a shooting that fails: half the step along the same tangent
                scale = float(np.exp(ell + delta))
                tried = max(tried, scale)
                report = self._shoot(problem, scale, last.lambda0 + delta * direction, progress,
                                     max_iterations=TANGENT_ITERATIONS, jacobian=point[1].residual_jacobian,
                                     tol=self._loose(last.lambda0 + delta * direction))
                history.append(continuation_entry(scale, report, "tangent"))
                if report.converged or spent():
                    break
                delta /= 2.0
            if not report.converged:
                break
            tangent_steps, longest = tangent_steps + 1, min(TANGENT_MAX_STEP, 2.0 * delta)
            accepted.append((ell + delta, report))
            if min_clearance(report) > min_clearance(best) or not best.converged:
                best_scale, best = scale, report
        along_tangent = tangent_steps > 0  # then no bisection: the tangent aims just above the target
        while target is not None and accepted and min_clearance(accepted[-1][1]) < target and not single \
                and accepted[-1][0] < top - 1e-12 and not spent():
            below = (float(np.exp(accepted[-1][0])), accepted[-1][1])
            trial_log = min(accepted[-1][0] + step, top)
            scale = float(np.exp(trial_log))
            tried = max(tried, scale)
            guess = predict(accepted, trial_log)
            report = self._shoot(problem, scale, guess, progress, max_iterations=STEP_ITERATIONS)
            if not report.converged and s.shooting.line_search and not spent():
                # past a valley of |residual| the globalised steps cannot cross: undamped Newton
                history.append(continuation_entry(scale, report))
                report = self._shoot(problem, scale, guess, progress, line_search=False,
                                     max_iterations=STEP_ITERATIONS)
            history.append(continuation_entry(scale, report))
            if report.converged:
                accepted.append((trial_log, report))
                if min_clearance(report) > min_clearance(best) or not best.converged:
                    best_scale, best = scale, report
                if report.iterations <= 4:  # easy: take longer steps
                    step = min(1.5 * step, 2.0 * np.log(s.growth))
            else:  # a shooting that fails at a step too long: halve it, from the last solution
                step /= 2.0
                if step < smallest:
                    break
        reached = target is not None and best.converged and min_clearance(best) >= target
        if reached and below is not None and not along_tangent:
            # bisect (in log scale) between the last scale short of the target and the first
            # that reaches it: the smallest weights that meet the target
            low, high = below[0], best_scale
            for _ in range(s.refinements):
                if spent():
                    break
                middle = float(np.sqrt(low * high))
                trial = self._shoot(problem, middle, best.lambda0 * middle / best_scale, progress,
                                    max_iterations=STEP_ITERATIONS)
                history.append(continuation_entry(middle, trial))
                if trial.converged and min_clearance(trial) >= target:
                    high, best_scale, best = middle, middle, trial
                elif not trial.converged and self.untuned:  # the curve is hard here: keep what meets it
                    break
                else:
                    low = middle
        if target is not None and best.converged and best.residual_norm > s.shooting.tol:
            # a loose intermediate solution (INTERMEDIATE_TOL) became the answer: on to the tolerance
            best = self._shoot(problem, best_scale, best.lambda0, progress, method="newton-broyden",
                               jacobian=best.jacobian_at_solution, max_iterations=STEP_ITERATIONS,
                               outcome=best.outcome)
            history.append(continuation_entry(best_scale, best, "polish"))
        if best.outcome.payload is None:
            raise NonFiniteRollout(f"{self.name}: no finite rollout from lambda0 = {guess.tolist()} ({best.message})")
        extra = {"rollouts_total": sum(entry["rollouts"] for entry in history),
                 "jacobian_rollouts_total": sum(entry["jacobian_rollouts"] for entry in history)}
        extra |= {"warm_start": warm_note | warm_savings(warm, extra)} if warm is not None else {}
        if target is not None:
            met = best.converged and min_clearance(best) >= target
            extra |= {"clearance_target": target, "clearance_target_met": bool(met),
                     "weight_scale": float(best_scale), "weight_scale_tried": float(tried),
                     "weights": (best_scale * np.asarray(s.Q)).tolist(), "continuation": history}
        result = Result(self.name, problem, best.outcome.payload, converged=best.converged,
                        path_tolerance=self.path_tolerance(problem), shooting=best,
                        wall_time_s=time.perf_counter() - start, settings=self.record())
        result.extra.update(extra)
        if with_cost:
            result.extra["cost"], result.extra["cost_eq31"] = own_cost(self, problem, best.lambda0, best_scale)
        return result

    def _loose(self, lambda0: np.ndarray) -> float | None:
        """A step's tol where the library chose the weights (INTERMEDIATE_TOL); else None."""
        return INTERMEDIATE_TOL * float(np.linalg.norm(lambda0)) if self.untuned else None
