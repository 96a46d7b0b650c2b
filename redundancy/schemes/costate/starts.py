"""The starts of the global scheme's continuations: lambda(t0) at unit weight scale and, for a
fitted start, the weight scale its one shooting runs at.

**First order** (:func:`first_order_costate`, the usual start where the library chose the
weights): lambda(t0) to first order in the weights, ``-int_t0^t1 dl/dx_k dt`` along least norm's
motion (eq. 26 with the motion held), from one rollout at FIRST_ORDER_SCALE.

**Motion fit** (:func:`motion_start`): the costate and the weight scale under which the
extremal's push best matches what another scheme's motion did. Along a motion q_k (one
configuration per path point, h the segment's duration in s), the costate at unit weight scale,
with the motion held and lambda(t1) = 0 (eqs. 23 and 26, as
:class:`~redundancy.schemes.costate.dynamics.CostateDynamics` discretises them; with a terminal
weight w, lambda(t1) = -w dl/dx_k(q_N) is added), is

    G_k = -h sum_{i >= k} dl/dx_k(q_i)

and at the weights s Q the null-space velocity it drives (eq. 32) is s u_k, with
``u_k = N_k R1^-1 J_k(q_k)^T G_k``. The scale is the least-squares fit of s u_k to the motion's
own null-space velocity ``v_k = N_k (q_{k+1} - q_k) / h``:

    s = sum_k u_k . v_k / sum_k u_k . u_k,        lambda0 = s G_0

The attempt from such a start is one shooting at s from s G_0 (the continuation's ``single``:
redundancy.schemes.costate.continuation), with no continuation after it: where the start leads
to the target its first shooting meets it. The motion need not meet the target itself: it gives
the side of each obstacle and the scale, and the shooting from its start goes on to an extremal,
which may keep more clearance than the motion. No start where the push and the motion's
velocity are far from parallel over the whole path, ``cos(u, v) = u.v / (|u| |v|) < MIN_COSINE``
(s <= 0 among them: the costate would push against what the motion did); where the motion never
comes within the influence distance (G = 0); or where it has no null-space part (v = 0: least
norm's motion).

The motions are those of MOTION_SCHEMES, in turn (:func:`motion_attempt`): Maciejewski and
Klein's first (it steps away from the nearest obstacle on the side the link is already on, often
not the side the first-order costate leads to), then gradient projection's (it follows the
clearance's gradient, and gives a start where Maciejewski-Klein's motion stays least norm's).

**Descended** (:func:`descended_start`): where the first motion's shooting misses within
MOTION_BUDGET, DESCENT_ITERATIONS L-BFGS iterations on the scheme's own cost at s Q
(redundancy.solver.descent, the exact gradient by the adjoint sweep) from the motion's controls
``alpha_i = v_k``, the same fit on the motion they lead to, and one shooting from that: a local
motion is seldom near an extremal, and a few descent steps bring it near one of the cost.

**dp fit** (:func:`oracle_attempt`), where dp is cheap (the planar 3R arm with a position task,
its self-motion in closed form: redundancy.schemes.dp.oracle): dp on a coarse grid
(ORACLE_RESOLUTION values of the last link's angle, nodes refined to ORACLE_SPACING apart) gives
the motion from q0 with the largest minimum clearance c*, on the side of the obstacle where that
is (the first-order costate and the local schemes start from least norm's side). The fit on that
motion, with the influence distance widened to ``max(INFLUENCE_PER_CLEARANCE x c*, the chosen
one)``: dp's motion keeps every link c* from the obstacle, so at the chosen distance the costate
along it may be zero and the fit give no start. It is the first attempt's first phase
(:func:`oracle_phase`): where it misses within ORACLE_BUDGET, the first-order start follows and
the race begins there. dp's work is charged to the effort by its nodes, NODE_EFFORT plain rollout
steps each.
"""

from __future__ import annotations

import contextlib
import dataclasses

import numpy as np

from ...errors import ConfigError, NonFiniteRollout, SolveError
from ...solver.adjoint import step_count
from ...solver.descent import descend
from ...solver.rollout import states_along
from ...solver.sections import AttemptRecord, ContinuationEntry, RaceRecord, RolloutTotals
from ..dp.oracle import planar_geometry, solve_dp
from ..gradient_projection import GradientProjection
from ..maciejewski_klein import MaciejewskiKlein
from .effort import meets_target
from .history import start_entry, stopped_entry
from .race import RACE_AFTER, attempt_label, attempt_record, rank
from .signals import NoMotionStart, OverBudget

