"""A start for the global scheme fitted to another scheme's motion: the costate and the weight
scale under which the extremal's push best matches what a local baseline did.

Along a motion q_k (one configuration per path point, h the segment's duration in s), the
costate at unit weight scale, with the motion held and lambda(t1) = 0 (eqs. 23 and 26, as
:class:`~redundancy.schemes.costate.dynamics.CostateDynamics` discretises them; with a terminal
weight w, lambda(t1) = -w dl/dx_k(q_N) is added), is

    G_k = -h sum_{i >= k} dl/dx_k(q_i)

and at the weights s Q the null-space velocity it drives (eq. 32) is s u_k, with
``u_k = N_k R1^-1 J_k(q_k)^T G_k``. The scale is the least-squares fit of s u_k to the motion's
own null-space velocity ``v_k = N_k (q_{k+1} - q_k) / h``:

    s = sum_k u_k . v_k / sum_k u_k . u_k,        lambda0 = s G_0

The attempt from these starts (:func:`motion_attempt`) is one shooting at s from s G_0
(GlobalCostate._continuation's ``single``), with no continuation after it (where the start
leads to the target, its first shooting meets it; a continuation after one that misses runs
long in vain). Where that shooting does not meet the target within MOTION_BUDGET, the
descended start follows (:func:`descended_start`): DESCENT_ITERATIONS L-BFGS iterations on the
scheme's own cost at s Q (redundancy.solver.descent, the exact gradient by the adjoint sweep)
from the motion's controls ``alpha_i = v_k``, the same fit on the motion they lead to, and one
shooting from that. A local motion is seldom near an extremal; a few descent steps bring it
near one of the cost, whose fit is then a start the shooting converges from where the fit to
the local motion itself gives one it does not (its scale s may differ much from that fit's).

The motion need not meet the target itself: it gives the side of each obstacle and the scale,
and the shooting from its start goes on to an extremal, which may keep more clearance than the
motion. No start where the push and the motion's velocity are far from parallel over the whole
path, ``cos(u, v) = u.v / (|u| |v|) < MIN_COSINE`` (s <= 0 among them: the costate would push
against what the motion did; the fits that lead to extremals have cosines of about 0.3 to 1);
where the motion never comes within the influence distance (G = 0); or where it has no
null-space part (v = 0: least norm's motion).

The motions are those of MOTION_SCHEMES, in turn: Maciejewski and Klein's first (a local
scheme that steps away from the nearest obstacle passes it on the side the link is already on,
which is often not the side the first-order costate leads to, so that this start solves
problems the others do not, or far sooner), the descended start from it, then gradient
projection's (where Maciejewski-Klein's gives no start or its shootings miss, gradient
projection's, which follows the clearance's gradient, may still lead to the target).
"""

from __future__ import annotations

import contextlib
import dataclasses

import numpy as np

from ...errors import ConfigError, NonFiniteRollout, SolveError
from ...solver.adjoint import step_count
from ...solver.descent import descend
from ...solver.rollout import states_along
from ..gradient_projection import GradientProjection
from ..maciejewski_klein import MaciejewskiKlein
from .continuation import Skipped, trajectory_min_clearance
from .effort import meets_target
from .race import RACE_AFTER, OverBudget

__all__ = ["MOTION_SCHEMES", "MOTION_START", "MOTION_BUDGET", "DESCENT_BUDGET", "ATTEMPT_BUDGET", "DESCENT_ITERATIONS",
           "DESCENT_EVALUATIONS", "MIN_COSINE", "FIT_ROLLOUTS", "NoMotionStart", "fitted_start", "local_motion",
           "motion_start", "descended_start", "motion_attempt"]

#: the local schemes whose motions the starts are fitted to, in turn: Maciejewski-Klein's steps
#: away from the nearest obstacle on the side the link is on; gradient projection's follows the
#: clearance's gradient in the null space, and gives a start where Maciejewski-Klein's motion
#: stays at least norm's (v = 0) and gives none
MOTION_SCHEMES = (MaciejewskiKlein, GradientProjection)
#: the start's name in ``attempts``
MOTION_START = "local motion"
#: the effort (redundancy.schemes.costate.race) after which the attempt from this start stops: its one
#: shooting meets the target within a few tens of plain-rollout equivalents or not at all
#: (BENCHMARKS.md), and a longer attempt only holds back the widened start on two cores
MOTION_BUDGET = 2 * RACE_AFTER
#: the effort after MOTION_BUDGET the descended start may spend (its descent, about 10-20
#: rollouts with the adjoint sweep, and its one shooting; the figures: BENCHMARKS.md)
DESCENT_BUDGET = 3 * RACE_AFTER
#: the attempt's whole budget: each motion's shooting and the descended start's
ATTEMPT_BUDGET = len(MOTION_SCHEMES) * MOTION_BUDGET + DESCENT_BUDGET
#: L-BFGS iterations of the descended start: a few, since the descent need only bring the motion
#: near an extremal for the shooting from its fit to converge (more iterations cost rollouts)
DESCENT_ITERATIONS = 5
#: and the most rollouts with their sweeps it may take, line searches included (a line search
#: may take several rollouts an iteration: this bounds the descent's effort)
DESCENT_EVALUATIONS = 4 * DESCENT_ITERATIONS
#: the least cosine between the push and the motion (the fit's quality) that gives a start
MIN_COSINE = 0.1
#: the motion and the fit, in plain rollouts of effort: about what they take together (1.5-2
#: least-norm rollouts on the Panda and the planar arm)
FIT_ROLLOUTS = 2


