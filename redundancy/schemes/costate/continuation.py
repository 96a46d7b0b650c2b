"""The global scheme's continuation in the weight scale s (the weights s Q): from a start, its
shootings raise s until the minimum clearance of the extremal reaches ``clearance_target``.

The stages, each a method of :class:`Continuation`, share its history, its accepted solutions
(log s, the converged shooting) and its best one:

1. **warm start**: from a previous solution's lambda(t0), at its weight scale (WARM_ITERATIONS
   Broyden updates from its Jacobian); if that fails, the cold start follows;
2. **first solve**: from the start (redundancy.schemes.costate.starts: the first-order costate
   where the library chose the weights, or a fitted start at its own scale) at s = 1, stopping
   at FIRST_ITERATIONS where the library chose the weights;
3. **lower start scales**: with a target, a failed first shooting is tried at the lower scales
   of START_SCALES (near least norm's extremal: lambda = 0 at Q = 0);
4. **tangent predictor** (up to TANGENT_STEPS): at a solution, ``J dlambda0/dlog s = -dr/dlog s``
   and d(min clearance)/dlog s from one rollout with sensitivities (redundancy.solver.rollout's
   scale column); a Newton step on min clearance = target (+ TANGENT_AIM) gives the next scale
   and the predicted lambda0, and the shooting starts from that J (``newton-broyden``); a failed
   shooting halves the step, and a step is at most twice the last accepted one;
5. **fixed steps**: where the tangent stops short, steps of ``growth``, each from lambda0 / s
   extrapolated linearly in log s from the last two solutions; a shooting that fails is tried
   once more with undamped Newton (it crosses valleys of |residual| the line search stops in),
   then its step is halved (down to growth^(1/16)); an easy one (<= 4 iterations) lengthens the
   step; until the minimum clearance reaches the target or s reaches ``max_weight_scale``;
6. **bisection**: ``refinements`` bisections in log s find the smallest scale that still meets
   the target (not after a tangent step, which aims just above it; where the library chose the
   weights, not past a bisection whose shooting fails);
7. **polish**: an answer shot to a loose tolerance (INTERMEDIATE_TOL) is shot on to the scheme's.

A start at its own scale is ``single``: its first shooting (or the warm one) is the answer or
none is, with no lower start scales, no cold start and no steps. Past the solve's effort budget
(Effort.spent) no stage takes a further shooting. Where the library chose the weights the
continuation runs over the active set of pairs (redundancy.schemes.costate.active_set).
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from ...errors import NonFiniteRollout
from ...solver.results import Result, WarmStart
from ...solver.sections import ClearanceTargetRecord, ContinuationEntry, CostRecord, RolloutTotals, WarmStartRecord
from ...solver.shooting import ShootingReport
from .history import continuation_entry, min_clearance
from .motion import own_cost
from .signals import SameExtremal
from .starts import FIRST_ORDER_SCALE, Start, first_order_costate

__all__ = [
    "Continuation",
    "FirstSolutions",
    "check_seen",
    "predict",
    "tangent",
    "fit_warm_start",
    "warm_record",
    "warm_savings",
    "START_SCALES",
    "STEP_ITERATIONS",
    "WARM_ITERATIONS",
    "FIRST_ITERATIONS",
    "INTERMEDIATE_TOL",
    "SAME_MOTION",
    "TANGENT_STEPS",
    "TANGENT_ITERATIONS",
    "TANGENT_MIN_STEP",
    "TANGENT_MAX_STEP",
    "TANGENT_AIM",
]

#: with a clearance target, the weight scales tried in turn when the shooting at 1 fails
START_SCALES = (1.0, 0.25, 1.0 / 16, 1.0 / 64)
#: Newton iterations allowed a continuation step (the first shooting has max_iterations): one
#: that needs more is better split into shorter steps
STEP_ITERATIONS = 25
#: updates a warm start gets before the cold start takes over (one from a problem a little way
#: off converges in a few Broyden updates; one that stalls in a valley is better started afresh)
WARM_ITERATIONS = 10
#: the tangent continuation: its steps at most (before the fixed steps take over), each step
#: in log scale within [MIN, MAX], aimed at min clearance = target + AIM |target| (+ 0.1 % of
#: the reach): a little above the target, so that a step that lands slightly short is rare
TANGENT_STEPS = 6
#: iterations a tangent step's shooting gets: a prediction that needs more is a poor one, and a
#: half step (a better prediction) is cheaper than more iterations
TANGENT_ITERATIONS = 12
#: iterations of a first shooting where the library chose the weights: one that needs more is
#: better tried at lower weights (START_SCALES) than run to the limit
FIRST_ITERATIONS = 15
TANGENT_MIN_STEP, TANGENT_MAX_STEP = float(np.log(1.2)), float(np.log(10.0))
TANGENT_AIM = 0.1
#: where the library chose the weights, the first shooting and the tangent steps stop at
#: |residual| <= this x |lambda0| (their points only lead on; the one that meets the target is
#: then polished to the scheme's tol): 1e-6 moves the next prediction far less than its own error
INTERMEDIATE_TOL = 1e-6
#: two first solutions at the same weights whose motions differ by at most this (rad, or m for
#: prismatic joints) anywhere are the same extremal (both shot to INTERMEDIATE_TOL: they differ
#: by about 1e-6 rad; extremals on either side of an obstacle, or at other substeps, by 1e-3 or more)
SAME_MOTION = 1e-4


class Continuation:
    """One continuation of ``scheme`` (a GlobalCostate) over ``problem``'s pairs, by the stages of
    the module docstring; :meth:`run` gives its Result. ``warm``: a WarmStart that fits the
    problem; ``first``: the first-order costate when already known, or a start at its own scale
    (a Start with a ``scale``), which makes it ``single``; ``with_cost``: the
    cost reported; ``seen``: the solve's first solutions (:func:`check_seen`)."""

    def __init__(
        self,
        scheme,
        problem,
        progress=None,
        warm: WarmStart | None = None,
        *,
        first: Start | None = None,
        with_cost: bool = True,
        seen: FirstSolutions | None = None,
        single: bool = False,
    ) -> None:
        s = scheme.settings
        self.scheme, self.problem, self.progress, self.warm = scheme, problem, progress, warm
        self.first, self.with_cost, self.seen = first, with_cost, seen
        self.single = single or (first is not None and first.scale is not None)
        self.target = s.clearance_target  #: the clearance target (model units), or None
        self.began = time.perf_counter()
        lambda0 = s.shooting.lambda0
        #: lambda0 / scale: the start, and later the fixed steps' prediction
        self.guess = np.zeros(scheme.costate_size(problem)) if lambda0 is None else np.asarray(lambda0, dtype=float)
        self.start_scale = 1.0  #: the scale of the first solve (the warm start's where it converged)
        self.history: list[ContinuationEntry] = []  #: the record (redundancy.schemes.costate.history), as it grows
        self.warm_note: WarmStartRecord | None = None  #: what the warm start's shooting did
        self.accepted: list[tuple[float, ShootingReport]] = []  #: (log scale, converged shooting)
        self.best_scale, self.best = 1.0, None  #: the best solution so far and its scale
        self.below = None  #: (scale, report): the largest scale known short of the target
        self.tried = 1.0  #: the largest scale tried
        self.top = np.log(s.max_weight_scale)  #: the largest log scale
        #: the tangent's aim: min clearance a little above the target
        self.aim = None if self.target is None else self.target + TANGENT_AIM * abs(self.target) + 1e-3 * problem.reach

    def run(self) -> Result:
        """The continuation's stages in turn, and its Result."""
        report = self.lower_start_scales(self.first_solve(self.warm_start()))
        check_seen(self.seen, self.start_scale, report, self.history)
        self.best_scale, self.best = self.start_scale, report
        self.accepted = [(np.log(self.start_scale), report)] if report.converged else []
        self.tried = max(1.0, self.start_scale)
        along_tangent = self.tangent_predictor() > 0  # then no bisection: the tangent aims just above the target
        self.fixed_steps()
        if self.reached() and self.below is not None and not along_tangent:
            self.bisection()
        self.polish()
        return self.result()

    def warm_start(self) -> ShootingReport | None:
        """The shooting from the warm start (None without one), at its weight scale with a target:
        Broyden's updates from its Jacobian where it has one (a plain rollout each)."""
        warm = self.warm
        if warm is None:
            return None
        scale = float(warm.weight_scale) if self.target is not None else 1.0
        jacobian = warm.jacobian if np.shape(warm.jacobian) == (warm.lambda0.size,) * 2 else None
        report = self.scheme.shoot(
            self.problem,
            scale,
            warm.lambda0,
            self.progress,
            max_iterations=WARM_ITERATIONS,
            jacobian=jacobian,
            method=None if jacobian is None else "newton-broyden",
        )
        self.history.append(continuation_entry(scale, report, "warm"))
        self.warm_note = warm_record(scale, report)
        if report.converged:
            self.start_scale = scale
        return report

    def first_solve(self, warm: ShootingReport | None) -> ShootingReport:
        """The first shooting from the start, unless the warm one converged (or is ``single``'s
        answer); without a target, the better iterate of the two where neither converged."""
        if warm is not None and (warm.converged or self.single):
            return warm
        if self.scheme.settings.shooting.lambda0 is None and self.scheme.untuned:  # the first order, or a start's
            start = self.first or first_order_costate(
                self.scheme.residual_map(self.problem, scale=FIRST_ORDER_SCALE), FIRST_ORDER_SCALE, self.guess.size
            )
            self.guess = start.lambda0
            self.history += [start.record] if start.record else []
            self.start_scale = start.scale if start.scale is not None else self.start_scale
        report = self._shoot_start()
        if (
            warm is not None
            and not report.converged
            and self.target is None
            and warm.residual_norm < report.residual_norm
        ):
            return warm  # neither converged: the warm start's is the better iterate
        return report

    def lower_start_scales(self, report: ShootingReport) -> ShootingReport:
        """With a target, a failed first shooting again at each lower scale of START_SCALES in turn."""
        while (
            self.target is not None
            and not report.converged
            and self.start_scale > START_SCALES[-1] * (1 + 1e-12)
            and not self.single
            and not self._spent()
        ):
            self.start_scale = next(v for v in START_SCALES if v < self.start_scale * (1 - 1e-12))
            report = self._shoot_start()
        return report

    def tangent_predictor(self) -> int:
        """Steps along the tangent of the curve of extremals (Newton on min clearance = aim in log
        scale) while the last solution is short of the target: how many were taken."""
        steps, longest = 0, TANGENT_MAX_STEP  # a step at most twice the last accepted one
        while self._short_of_target() and steps < TANGENT_STEPS and not self._spent():
            delta = self._tangent_step(longest)
            if delta is None:
                break
            steps, longest = steps + 1, min(TANGENT_MAX_STEP, 2.0 * delta)
        return steps

    def fixed_steps(self) -> None:
        """Steps of ``growth`` in log scale from the last solution, each from the linear
        extrapolation of lambda0 / scale, while it is short of the target."""
        growth = np.log(self.scheme.settings.growth)
        step, smallest = growth, growth / 16
        while self._short_of_target() and not self._spent():
            self.below = (float(np.exp(self.accepted[-1][0])), self.accepted[-1][1])
            trial_log = min(self.accepted[-1][0] + step, self.top)
            scale = float(np.exp(trial_log))
            self.tried = max(self.tried, scale)
            self.guess = predict(self.accepted, trial_log)
            report = self._step(scale, self.guess)
            if report.converged:
                self._accept(trial_log, scale, report)
                if report.iterations <= 4:  # easy: take longer steps
                    step = min(1.5 * step, 2.0 * growth)
            else:  # a shooting that fails at a step too long: halve it, from the last solution
                step /= 2.0
                if step < smallest:
                    break

    def bisection(self) -> None:
        """Bisect in log scale between the last scale short of the target and the first that
        reaches it: the smallest weights that meet the target."""
        s = self.scheme.settings
        low, high = self.below[0], self.best_scale
        for _ in range(s.refinements):
            if self._spent():
                break
            middle = float(np.sqrt(low * high))
            trial = self.scheme.shoot(
                self.problem,
                middle,
                self.best.lambda0 * middle / self.best_scale,
                self.progress,
                max_iterations=STEP_ITERATIONS,
            )
            self.history.append(continuation_entry(middle, trial))
            if trial.converged and min_clearance(trial) >= self.target:
                high, self.best_scale, self.best = middle, middle, trial
            elif not trial.converged and self.scheme.untuned:  # the curve is hard here: keep what meets it
                break
            else:
                low = middle

    def polish(self) -> None:
        """A loose intermediate solution (INTERMEDIATE_TOL) that became the answer, shot on to the tolerance."""
        best = self.best
        if self.target is not None and best.converged and best.residual_norm > self.scheme.settings.shooting.tol:
            self.best = self.scheme.shoot(
                self.problem,
                self.best_scale,
                best.lambda0,
                self.progress,
                method="newton-broyden",
                jacobian=best.jacobian_at_solution,
                max_iterations=STEP_ITERATIONS,
                outcome=best.outcome,
            )
            self.history.append(continuation_entry(self.best_scale, self.best, "polish"))

    def reached(self) -> bool:
        """The best solution meets the clearance target."""
        return self.target is not None and self.best.converged and min_clearance(self.best) >= self.target

    def result(self) -> Result:
        """The best solution as a Result, with its rollout totals, the warm start's record, and with
        a target whether it was met, the weight scale, the largest tried, the weights and the
        continuation's record; with ``with_cost``, its cost."""
        scheme, problem, best = self.scheme, self.problem, self.best
        if best.outcome.payload is None:
            raise NonFiniteRollout(
                f"{scheme.name}: no finite rollout from lambda0 = {self.guess.tolist()} ({best.message})"
            )
        result = Result(
            scheme.name,
            problem,
            best.outcome.payload,
            converged=best.converged,
            path_tolerance=scheme.path_tolerance(problem),
            shooting=best,
            wall_time_s=time.perf_counter() - self.began,
            settings=scheme.record(),
        )
        result.totals = RolloutTotals(
            sum(entry.rollouts for entry in self.history), sum(entry.jacobian_rollouts for entry in self.history)
        )
        if self.warm is not None:
            result.warm_start = dataclasses.replace(self.warm_note, **warm_savings(self.warm, result.totals))
        if self.target is not None:
            result.target = ClearanceTargetRecord(
                self.target,
                bool(self.reached()),
                float(self.best_scale),
                float(self.tried),
                (self.best_scale * np.asarray(scheme.settings.Q)).tolist(),
            )
            result.continuation = self.history
        if self.with_cost:
            result.cost = CostRecord(*own_cost(scheme, problem, best.lambda0, self.best_scale))
        return result

    def _shoot_start(self) -> ShootingReport:
        """The shooting at the start scale from the start, recorded."""
        scale, guess = self.start_scale, self.guess * self.start_scale
        iterations = FIRST_ITERATIONS if self.scheme.untuned else None  # a failing one: lower weights
        report = self.scheme.shoot(
            self.problem, scale, guess, self.progress, tol=self._loose(guess), max_iterations=iterations
        )
        self.history.append(continuation_entry(scale, report))
        return report

    def _tangent_step(self, longest: float) -> float | None:
        """One step along the tangent from the last solution, at most ``longest`` in log scale
        (halved where its shooting fails): its length, None where the tangent gives no step."""
        ell, last = self.accepted[-1]
        point = last.jacobian_point
        if point is None or not np.array_equal(point[0], last.lambda0):  # sensitivities at the solution
            outcome = self.scheme.residual_map(self.problem, scale=float(np.exp(ell)))(last.lambda0, True)
            last.jacobian_point = point = (last.lambda0, outcome)
            self.history.append(
                dataclasses.replace(
                    continuation_entry(float(np.exp(ell)), last, "sensitivities"),
                    iterations=0,
                    rollouts=1,
                    jacobian_rollouts=1,
                )
            )
        tangent_ = tangent(last)
        if tangent_ is None or not tangent_[1] > 0:  # the clearance does not grow with the weights here
            return None
        direction, slope = tangent_
        self.below = (float(np.exp(ell)), last)
        delta = min(float(np.clip((self.aim - min_clearance(last)) / slope, TANGENT_MIN_STEP, longest)), self.top - ell)
        for _ in range(3):  # a shooting that fails: half the step along the same tangent
            scale = float(np.exp(ell + delta))
            self.tried = max(self.tried, scale)
            guess = last.lambda0 + delta * direction
            report = self.scheme.shoot(
                self.problem,
                scale,
                guess,
                self.progress,
                max_iterations=TANGENT_ITERATIONS,
                jacobian=point[1].residual_jacobian,
                tol=self._loose(guess),
            )
            self.history.append(continuation_entry(scale, report, "tangent"))
            if report.converged or self._spent():
                break
            delta /= 2.0
        if not report.converged:
            return None
        self._accept(ell + delta, scale, report)
        return delta

    def _step(self, scale: float, guess: np.ndarray) -> ShootingReport:
        """A fixed step's shooting at ``scale`` from ``guess``; where it fails with the line
        search, again with undamped Newton (past a valley of |residual| the line search cannot cross)."""
        report = self.scheme.shoot(self.problem, scale, guess, self.progress, max_iterations=STEP_ITERATIONS)
        if not report.converged and self.scheme.settings.shooting.line_search and not self._spent():
            self.history.append(continuation_entry(scale, report))
            report = self.scheme.shoot(
                self.problem, scale, guess, self.progress, line_search=False, max_iterations=STEP_ITERATIONS
            )
        self.history.append(continuation_entry(scale, report))
        return report

    def _accept(self, log_scale: float, scale: float, report: ShootingReport) -> None:
        """A converged step: the next to go on from, and the best if it keeps more clearance."""
        self.accepted.append((log_scale, report))
        if min_clearance(report) > min_clearance(self.best) or not self.best.converged:
            self.best_scale, self.best = scale, report

    def _short_of_target(self) -> bool:
        """With a target, the last solution is short of it below the largest scale (and not ``single``)."""
        return (
            self.target is not None
            and bool(self.accepted)
            and min_clearance(self.accepted[-1][1]) < self.target
            and not self.single
            and self.accepted[-1][0] < self.top - 1e-12
        )

    def _spent(self) -> bool:
        """The solve's effort budget is spent (Effort.spent): no further shooting."""
        return self.scheme.effort is not None and self.scheme.effort.spent()

    def _loose(self, lambda0: np.ndarray) -> float | None:
        """A step's tol where the library chose the weights (INTERMEDIATE_TOL); else None."""
        return INTERMEDIATE_TOL * float(np.linalg.norm(lambda0)) if self.scheme.untuned else None