__all__ = [
    "Start",
    "FIRST_ORDER_SCALE",
    "first_order_costate",
    "MOTION_SCHEMES",
    "MOTION_START",
    "MOTION_BUDGET",
    "DESCENT_BUDGET",
    "ATTEMPT_BUDGET",
    "DESCENT_ITERATIONS",
    "DESCENT_EVALUATIONS",
    "MIN_COSINE",
    "FIT_ROLLOUTS",
    "fitted_start",
    "local_motion",
    "motion_start",
    "descended_start",
    "motion_attempt",
    "ORACLE_START",
    "ORACLE_RESOLUTION",
    "ORACLE_SPACING",
    "INFLUENCE_PER_CLEARANCE",
    "ORACLE_BUDGET",
    "NODE_EFFORT",
    "oracle_applies",
    "oracle_attempt",
    "oracle_phase",
]

#: the weight scale at which the first-order costate is read off (the map is linear there)
FIRST_ORDER_SCALE = 1e-6

#: the local schemes whose motions the starts are fitted to, in turn: Maciejewski-Klein's steps
#: away from the nearest obstacle on the side the link is on; gradient projection's follows the
#: clearance's gradient in the null space, and gives a start where Maciejewski-Klein's motion
#: stays at least norm's (v = 0) and gives none
MOTION_SCHEMES = (MaciejewskiKlein, GradientProjection)
#: the start's name in ``attempts``
MOTION_START = "local motion"
#: the effort (redundancy.schemes.costate.race) after which the attempt from this start stops: its one
#: shooting meets the target within a few tens of plain-rollout equivalents or not at all, and a
#: longer attempt only holds back the widened start where cores are few
MOTION_BUDGET = 2 * RACE_AFTER
#: the effort after MOTION_BUDGET the descended start may spend (its descent, at most
#: DESCENT_EVALUATIONS rollouts with the adjoint sweep, and its one shooting)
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


#: the dp fit's name in ``attempts`` and ``fit``
ORACLE_START = "dp motion"
#: grid values of the last link's angle per path point (5 deg; the oracle's own default is 360)
ORACLE_RESOLUTION = 72
#: the nodes' spacing (rad) after refinement (the oracle's default: a quarter of the joint step,
#: 3.75 deg): coarser, for a cheaper dp
ORACLE_SPACING = np.radians(7.5)
#: the influence distance for the fit and the shooting, over dp's minimum clearance
INFLUENCE_PER_CLEARANCE = 5.0
#: the effort (plain rollouts) after which the phase stops, dp's charge included: above what the
#: phase spends where it meets the target, so that only one that misses is cut short. No other
#: attempt begins within it (Race.begin after it)
ORACLE_BUDGET = 2 * RACE_AFTER
#: dp's charge per node, in plain rollout steps
NODE_EFFORT = 0.2


@dataclasses.dataclass(frozen=True)
class Start:
    """A continuation's start (redundancy.schemes.costate.continuation): lambda(t0) at unit weight
    scale (lambda0 / scale, P p values), its continuation record (redundancy.schemes.costate.history;
    None: none), and the weight scale its one shooting runs at (None: unit scale, the continuation
    goes on from it; a fitted start's makes the continuation ``single``)."""

    lambda0: np.ndarray
    record: ContinuationEntry | None = None
    scale: float | None = None