class NoMotionStart(Skipped):
    """The motion gives no start (why in the message); its rollouts: the motions', the fits' and
    any descent's."""

    def __init__(self, message: str, rollouts: int = FIT_ROLLOUTS, jacobian_rollouts: int = 0) -> None:
        super().__init__(message, rollouts=rollouts, jacobian_rollouts=jacobian_rollouts)


def fitted_start(scheme, problem, qs: np.ndarray, name: str = "the") -> tuple[np.ndarray, float]:
    """(G_0, s) of the module docstring for the motion ``qs`` ((N+1) x nq) under ``scheme``'s
    cost and weights (a GlobalCostate); NoMotionStart where it gives none (``name``: whose motion,
    for its message)."""
    s = scheme.settings
    dynamics = scheme.dynamics(problem)
    h, rows = problem.path.dt, problem.robot.point_rows
    rates, pushes, nulls = [], [], []
    for state in states_along(problem, qs):
        rates.append(dynamics.cost.rate(state.proximity, rows, dynamics.Q).reshape(-1))
        pushes.append(dynamics.R_inv[:, None] * dynamics.stacked_jacobian(state).T)
        nulls.append(state.inverse.null_projector)
    lam_f, _ = dynamics.terminal(state, s.terminal_weight, rates[0].size)  # lambda(t1): 0 without w
    G = lam_f - h * np.cumsum(np.array(rates)[:-1][::-1], axis=0)[::-1]  # G_k for k < N
    if not np.any(G[0]):
        raise NoMotionStart(f"{name} motion never comes within the influence distance "
                            f"{s.influence_distance:g}")
    u = np.array([N @ (B @ g) for N, B, g in zip(nulls, pushes, G)])
    v = np.array([N @ dq for N, dq in zip(nulls, np.diff(qs, axis=0) / h)])
    uu, vv, uv = float(np.vdot(u, u)), float(np.vdot(v, v)), float(np.vdot(u, v))
    if not vv > len(v) * (1e-9 * problem.reach / problem.path.duration) ** 2:  # rounding's size
        raise NoMotionStart(f"{name} motion has no null-space part: least norm's")
    cosine = uv / np.sqrt(uu * vv) if uu > 0.0 else 0.0  # uu = 0: no push in the null space
    if not cosine >= MIN_COSINE:
        raise NoMotionStart(f"the costate along {name} motion does not push along it "
                            f"(cosine {cosine:.3g} between the push and the motion)")
    return G[0], uv / uu


def local_motion(scheme, problem, local=MaciejewskiKlein):
    """The motion of ``problem`` by the local scheme class ``local`` (with ``scheme``'s joint
    limits and substeps), the motion and the fit charged to the scheme's effort as FIT_ROLLOUTS
    plain rollouts."""
    if scheme.effort is not None:
        scheme.effort.charge(FIT_ROLLOUTS)
    solver = local(dataclasses.replace(scheme.settings, name=local.name), limits=scheme.limits)
    try:
        return solver.solve(problem).trajectory
    except (SolveError, ConfigError) as exc:  # not finite; its scales do not fit (scheme.local)
        raise NoMotionStart(f"{local.name}'s motion failed: {exc}") from None


def motion_start(scheme, problem, motion=None, name: str = MaciejewskiKlein.name) -> tuple[np.ndarray, dict, float]:
    """The start ``(G_0, its continuation record, s)`` from the motion of ``problem`` by the local
    scheme ``name`` (``motion``: that Trajectory, else :func:`local_motion`'s, Maciejewski-Klein's);
    NoMotionStart where it gives none."""
    motion = local_motion(scheme, problem) if motion is None else motion
    unit_costate, scale = fitted_start(scheme, problem, motion.q, f"{name}'s")
    return unit_costate, _entry("motion fit", scale, FIT_ROLLOUTS, 0, motion), scale