class FirstSolutions:
    """The solve's record of each attempt's first solutions, (scale, q) of every continuation
    round's first converged shooting: one that repeats an earlier attempt's raises SameExtremal."""

    def __init__(self) -> None:
        self.earlier: list[tuple[float, np.ndarray]] = []
        self.current: list[tuple[float, np.ndarray]] = []

    def next_attempt(self) -> None:
        self.earlier, self.current = self.earlier + self.current, []


def check_seen(
    seen: FirstSolutions | None, scale: float, report: ShootingReport, history: list[ContinuationEntry]
) -> None:
    """Record the report's solution as the attempt's first at ``scale``; raise SameExtremal,
    with the rollouts of ``history``, if an earlier attempt's first solution is the same motion."""
    if seen is None or not report.converged or report.outcome.payload is None:
        return
    q = report.outcome.payload.q
    for other_scale, other_q in seen.earlier:
        if other_scale == scale and other_q.shape == q.shape and np.abs(other_q - q).max() <= SAME_MOTION:
            raise SameExtremal(sum(e.rollouts for e in history), sum(e.jacobian_rollouts for e in history))
    seen.current.append((scale, q))


def predict(accepted: list, trial_log: float) -> np.ndarray:
    """lambda0 at log scale ``trial_log`` from the converged ones: lambda0 / scale (the costate
    grows with the weights) extrapolated linearly in log scale from the last two, or held."""
    ell1, r1 = accepted[-1]
    g1 = r1.lambda0 / np.exp(ell1)
    if len(accepted) > 1:
        ell0, r0 = accepted[-2]
        g1 = g1 + (g1 - r0.lambda0 / np.exp(ell0)) * (trial_log - ell1) / (ell1 - ell0)
    return np.exp(trial_log) * g1


