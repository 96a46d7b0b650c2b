"""Costates only for the pairs that come near: the global scheme's active set of pairs.

With the bounded cost, a pair that stays farther than the influence distance d_i from its
obstacle all along the motion has l_j = 0, so its costate is constant (eq. 26), zero by
lambda(t1) = 0 (eq. 23), and it does not push (eq. 32): the extremal of the pairs that come
within d_i is the extremal of them all. The solve therefore shoots on those pairs alone (a
Problem with only their pairs: fewer distance queries, sensitivity columns and unknowns),
starting from the pairs that come within d_i along least norm's motion (exactly those whose
first-order costate is non-zero). Every converged shooting's motion is watched: the other
pairs' clearance along its q (distance queries only, no rollout); a pair that comes within d_i
joins the set, and the continuation resumes from that solution (its lambda(t0) and weight
scale). The answer is checked by one rollout over every pair (which also gives the cost; where
the set is every pair, the shooting's last rollout is that one, its dynamics recording the
motion), and a pair that came within d_i there joins the same way; after ACTIVE_ROUNDS rounds
every pair is in.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from ...errors import NonFiniteRollout
from ...kinematics.state import KinematicState
from ...solver.costs import pair_influence
from ...solver.results import Result, WarmStart
from ...solver.shooting import RolloutOutcome
from .continuation import Continuation
from .history import continuation_entry, min_clearance, trajectory_min_clearance
from .motion import own_cost, recorded_motion
from .signals import PairsJoin, SameExtremal
from .starts import FIRST_ORDER_SCALE, first_order_costate

__all__ = ["ACTIVE_ROUNDS", "applies", "costate_rows", "embed", "embed_jacobian", "pair_watch",
           "continuation_on_active_pairs"]

#: rounds of the active set (a continuation, then the check over every pair) before every pair joins
ACTIVE_ROUNDS = 3


def applies(scheme, problem) -> bool:
    """Where the library chose the weights and the cost is bounded (its pairs far from their
    obstacles have no costate); configs that give Q solve over every pair, as written."""
    s = scheme.settings
    return scheme.untuned and s.cost == "bounded" and problem.proximity.size > 1


def costate_rows(active: np.ndarray, rows: int) -> np.ndarray:
    """Indices into the stacked costate (P x ``rows`` values, pair-major) of the pairs in ``active``."""
    return (np.flatnonzero(active)[:, None] * rows + np.arange(rows)).reshape(-1)


def embed(values: np.ndarray, active: np.ndarray, rows: int) -> np.ndarray:
    """A costate of the active pairs as one of every pair (zero on the others)."""
    full = np.zeros(active.size * rows)
    full[costate_rows(active, rows)] = values
    return full


def embed_jacobian(jacobian: np.ndarray | None, active: np.ndarray, rows: int) -> np.ndarray | None:
    """d residual / d lambda0 of the active pairs as an estimate over every pair: the identity on
    the others (their costate stays lambda0 while they are far), their coupling left out."""
    if jacobian is None:
        return None
    index = costate_rows(active, rows)
    full = np.eye(active.size * rows)
    full[np.ix_(index, index)] = jacobian
    return full


def pair_watch(problem, active: np.ndarray, distance: float | np.ndarray):
    """watch(report, scale): raises PairsJoin when the report's motion brings a pair outside
    ``active`` within ``distance`` (one, or one per pair; its clearance at every path point, by
    distance queries)."""
    outside = [label for label, a in zip(problem.pair_labels, active) if not a]
    if not outside:
        return None
    distance = np.broadcast_to(np.asarray(distance, dtype=float), active.shape)[~active]
    proximity, state = problem.proximity.restricted(outside), KinematicState(problem.robot)

    def watch(report, scale: float) -> None:
        trajectory = report.outcome.payload
        if not report.converged or trajectory is None:
            return
        closest = np.full(len(outside), np.inf)
        for t, q in zip(trajectory.times, trajectory.q):  # exact below the distance, which is all that counts
            closest = np.minimum(closest, proximity.clearances(state.update(q), t, beyond=distance))
        if np.any(closest < distance):
            near = active.copy()
            near[~active] = closest < distance
            raise PairsJoin(report, scale, near)

    return watch


def continuation_on_active_pairs(  # long: one loop over the rounds, which carry the pairs, warm start, history, counts
        scheme, problem, progress, seen=None, first=None) -> Result:
    """GlobalCostate's continuation (redundancy.schemes.costate.continuation) on the active pairs, checked over
    every pair, as a Result of ``problem`` (lambda(t0) and the trajectory over every pair).
    ``extra["active_pairs"]``: the labels of the pairs that carried costates;
    ``extra["active_rounds"]``: the continuations run. ``seen``: as GlobalCostate.continuation's
    (each round's first solution is checked against it); ``first``: (lambda0 / scale over every
    pair, its record, scale), a start other than least norm's first-order costate
    (redundancy.schemes.costate.starts): the set starts as its pairs, and each round is ``single``
    (Continuation)."""
    start = time.perf_counter()
    s, rows = scheme.settings, len(problem.robot.point_rows)
    size, P = scheme.costate_size(problem), problem.proximity.size
    first_order, entry, *fitted = first or first_order_costate(
        scheme.residual_map(problem, scale=FIRST_ORDER_SCALE), FIRST_ORDER_SCALE, size)
    given = None if s.shooting.lambda0 is None else np.asarray(s.shooting.lambda0, dtype=float)
    active = np.any(first_order.reshape(P, rows) != 0.0, axis=1)
    if given is not None:
        active |= np.any(given.reshape(P, rows) != 0.0, axis=1)
    if not active.any():  # least norm never comes within d_i: every pair, as without the set
        return scheme.continuation(problem, progress, every_pair=True, seen=seen)
    history, warm, warm_full = ([entry] if entry else []), None, None  # warm_full: its lambda0 over every pair
    extra_rollouts = {"rollouts_total": entry["rollouts"] if entry else 0, "jacobian_rollouts_total": 0}
    for round_ in range(1, ACTIVE_ROUNDS + 2):
        if round_ > ACTIVE_ROUNDS:  # every pair, from the last solution's costate put in place over every pair
            active = np.ones(P, dtype=bool)
            warm = None if warm is None else WarmStart(lambda0=warm_full, weight_scale=warm.weight_scale)
        index = costate_rows(active, rows)
        labels = [label for label, a in zip(problem.pair_labels, active) if a]
        sub, sub_scheme = _round(scheme, problem, active, labels, None if given is None else given[index])
        round_first = (first_order[index], None, *fitted) if given is None and warm is None else None
        continuation = Continuation(sub_scheme, sub, progress, warm, first=round_first, with_cost=False, seen=seen,
                                    single=bool(fitted))
        try:
            result = continuation.run()
        except SameExtremal as same:  # with the rollouts run here
            same.rollouts += extra_rollouts["rollouts_total"]
            same.jacobian_rollouts += extra_rollouts["jacobian_rollouts_total"]
            raise
        except PairsJoin as join:  # on with the pairs that came near, from that solution
            done = continuation.history + [continuation_entry(join.scale, join.report, "pairs join")]
            history += done
            for key, kind in (("rollouts_total", "rollouts"), ("jacobian_rollouts_total", "jacobian_rollouts")):
                extra_rollouts[key] += sum(entry[kind] for entry in done)
            warm_full, active = embed(join.report.lambda0, active, rows), join.near
            warm = WarmStart(lambda0=warm_full[costate_rows(active, rows)], weight_scale=join.scale)
            continue
        history += result.extra.get("continuation", [])
        for key in extra_rollouts:
            extra_rollouts[key] += result.extra[key]
        lambda0 = embed(result.shooting.lambda0, active, rows)
        scale = float(result.extra.get("weight_scale", 1.0))
        # the check, and the cost's rollout: the shooting's own
        outcome, ran, motion = result.shooting.outcome, 0, result.shooting.outcome.motion
        if motion is None:  # a round on some of the pairs: one rollout over every pair
            (outcome, motion), ran = _every_pair(scheme, problem, lambda0, scale), 1
        if outcome.payload is None:  # not finite over every pair (the same motion should not be)
            break
        extra_rollouts["rollouts_total"] += ran
        history.append({"weight_scale": scale, "converged": bool(result.converged), "kind": "every pair",
                        "iterations": 0, "rollouts": ran, "jacobian_rollouts": 0,
                        "min_clearance": trajectory_min_clearance(outcome.payload)})
        near = outcome.payload.clearance.min(axis=0) < pair_influence(problem.proximity, s.influence_distance)
        grown = active | near  # came within d_i
        spent = scheme.effort is not None and scheme.effort.spent()  # the solve's effort budget: no more rounds
        if active.all() or np.array_equal(grown, active) or spent:
            break
        active, warm_full = grown, lambda0
        warm = WarmStart(lambda0=lambda0[costate_rows(active, rows)], weight_scale=scale)
    if outcome.payload is None:  # then the continuation over every pair answers, as without the set
        return scheme.continuation(problem, progress, every_pair=True, first=first)
    report = dataclasses.replace(result.shooting, lambda0=lambda0, jacobian_point=None,  # motion used: dropped
                                 outcome=dataclasses.replace(outcome, motion=None),
                                 broyden_jacobian=embed_jacobian(result.shooting.jacobian_at_solution, active, rows))
    full = Result(scheme.name, problem, outcome.payload, converged=result.converged,
                  path_tolerance=scheme.path_tolerance(problem), shooting=report,
                  wall_time_s=time.perf_counter() - start, settings=scheme.record())
    full.extra.update(result.extra)
    full.extra.update(extra_rollouts, continuation=history, active_pairs=labels, active_rounds=round_)
    full.extra["cost"], full.extra["cost_eq31"] = own_cost(scheme, problem, lambda0, scale, motion)
    if s.clearance_target is not None:
        full.extra["clearance_target_met"] = bool(result.converged and min_clearance(report) >= s.clearance_target)
    return full


def _round(scheme, problem, active: np.ndarray, labels: list, given: np.ndarray | None):
    """A round's problem on the ``active`` pairs (``labels``) and its scheme: ``scheme``'s settings
    (with ``given``, lambda(t0) on those pairs), watched for the other pairs coming near."""
    s = scheme.settings
    sub = problem if active.all() else dataclasses.replace(problem, proximity=problem.proximity.restricted(labels))
    settings = s if given is None else dataclasses.replace(s, shooting=dataclasses.replace(
        s.shooting, lambda0=tuple(given)))
    # over every pair, the shooting's last rollout records its motion: it is the check over every pair
    sub_scheme = type(scheme)(settings, limits=scheme.limits, chosen=scheme.chosen, effort=scheme.effort,
                              watch=pair_watch(problem, active, pair_influence(problem.proximity,
                                                                               s.influence_distance)),
                              recording=bool(active.all()))
    return sub, sub_scheme


def _every_pair(scheme, problem, lambda0: np.ndarray, scale: float) -> tuple[RolloutOutcome, tuple | None]:
    """The rollout from ``lambda0`` over every pair, as the shooting sees it, and as the scheme's
    cost takes it (redundancy.schemes.costate.motion); a non-finite one has no payload."""
    try:
        out, dynamics = motion = recorded_motion(scheme, problem, lambda0, scale)
    except NonFiniteRollout as exc:
        return RolloutOutcome(np.full(lambda0.size, np.inf), failure=str(exc)), None
    lam_t1 = out.trajectory.costate[-1]
    lam_f, _ = dynamics.terminal(out.final_state, scheme.settings.terminal_weight, lambda0.size)
    return RolloutOutcome(lam_t1 - lam_f, lam_t1, payload=out.trajectory), motion
