"""The continuation's pieces: lambda0 predicted along the weight scale (by extrapolation or along
the tangent of the curve of extremals) or to first order from least norm, the minimum clearance
of a shooting, its record, the attempts after a missed target and the check that one does not
repeat another, the warm start that fits a problem, and the constants that pace the
continuation (redundancy.schemes.costate.scheme runs it).

With ``clearance_target`` the weights are raised along a continuation in log scale (from
the first of START_SCALES whose shooting converges). First along its tangent (up to
TANGENT_STEPS): at a solution, ``J dlambda0/dlog s = -dr/dlog s`` and d(min clearance)/dlog s
from one rollout with sensitivities (redundancy.solver.rollout's scale column), a Newton step
on min clearance = target (+ TANGENT_AIM) gives the next scale and the predicted lambda0, and
the shooting starts from that J (``newton-broyden``); a failed shooting halves the step, and a
step is at most twice the last accepted one. Where the tangent stops short, fixed steps of
``growth``, each from lambda0 / scale extrapolated linearly from the last two solutions; a
shooting that fails is tried once more with undamped Newton (it crosses valleys of |residual|
the line search stops in), then its step is halved (down to growth^(1/16)); an easy one (<= 4
iterations) lengthens the step; until the minimum clearance reaches the target or the scale
``max_weight_scale``. Then ``refinements`` bisections find the smallest scale that still
meets it (not after a tangent step, which aims just above the target; where the library chose
the weights, not past a bisection whose shooting fails). Where the library chose the
weights, costates only for the pairs that come near (redundancy.schemes.costate.active_set).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ...settings import DEFAULT_SUBSTEPS
from ...solver.results import Result, WarmStart
from ...solver.shooting import ShootingReport

__all__ = ["predict", "tangent", "min_clearance", "trajectory_min_clearance", "continuation_entry",
           "attempt_label", "attempt_record", "attempt_variants", "fit_warm_start", "warm_record", "warm_savings",
           "Skipped", "SameExtremal", "FirstSolutions", "check_seen",
           "SAME_MOTION", "first_order_costate", "INTERMEDIATE_TOL", "FIRST_ORDER_SCALE", "FIRST_ITERATIONS",
           "TANGENT_STEPS", "TANGENT_ITERATIONS", "TANGENT_MIN_STEP", "TANGENT_MAX_STEP", "TANGENT_AIM"]

#: the tangent continuation: its steps at most (before the fixed steps take over), each step
#: in log scale within [MIN, MAX], aimed at min clearance = target + AIM |target| (+ 0.1 % of
#: the reach): a little above the target, so that a step that lands slightly short is rare
TANGENT_STEPS = 6
#: iterations a tangent step's shooting gets: a prediction that needs more is a poor one, and a
#: half step (a better prediction) is cheaper than more iterations
TANGENT_ITERATIONS = 12
#: iterations of a first shooting where the library chose the weights: one that needs more is
#: better tried at lower weights (START_SCALES) than run to the limit (a shooting that fails at
#: scale 1 can spend hundreds of rollouts there, while one at a quarter of the scale may
#: converge in a few)
FIRST_ITERATIONS = 15
TANGENT_MIN_STEP, TANGENT_MAX_STEP = float(np.log(1.2)), float(np.log(10.0))
TANGENT_AIM = 0.1
#: where the library chose the weights, the first shooting and the tangent steps stop at
#: |residual| <= this x |lambda0| (their points only lead on; the one that meets the target is
#: then polished to the scheme's tol): 1e-6 moves the next prediction far less than its own error
INTERMEDIATE_TOL = 1e-6
#: the weight scale at which the first-order costate is read off (the map is linear there)
FIRST_ORDER_SCALE = 1e-6


#: two first solutions at the same weights whose motions differ by at most this (rad, or m for
#: prismatic joints) anywhere are the same extremal (both shot to INTERMEDIATE_TOL: they differ
#: by about 1e-6 rad; extremals on either side of an obstacle, or at other substeps, by 1e-3 or more)
SAME_MOTION = 1e-4


class Skipped(Exception):
    """An attempt that ends before its continuation (why in the message), with the rollouts it ran."""

    def __init__(self, message: str, rollouts: int = 0, jacobian_rollouts: int = 0) -> None:
        super().__init__(message)
        self.rollouts, self.jacobian_rollouts = rollouts, jacobian_rollouts


class SameExtremal(Skipped):
    """An attempt's first solution is an earlier attempt's: the same continuation would follow."""

    def __init__(self, rollouts: int, jacobian_rollouts: int) -> None:
        super().__init__("the first solution is an earlier attempt's", rollouts, jacobian_rollouts)


class FirstSolutions:
    """The solve's record of each attempt's first solutions, (scale, q) of every continuation
    round's first converged shooting: one that repeats an earlier attempt's raises SameExtremal."""

    def __init__(self) -> None:
        self.earlier: list[tuple[float, np.ndarray]] = []
        self.current: list[tuple[float, np.ndarray]] = []

    def next_attempt(self) -> None:
        self.earlier, self.current = self.earlier + self.current, []


def check_seen(seen: FirstSolutions | None, scale: float, report: ShootingReport, history: list) -> None:
    """Record the report's solution as the attempt's first at ``scale``; raise SameExtremal,
    with the rollouts of ``history``, if an earlier attempt's first solution is the same motion."""
    if seen is None or not report.converged or report.outcome.payload is None:
        return
    q = report.outcome.payload.q
    for other_scale, other_q in seen.earlier:
        if other_scale == scale and other_q.shape == q.shape and np.abs(other_q - q).max() <= SAME_MOTION:
            raise SameExtremal(sum(e["rollouts"] for e in history), sum(e["jacobian_rollouts"] for e in history))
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