def tangent(report: ShootingReport) -> tuple[np.ndarray, float] | None:
    """(d lambda0 / d log s, d min clearance / d log s) along the curve of extremals r(lambda0,
    log s) = 0 at the report's solution: ``J dlambda0 = -dr/dlog s`` and ``dg = g_s + g_lambda
    dlambda0``, from the sensitivities of the report's last rollout with its Jacobian (at the
    solution, or one Newton step before it); None without them."""
    point = report.jacobian_point
    if not report.converged or point is None or point[1].jacobian_extra is None:
        return None
    outcome, extra = point[1], point[1].jacobian_extra
    try:
        direction = -np.linalg.solve(outcome.residual_jacobian, extra["d_residual"])
    except np.linalg.LinAlgError:
        return None
    slope = float(extra["d_clearance"][-1] + extra["d_clearance"][:-1] @ direction)
    if not (np.all(np.isfinite(direction)) and np.isfinite(slope)):
        return None
    return direction, slope


def fit_warm_start(warm_start, problem, size: int) -> tuple[WarmStart | None, WarmStartRecord]:
    """The WarmStart to use and a note (empty: the continuation's warm shooting fills it); (None,
    why not) when it does not fit ``problem``."""
    if warm_start is None:
        return None, WarmStartRecord()
    if isinstance(warm_start, Result):
        if warm_start.trajectory.costate is None:
            return None, WarmStartRecord(used=False, reason=f"a {warm_start.scheme_name} result has no costate")
        warm_start = WarmStart.from_result(warm_start)
    lam = np.asarray(warm_start.lambda0, dtype=float).reshape(-1)
    pairs = list(problem.pair_labels)
    if warm_start.pairs is not None and list(warm_start.pairs) != pairs:
        return None, WarmStartRecord(used=False, reason=f"its pairs {list(warm_start.pairs)} are not these {pairs}")
    if lam.size != size or not np.all(np.isfinite(lam)):
        return None, WarmStartRecord(
            used=False,
            reason=f"its lambda0 has {lam.size} values (finite: {bool(np.all(np.isfinite(lam)))}), this costate {size}",
        )
    return dataclasses.replace(warm_start, lambda0=lam), WarmStartRecord()


def warm_record(scale: float, report: ShootingReport) -> WarmStartRecord:
    """What a warm start's shooting at the weight scale ``scale`` did."""
    return WarmStartRecord(
        used=True,
        weight_scale=scale,
        converged=bool(report.converged),
        method=report.method,
        iterations=int(report.iterations),
        newton_iterations=report.newton_iterations,
        rollouts=int(report.rollouts),
        jacobian_rollouts=int(report.jacobian_rollouts),
    )


def warm_savings(warm: WarmStart, totals: RolloutTotals) -> dict:
    """The rollouts a warm-started solve (its ``totals``) saved against the cold solve its chain
    of warm starts began with, where ``warm`` says how many that took (WarmStartRecord's fields)."""
    note = {}
    for kind in ("rollouts", "jacobian_rollouts"):
        reference = getattr(warm, kind)
        if reference is not None:
            note[f"reference_{kind}"] = int(reference)
            note[f"{kind}_saved"] = int(reference) - getattr(totals, kind)
    return note