def first_order_costate(residual_map, scale: float, size: int) -> Start:
    """lambda(t0) at the weights Q to first order in them, ``-r(0; s) / s`` at a small weight
    scale s (``residual_map`` runs at s; at s = 0 the costate is constant and J = I), i.e.
    ``-int_t0^t1 dl/dx_k dt`` along least norm's motion (eq. 26 with the motion held): one
    plain rollout. With its continuation record (zero where the rollout is not finite)."""
    zero = np.zeros(size)
    outcome = residual_map(zero, False)
    guess = -np.asarray(outcome.residual) / scale
    entry = start_entry("first order", float(scale), 1, 0, outcome.payload)
    return Start(guess if np.all(np.isfinite(guess)) else zero, entry)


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
        raise NoMotionStart(
            f"{name} motion never comes within the influence distance {s.influence_distance:g}", FIT_ROLLOUTS
        )
    u = np.array([N @ (B @ g) for N, B, g in zip(nulls, pushes, G)])
    v = np.array([N @ dq for N, dq in zip(nulls, np.diff(qs, axis=0) / h)])
    uu, vv, uv = float(np.vdot(u, u)), float(np.vdot(v, v)), float(np.vdot(u, v))
    if not vv > len(v) * (1e-9 * problem.reach / problem.path.duration) ** 2:  # rounding's size
        raise NoMotionStart(f"{name} motion has no null-space part: least norm's", FIT_ROLLOUTS)
    cosine = uv / np.sqrt(uu * vv) if uu > 0.0 else 0.0  # uu = 0: no push in the null space
    if not cosine >= MIN_COSINE:
        raise NoMotionStart(
            f"the costate along {name} motion does not push along it "
            f"(cosine {cosine:.3g} between the push and the motion)",
            FIT_ROLLOUTS,
        )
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
        raise NoMotionStart(f"{local.name}'s motion failed: {exc}", FIT_ROLLOUTS) from None


def motion_start(scheme, problem, motion=None, name: str = MaciejewskiKlein.name) -> Start:
    """The start (G_0, its continuation record, s) from the motion of ``problem`` by the local
    scheme ``name`` (``motion``: that Trajectory, else :func:`local_motion`'s, Maciejewski-Klein's);
    NoMotionStart where it gives none."""
    motion = local_motion(scheme, problem) if motion is None else motion
    unit_costate, scale = fitted_start(scheme, problem, motion.q, f"{name}'s")
    return Start(unit_costate, start_entry("motion fit", scale, FIT_ROLLOUTS, 0, motion), scale)