def min_clearance(report: ShootingReport) -> float:
    """The smallest clearance along the report's trajectory; -inf when no rollout was finite."""
    return trajectory_min_clearance(report.outcome.payload)


def trajectory_min_clearance(trajectory) -> float:
    """The smallest clearance along a Trajectory as the clearance target counts it (a self pair
    with the target added: it is held above 0); -inf for None (no finite rollout), inf without pairs."""
    if trajectory is None:
        return float("-inf")
    c = trajectory.target_clearance
    return float(c.min()) if c.size else float("inf")


def continuation_entry(scale: float, report: ShootingReport, kind: str = "step") -> dict:
    clearance = min_clearance(report)
    return {"weight_scale": float(scale), "converged": bool(report.converged), "kind": kind,
            "iterations": int(report.iterations), "rollouts": int(report.rollouts),
            "jacobian_rollouts": int(report.jacobian_rollouts),
            "min_clearance": clearance if np.isfinite(clearance) else None}


def attempt_record(result, start: str) -> dict:
    """What one attempt of the global scheme's solve tried (from ``start``: "first order",
    "zero", "warm start", "lambda0 given") and gave (``extra["attempts"]``)."""
    return {"start": start,
            "influence_distance": result.settings["influence_distance"], "substeps": result.settings["substeps"],
            "clearance_target_met": result.extra["clearance_target_met"], "converged": result.converged,
            "min_clearance": result.min_clearance, "wall_time_s": result.wall_time_s,
            **({"fit": result.extra["fit"]} if "fit" in result.extra else {})}


def attempt_label(result, start: str) -> str:
    """``extra["attempt_won"]``: the winning attempt's start and the settings its answer used."""
    return (f"{start}, influence distance {result.settings['influence_distance']:.4g}, "
            f"{result.settings['substeps']} substeps")


