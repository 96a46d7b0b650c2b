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
from .active_set import ActiveSet, applies as active_set_applies
from .continuation import Continuation, FirstSolutions, fit_warm_start
from .dynamics import CostateDynamics
from .effort import meets_target
from .motion import motion_controls, recorded_motion
from .race import Race, attempt_variants
from .signals import Outrun
from .starts import ATTEMPT_BUDGET, MOTION_START, Start, motion_attempt, oracle_phase

__all__ = ["GlobalCostate", "INFLUENCE_WIDENING"]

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

    ``watch(report, scale)`` is called at each converged shooting (the active set's); ``effort``:
    the attempt's effort, counted at each shooting (redundancy.schemes.costate.race);
    ``recording``: each rollout's dynamics record its motion (RolloutOutcome.motion). Each is
    fixed when the scheme is built.
    """

    name = "global-costate"

    def __init__(
        self,
        settings=None,
        *,
        limits=None,
        chosen: list[str] | None = None,
        watch=None,
        effort=None,
        recording: bool = False,
    ) -> None:
        super().__init__(settings, limits=limits)
        if self.settings.Q is None or self.settings.cost is None or self.settings.shooting.method is None:
            raise ValueError("GlobalCostate needs complete settings: build it with make_scheme(problem)")
        self.chosen = list(chosen or [])  #: the settings chosen by redundancy.schemes.defaults
        self.untuned = "Q" in self.chosen  #: the library chose the weights: the untuned path's rules
        self.watch, self.effort, self.recording = watch, effort, recording

    def record(self) -> dict:
        s, sh = self.settings, self.settings.shooting
        return {
            "Q": list(s.Q),
            "R": None if s.R is None else list(s.R),
            "cost": s.cost,
            "influence_distance": s.influence_distance,
            "integrator": s.integrator,
            "substeps": s.steps_per_segment,
            "method": sh.method,
            "sensitivities": sh.sensitivities if sh.method.startswith("newton") else None,
            "tol": sh.tol,
            "max_iterations": sh.max_iterations,
            "terminal_weight": s.terminal_weight,
            "clearance_target": s.clearance_target,
            "effort_budget": s.effort_budget,
            "chosen": self.chosen,
        }

    def costate_size(self, problem) -> int:
        return problem.proximity.size * len(problem.robot.point_rows)

    def dynamics(self, problem, *, scale: float = 1.0, hessians: list | None = None) -> CostateDynamics:
        """The step at the weights ``scale`` x Q (for one rollout of ``problem``)."""
        s = self.settings
        R = np.ones(problem.robot.nv) if s.R is None else np.asarray(s.R, dtype=float)
        Q = np.asarray(s.Q, dtype=float)
        influence = None if s.influence_distance is None else pair_influence(problem.proximity, s.influence_distance)
        return CostateDynamics(
            problem.robot,
            Q if scale == 1.0 else scale * Q,
            1.0 / R,
            make_cost(s.cost, influence_distance=influence),
            self.limits,
            hessians,
            controls=[] if self.recording else None,
        )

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
        return evaluate_cost(
            problem,
            alphas,
            Q=dynamics.Q,
            R=1.0 / dynamics.R_inv,
            cost=dynamics.cost,
            integrator=s.integrator,
            substeps=s.steps_per_segment,
            terminal_weight=s.terminal_weight,
            limits=self.limits,
            gradient=gradient,
        )

    def shoot(
        self,
        problem,
        scale: float,
        guess: np.ndarray,
        progress: Progress | None,
        *,
        line_search: bool | None = None,
        max_iterations: int | None = None,
        jacobian: np.ndarray | None = None,
        method: str | None = None,
        tol: float | None = None,
        outcome=None,
    ) -> ShootingReport:
        """One shooting (redundancy.solver.shooting.shoot) at the weights ``scale`` x Q from
        ``guess``, with the settings' options unless given (``max_iterations`` and ``tol`` bound
        by the settings'), its rollouts counted in ``effort``, watched by ``watch``."""
        s, sh = self.settings, self.settings.shooting
        line_search = sh.line_search if line_search is None else line_search
        max_iterations = sh.max_iterations if max_iterations is None else min(max_iterations, sh.max_iterations)
        if progress is not None and hasattr(progress, "describe") and s.clearance_target is not None:
            progress.describe(f"{problem.name} {self.name} Q x{scale:.3g}")
        run = self.residual_map(problem, scale=scale)
        if self.effort is not None:  # counted rollout by rollout (schemes.costate.race)
            run = self.effort.counted(run, substeps=s.steps_per_segment)
        report = shoot(
            run,
            guess,
            method=method or sh.method,
            sensitivities=sh.sensitivities,
            tol=sh.tol if tol is None else max(tol, sh.tol),
            max_iterations=max_iterations,
            fd_step=sh.fd_step,
            line_search=line_search,
            progress=progress,
            jacobian=jacobian,
            outcome=outcome,
        )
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
                out = rollout(
                    problem,
                    dynamics,
                    integrator=s.integrator,
                    substeps=s.steps_per_segment,
                    costate0=lambda0,
                    sensitivities=jacobian,
                    scale_column=with_tangent,
                    along=along,
                )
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
                    extra = {
                        "d_residual": d_residual,
                        "clearance": float(clearance[k, j]),
                        "d_clearance": gradients[j] @ S_q,
                    }
            return RolloutOutcome(
                lam_t1 - lam_f,
                lam_t1,
                residual_jacobian,
                None if hessians is None else np.array(hessians),
                dt,
                payload=out.trajectory,
                jacobian_extra=extra,
                motion=(out, dynamics) if self.recording else None,
            )

        return run

    def solve(
        self, problem, *, progress: Progress | None = None, warm_start: Result | WarmStart | None = None
    ) -> Result:
        """The continuation below and, where the library chose the settings, more attempts that
        change only what it chose, raced over the cores (redundancy.schemes.costate.race; the first to
        meet the target on the race's timeline of effort wins): on the planar arm a start fitted
        to dp's motion first (starts.oracle_phase), a start fitted to a local scheme's motion
        (starts.motion_attempt), the influence distance widened by INFLUENCE_WIDENING, then lambda0 = 0
        and DEFAULT_SUBSTEPS. Where none meets it, the best; ``attempts`` says what each tried
        and gave, ``attempt_won`` which won; past the ``effort_budget`` none begins or steps on.

        ``warm_start`` (a previous result of a problem with the same pairs, or a WarmStart): the
        first shooting starts from its lambda(t0) and, with a clearance target, at its weight
        scale and influence distance; if that shooting fails, the cold start follows.
        ``warm_start`` says what was used, ``totals`` counts every attempt's rollouts (its
        ``jacobian_rollouts``: with sensitivities, about 4 plain ones each)."""
        start = time.perf_counter()
        # the robot's self pairs are pushed where the library chose the weights (the bounded cost, its
        # active set); where Q is given it weighs x_k - c of an obstacle (eq. 19): they are only checked
        problem = problem.with_self_pairs() if self.untuned else problem
        warm, note = fit_warm_start(warm_start, problem, self.costate_size(problem))
        s = settings = self.settings
        if (
            warm is not None
            and warm.influence_distance
            and "influence_distance" in self.chosen
            and s.clearance_target is not None
            and warm.influence_distance != s.influence_distance
        ):
            settings = dataclasses.replace(s, influence_distance=warm.influence_distance)
        first = "first order" if self.untuned and s.shooting.lambda0 is None else "lambda0 given"
        variants = (
            attempt_variants(s, self.chosen, self.costate_size(problem), INFLUENCE_WIDENING, first, MOTION_START)
            if settings is s and s.clearance_target is not None
            else []
        )
        seen = FirstSolutions()  # an attempt whose first solution repeats an earlier one's stops there

        def attempt(settings_, begin, effort, seen_) -> Result:  # one of the others, in its process
            other = GlobalCostate(settings_, limits=self.limits, chosen=self.chosen, effort=effort)
            if begin == MOTION_START:
                return motion_attempt(other, problem, seen_)
            return other.continuation(problem, None, seen=seen_)

        race = Race(
            attempt,
            variants,
            seen,
            cores=s.start_processes,
            unit_substeps=settings.steps_per_segment,
            first_round=2 if variants and variants[0][1] == MOTION_START else 1,  # and the next
            budgets={MOTION_START: ATTEMPT_BUDGET},
            deadline=s.effort_budget,
        )
        scheme = GlobalCostate(settings, limits=self.limits, chosen=self.chosen, effort=race.counted_effort)
        try:
            phase, missed = oracle_phase(scheme, problem) if warm is None and variants else (None, None)
            if phase is not None:  # dp's motion gave a start that met the target, before any other began
                phase.wall_time_s = time.perf_counter() - start
                return race.stamp(phase)
            missed_record, records, phase_missed = missed or (None, [], None)
            if warm is None:  # the motion start beside this one (a warm start is short: it waits, as the others)
                race.begin()
            try:
                result = scheme.continuation(problem, progress, warm, seen=None if warm else seen)
                if records:  # the dp phase's (redundancy.schemes.costate.starts), before it
                    result.continuation = records + result.continuation
                race.first_effort.settle(result)
                if warm_start is not None:
                    result.warm_start = note.over(result.warm_start)
            except Outrun as exc:  # another start met the target before
                result = str(exc)
            if not variants or not (race.started or race.offsets or not meets_target(result)):
                return race.stamp(result)
            outcomes = race.finish(problem, progress)
        finally:
            race.stop()
        attempts = [race.first_attempt(result, "warm start" if warm else first, settings), *outcomes]
        best = race.stamp(race.answer(attempts, missed=phase_missed))
        best.race.attempts[:0] = [missed_record] if missed_record else []  # its effort is the first attempt's too
        if warm_start is not None:
            best.warm_start = result.warm_start if isinstance(result, Result) else note
        best.wall_time_s = time.perf_counter() - start
        return best

    def continuation(
        self,
        problem,
        progress: Progress | None = None,
        warm: WarmStart | None = None,
        *,
        first: Start | None = None,
        every_pair: bool = False,
        with_cost: bool = True,
        seen: FirstSolutions | None = None,
        single: bool = False,
    ) -> Result:
        """The continuation (redundancy.schemes.costate.continuation.Continuation) over
        ``problem``'s pairs if ``every_pair``, else over its active set
        (redundancy.schemes.costate.active_set) where that applies. ``warm``: a WarmStart that
        fits the problem; ``first``: the first-order costate when already known, or a start at
        its own scale (redundancy.schemes.costate.starts.Start), which is ``single``: its first
        shooting (or the warm one) is the answer or none is; ``with_cost``: the cost reported; ``seen``: the solve's
        first solutions (redundancy.schemes.costate.continuation.check_seen)."""
        if not every_pair and warm is None and active_set_applies(self, problem):
            return ActiveSet(self, problem, progress, seen, first=first).run()
        return Continuation(
            self, problem, progress, warm, first=first, with_cost=with_cost, seen=seen, single=single
        ).run()