def descended_start(scheme, problem, motion, scale: float, name: str = "the local") -> tuple[np.ndarray, dict, float]:
    """The start fitted, as :func:`motion_start`'s, to the motion DESCENT_ITERATIONS L-BFGS
    iterations on the scheme's cost at ``scale`` x Q (redundancy.solver.descent) lead to from
    ``motion``'s controls (its null-space velocity v_k on each step of segment k); each rollout
    of the descent, with its adjoint sweep, counted as a rollout with sensitivities."""
    s = scheme.settings
    steps = step_count(problem, integrator=s.integrator, substeps=s.steps_per_segment)
    h = problem.path.dt
    v = [state.inverse.null_projector @ dq for state, dq in zip(states_along(problem, motion.q),
                                                                 np.diff(motion.q, axis=0) / h)]
    alphas0 = np.repeat(np.array(v), steps // problem.path.segments, axis=0)

    def cost_of(alphas):
        if scheme.effort is not None:
            scheme.effort.count(jacobian=True, substeps=s.steps_per_segment)
        return scheme.cost(problem, alphas, scale=scale, gradient=True)

    try:
        descent = descend(cost_of, alphas0, step_s=h * problem.path.segments / steps,
                          max_iterations=DESCENT_ITERATIONS, max_evaluations=DESCENT_EVALUATIONS)
    except NonFiniteRollout as exc:
        raise NoMotionStart(f"the descent from {name} motion failed: {exc}") from None
    unit_costate, fitted = fitted_start(scheme, problem, descent.best.trajectory.q, "the descended")
    return unit_costate, _entry("descended fit", fitted, descent.evaluations, descent.evaluations,
                                descent.best.trajectory), fitted


def motion_attempt(scheme, problem, seen=None):
    """The race's attempt from local motions (module docstring): for each of MOTION_SCHEMES in
    turn, the one shooting from :func:`motion_start` on its motion (within MOTION_BUDGET of
    effort), and after the first motion's, the one shooting from :func:`descended_start` on it
    (within DESCENT_BUDGET), until one meets the target. That Result (else the best: converged,
    then the larger clearance), its ``continuation`` led by the records of the shootings before
    it and ``fit`` naming its start; NoMotionStart where no motion gives one."""
    effort = scheme.effort
    results, history, reasons, descended = [], [], [], False

    def shot(make_start, fit: str, budget: float):
        """The continuation from ``make_start()`` within ``budget`` (the start's own work in it)."""
        nonlocal history
        start = None
        try:
            with effort.phase(budget) if effort is not None else contextlib.nullcontext():
                start = make_start()
                result = scheme._continuation(problem, None, seen=seen, first=start)
        except OverBudget as exc:
            if effort.value > effort.budget:  # past the attempt's own budget: it ends
                raise
            history = history + ([start[1]] if start else []) + [
                {"weight_scale": start[2] if start else None, "kind": "step", "converged": False, "stopped": str(exc)}]
            return None
        result.extra.update(fit=fit, continuation=history + result.extra["continuation"])
        history = result.extra["continuation"]
        results.append(result)
        return result

    for local in MOTION_SCHEMES:
        if _spent(effort):  # the solve's effort budget: no other start begins
            break
        try:
            motion = local_motion(scheme, problem, local)
            start = motion_start(scheme, problem, motion, local.name)
        except NoMotionStart as exc:
            reasons.append(str(exc))
            continue
        result = shot(lambda: start, local.name, MOTION_BUDGET)  # noqa: B023  shot() calls it at once
        if result is not None and meets_target(result):
            return _counted(result, effort)
        if not descended and not _spent(effort):  # from the first motion that gave a start only
            descended = True
            try:
                result = shot(lambda: descended_start(
                    scheme, problem, motion, start[2], f"{local.name}'s"),  # noqa: B023  shot() calls it at once
                    f"{local.name}, descended", DESCENT_BUDGET)
            except NoMotionStart as exc:
                reasons.append(str(exc))
                continue
            if result is not None and meets_target(result):
                return _counted(result, effort)
    if not results:  # no start, or every shooting stopped past its budget (the history says where)
        if history or _spent(effort):
            raise OverBudget(f"stopped at effort {effort.value:g}: " + (
                "the solve's effort budget spent" if _spent(effort) else "each shooting past its budget"))
        raise NoMotionStart("; ".join(reasons), *((effort.rollouts, effort.jacobian_rollouts) if effort else ()))
    return _counted(max(results, key=lambda r: (r.converged, r.verdict.passed, trajectory_min_clearance(r.trajectory))),
                    effort)


def _spent(effort) -> bool:
    return effort is not None and effort.spent()


def _counted(result, effort):
    """``result`` with the attempt's rollouts (every shooting's, and the starts' own) where counted."""
    if effort is not None:
        result.extra["rollouts_total"] = effort.rollouts
        result.extra["jacobian_rollouts_total"] = effort.jacobian_rollouts
    return result


def _entry(kind: str, scale: float, rollouts: int, jacobian_rollouts: int, motion) -> dict:
    clearance = trajectory_min_clearance(motion)
    return {"weight_scale": scale, "converged": True, "kind": kind, "iterations": 0, "rollouts": rollouts,
            "jacobian_rollouts": jacobian_rollouts, "min_clearance": clearance if np.isfinite(clearance) else None}