def attempt_variants(settings, chosen: list[str], size: int, widening: float, first: str,
                     motion: str | None = None) -> list[tuple]:
    """The attempts beside the first, as (settings, start), in the order they start
    (redundancy.schemes.costate.race): only what the library chose changes (GlobalCostate.solve): the
    start fitted to a local scheme's motion (named ``motion``: redundancy.schemes.costate.starts),
    the influence distance x ``widening``, lambda0 = 0 as the start, DEFAULT_SUBSTEPS where fewer
    were chosen; ``first`` names the usual start."""
    variants = []
    if motion is not None and "Q" in chosen and settings.shooting.lambda0 is None:
        variants.append((settings, motion))
    if "influence_distance" in chosen:
        wider = widening * settings.influence_distance
        variants.append((dataclasses.replace(settings, influence_distance=wider), first))
    if "Q" in chosen and settings.shooting.lambda0 is None:
        variants.append((dataclasses.replace(settings, shooting=dataclasses.replace(
            settings.shooting, lambda0=(0.0,) * size)), "zero"))
    if "substeps" in chosen and settings.steps_per_segment < DEFAULT_SUBSTEPS:
        variants.append((dataclasses.replace(settings, substeps=DEFAULT_SUBSTEPS), first))
    return variants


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


def first_order_costate(residual_map, scale: float, size: int) -> tuple[np.ndarray, dict]:
    """lambda(t0) at the weights Q to first order in them, ``-r(0; s) / s`` at a small weight
    scale s (``residual_map`` runs at s; at s = 0 the costate is constant and J = I), i.e.
    ``-int_t0^t1 dl/dx_k dt`` along least norm's motion (eq. 26 with the motion held): one
    plain rollout. With its continuation record (zero where the rollout is not finite)."""
    zero = np.zeros(size)
    outcome = residual_map(zero, False)
    guess = -np.asarray(outcome.residual) / scale
    clearance = trajectory_min_clearance(outcome.payload)
    entry = {"weight_scale": float(scale), "converged": True, "kind": "first order", "iterations": 0,
             "rollouts": 1, "jacobian_rollouts": 0, "min_clearance": clearance if np.isfinite(clearance) else None}
    return (guess, entry) if np.all(np.isfinite(guess)) else (zero, entry)


def fit_warm_start(warm_start, problem, size: int) -> tuple[WarmStart | None, dict]:
    """The WarmStart to use and a note; (None, why not) when it does not fit ``problem``."""
    if warm_start is None:
        return None, {}
    if isinstance(warm_start, Result):
        if warm_start.trajectory.costate is None:
            return None, {"used": False, "reason": f"a {warm_start.scheme_name} result has no costate"}
        warm_start = WarmStart.from_result(warm_start)
    lam = np.asarray(warm_start.lambda0, dtype=float).reshape(-1)
    pairs = list(problem.pair_labels)
    if warm_start.pairs is not None and list(warm_start.pairs) != pairs:
        return None, {"used": False, "reason": f"its pairs {list(warm_start.pairs)} are not these {pairs}"}
    if lam.size != size or not np.all(np.isfinite(lam)):
        return None, {"used": False, "reason": f"its lambda0 has {lam.size} values (finite: "
                      f"{bool(np.all(np.isfinite(lam)))}), this costate {size}"}
    return dataclasses.replace(warm_start, lambda0=lam), {}


def warm_record(scale: float, report: ShootingReport) -> dict:
    """What a warm start's shooting at the weight scale ``scale`` did (``extra["warm_start"]``)."""
    return {"used": True, "weight_scale": scale, "converged": bool(report.converged), "method": report.method,
            "iterations": int(report.iterations), "newton_iterations": report.newton_iterations,
            "rollouts": int(report.rollouts), "jacobian_rollouts": int(report.jacobian_rollouts)}


def warm_savings(warm: WarmStart, extra: dict) -> dict:
    """The rollouts a warm-started solve (its ``extra`` totals) saved against the cold solve its
    chain of warm starts began with, where ``warm`` says how many that took."""
    note = {}
    for kind in ("rollouts", "jacobian_rollouts"):
        reference = getattr(warm, kind)
        if reference is not None:
            note[f"reference_{kind}"] = int(reference)
            note[f"{kind}_saved"] = int(reference) - extra[f"{kind}_total"]
    return note