def descended_start(scheme, problem, motion, scale: float, name: str = "the local") -> Start:
    """The start fitted, as :func:`motion_start`'s, to the motion DESCENT_ITERATIONS L-BFGS
    iterations on the scheme's cost at ``scale`` x Q (redundancy.solver.descent) lead to from
    ``motion``'s controls (its null-space velocity v_k on each step of segment k); each rollout
    of the descent, with its adjoint sweep, counted as a rollout with sensitivities."""
    s = scheme.settings
    steps = step_count(problem, integrator=s.integrator, substeps=s.steps_per_segment)
    h = problem.path.dt
    v = [
        state.inverse.null_projector @ dq
        for state, dq in zip(states_along(problem, motion.q), np.diff(motion.q, axis=0) / h)
    ]
    alphas0 = np.repeat(np.array(v), steps // problem.path.segments, axis=0)

    def cost_of(alphas):
        if scheme.effort is not None:
            scheme.effort.count(jacobian=True, substeps=s.steps_per_segment)
        return scheme.cost(problem, alphas, scale=scale, gradient=True)

    try:
        descent = descend(
            cost_of,
            alphas0,
            step_s=h * problem.path.segments / steps,
            max_iterations=DESCENT_ITERATIONS,
            max_evaluations=DESCENT_EVALUATIONS,
        )
    except NonFiniteRollout as exc:
        raise NoMotionStart(f"the descent from {name} motion failed: {exc}", FIT_ROLLOUTS) from None
    unit_costate, fitted = fitted_start(scheme, problem, descent.best.trajectory.q, "the descended")
    return Start(
        unit_costate,
        start_entry("descended fit", fitted, descent.evaluations, descent.evaluations, descent.best.trajectory),
        fitted,
    )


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
                result = scheme.continuation(problem, None, seen=seen, first=start)
        except OverBudget as exc:
            if effort.value > effort.budget:  # past the attempt's own budget: it ends
                raise
            history = (
                history
                + ([start.record] if start else [])
                + [stopped_entry("step", start.scale if start else None, exc)]
            )
            return None
        result.fit, result.continuation = fit, history + result.continuation
        history = result.continuation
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
                result = shot(
                    lambda: descended_start(scheme, problem, motion, start.scale, f"{local.name}'s"),  # noqa: B023  shot() calls it at once
                    f"{local.name}, descended",
                    DESCENT_BUDGET,
                )
            except NoMotionStart as exc:
                reasons.append(str(exc))
                continue
            if result is not None and meets_target(result):
                return _counted(result, effort)
    if not results:  # no start, or every shooting stopped past its budget (the history says where)
        if history or _spent(effort):
            raise OverBudget(
                f"stopped at effort {effort.value:g}: "
                + ("the solve's effort budget spent" if _spent(effort) else "each shooting past its budget")
            )
        raise NoMotionStart(
            "; ".join(reasons), *((effort.rollouts, effort.jacobian_rollouts) if effort else (FIT_ROLLOUTS,))
        )
    return _counted(max(results, key=rank), effort)


def _spent(effort) -> bool:
    return effort is not None and effort.spent()


def _counted(result, effort):
    """``result`` with the attempt's rollouts (every shooting's, and the starts' own) where counted."""
    if effort is not None:
        result.totals = RolloutTotals(effort.rollouts, effort.jacobian_rollouts)
    return result


def oracle_applies(scheme, problem) -> bool:
    """Whether the dp fit is tried: the library chose the weights and the influence distance, a
    clearance target is given, no lambda0, and dp's self-motion is in closed form."""
    s = scheme.settings
    return (
        scheme.untuned
        and "influence_distance" in scheme.chosen
        and s.clearance_target is not None
        and s.shooting.lambda0 is None
        and planar_geometry(problem) is not None
    )


def oracle_attempt(scheme, problem, seen=None):
    """The one shooting from the dp fit (module docstring), with ``scheme``'s settings but the
    widened influence distance, its effort counted in ``scheme.effort``: its Result (met or not),
    ``fit`` = ORACLE_START; NoMotionStart where dp gives no start."""
    s, effort = scheme.settings, scheme.effort
    solution = solve_dp(problem, resolution=ORACLE_RESOLUTION, node_spacing=ORACLE_SPACING)
    charge = NODE_EFFORT * float(solution.grid_sizes.sum()) / (problem.path.segments * s.steps_per_segment)
    if effort is not None:
        effort.charge(charge)
    if not solution.feasible:
        raise NoMotionStart(f"dp finds no motion past path point {solution.break_point}", rollouts=0)
    clearance = float(solution.min_clearance)
    wider = max(INFLUENCE_PER_CLEARANCE * clearance, s.influence_distance)
    widened = type(scheme)(
        dataclasses.replace(s, influence_distance=wider), limits=scheme.limits, chosen=scheme.chosen, effort=effort
    )
    unit_costate, scale = fitted_start(widened, problem, solution.trajectory, "dp's")
    entry = ContinuationEntry(
        weight_scale=scale,
        converged=True,
        kind="dp fit",
        iterations=0,
        rollouts=0,
        jacobian_rollouts=0,
        min_clearance=clearance,
        dp_nodes=int(solution.grid_sizes.sum()),
        effort=charge,
    )
    result = widened.continuation(problem, None, seen=seen, first=Start(unit_costate, entry, scale))
    result.fit = ORACLE_START
    return result


def oracle_phase(scheme, problem) -> tuple:
    """The first attempt's first phase (GlobalCostate.solve): :func:`oracle_attempt` within
    ORACLE_BUDGET of ``scheme.effort``: (its Result, with ``attempts`` and ``attempt_won``, where it
    met the target; else None and (its AttemptRecord for ``attempts``, its continuation record,
    which leads the history of the first attempt that follows, and its Result, or None where it
    stopped: the answer if no attempt does better)). (None, None) where the start does not apply."""
    if not oracle_applies(scheme, problem):
        return None, None
    effort = scheme.effort
    try:
        with effort.phase(ORACLE_BUDGET, alone=True):  # no other attempt begins within it
            result = oracle_attempt(scheme, problem)
    except (NoMotionStart, OverBudget) as exc:
        history = [stopped_entry("dp fit", None, exc)]
        result = None
        record = AttemptRecord(
            start=ORACLE_START, status="stopped", why=str(exc), effort=effort.value, begun_at_effort=0.0, won=False
        )
    else:
        history, won = result.continuation, meets_target(result)
        record = attempt_record(result, ORACLE_START, effort=effort.value, begun_at_effort=0.0, won=won)
    if record.won:
        result.totals = RolloutTotals(effort.rollouts, effort.jacobian_rollouts)
        result.race = RaceRecord(attempts=[record], attempt_won=attempt_label(result, ORACLE_START))
        return result, None
    return None, (record, history, result)
