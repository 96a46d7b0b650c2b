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
from ...solver.sections import ActiveSetRecord, ContinuationEntry, CostRecord, RolloutTotals
from ...solver.shooting import RolloutOutcome
from .continuation import Continuation
from .history import continuation_entry, min_clearance, trajectory_min_clearance
from .motion import own_cost, recorded_motion
from .signals import PairsJoin, SameExtremal
from .starts import FIRST_ORDER_SCALE, Start, first_order_costate

__all__ = ["ACTIVE_ROUNDS", "applies", "costate_rows", "embed", "embed_jacobian", "pair_watch", "ActiveSet"]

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


class ActiveSet:
    """GlobalCostate's continuation (redundancy.schemes.costate.continuation) on the active pairs,
    checked over every pair, by the rounds of the module docstring; :meth:`run` gives its Result
    of ``problem`` (lambda(t0) and the trajectory over every pair), whose ``active_set`` names the
    pairs that carried costates and counts the rounds. ``seen``: as GlobalCostate.continuation's
    (each round's first solution is checked against it); ``first``: a start other than least
    norm's first-order costate (redundancy.schemes.costate.starts.Start, over every pair): the set
    starts as its pairs, and each round is ``single`` (Continuation)."""

    def __init__(self, scheme, problem, progress=None, seen=None, first: Start | None = None) -> None:
        s = scheme.settings
        self.scheme, self.problem, self.progress, self.seen, self.first = scheme, problem, progress, seen, first
        self.began = time.perf_counter()
        self.rows, P = len(problem.robot.point_rows), problem.proximity.size
        #: the start over every pair (least norm's first-order costate unless ``first``)
        self.start = first or first_order_costate(
            scheme.residual_map(problem, scale=FIRST_ORDER_SCALE), FIRST_ORDER_SCALE, scheme.costate_size(problem)
        )
        self.given = None if s.shooting.lambda0 is None else np.asarray(s.shooting.lambda0, dtype=float)
        self.active = np.any(self.start.lambda0.reshape(P, self.rows) != 0.0, axis=1)  #: the pairs with costates
        if self.given is not None:
            self.active |= np.any(self.given.reshape(P, self.rows) != 0.0, axis=1)
        self.labels: list[str] = []  #: the active pairs' labels
        record = self.start.record
        self.history = [record] if record else []  #: the continuation's record over the rounds
        self.rollouts = record.rollouts if record else 0  #: every round's rollouts and the checks'
        self.jacobian_rollouts = 0  #: of them, those with sensitivities
        self.warm: WarmStart | None = None  #: the next round's start, on its pairs
        self.warm_full: np.ndarray | None = None  #: its lambda0 over every pair
        self.round = 0  #: the rounds run
        self.lambda0 = self.scale = self.outcome = self.motion = None  #: the last round's answer over every pair

    def run(self) -> Result:
        """The rounds until no pair joins (or ACTIVE_ROUNDS, then every pair), and the answer;
        the continuation over every pair where least norm's motion never comes within d_i, or the
        answer's motion is not finite over every pair."""
        scheme, problem, progress = self.scheme, self.problem, self.progress
        if not self.active.any():  # least norm never comes within d_i: every pair, as without the set
            return scheme.continuation(problem, progress, every_pair=True, seen=self.seen)
        last = None  # the last round's Result (the last round is over every pair: no pair joins it)
        for round_ in range(1, ACTIVE_ROUNDS + 2):
            self.round = round_
            if round_ > ACTIVE_ROUNDS:  # every pair, from the last solution's costate put in place over every pair
                self.active = np.ones(problem.proximity.size, dtype=bool)
                self.warm = (
                    None
                    if self.warm is None
                    else WarmStart(lambda0=self.warm_full, weight_scale=self.warm.weight_scale)
                )
            result = self.continuation_round()
            if result is not None:
                last = result
                if not self.checked(result):
                    break
        if self.outcome.payload is None:  # then the continuation over every pair answers, as without the set
            return scheme.continuation(problem, progress, every_pair=True, first=self.first)
        return self.answer(last)

    def continuation_round(self) -> Result | None:
        """One round's continuation on the active pairs: its Result, or None where pairs joined
        (the next round then starts from that solution, on them too)."""
        active, rows = self.active, self.rows
        index = costate_rows(active, rows)
        self.labels = [label for label, a in zip(self.problem.pair_labels, active) if a]
        sub, sub_scheme = _round(
            self.scheme, self.problem, active, self.labels, None if self.given is None else self.given[index]
        )
        fitted = self.start.scale is not None
        first = (
            Start(self.start.lambda0[index], None, self.start.scale)
            if self.given is None and self.warm is None
            else None
        )
        continuation = Continuation(
            sub_scheme, sub, self.progress, self.warm, first=first, with_cost=False, seen=self.seen, single=fitted
        )
        try:
            return continuation.run()
        except SameExtremal as same:  # with the rollouts run here
            same.rollouts += self.rollouts
            same.jacobian_rollouts += self.jacobian_rollouts
            raise
        except PairsJoin as join:  # on with the pairs that came near, from that solution
            done = continuation.history + [continuation_entry(join.scale, join.report, "pairs join")]
            self.history += done
            self.rollouts += sum(entry.rollouts for entry in done)
            self.jacobian_rollouts += sum(entry.jacobian_rollouts for entry in done)
            self.warm_full, self.active = embed(join.report.lambda0, active, rows), join.near
            self.warm = WarmStart(lambda0=self.warm_full[costate_rows(self.active, rows)], weight_scale=join.scale)
            return None

    def checked(self, result: Result) -> bool:
        """The round's answer checked over every pair (the shooting's own rollout where it was over
        every pair): whether another round follows, with the pairs that came within d_i."""
        s, active = self.scheme.settings, self.active
        self.history += result.continuation or []
        self.rollouts += result.totals.rollouts
        self.jacobian_rollouts += result.totals.jacobian_rollouts
        self.lambda0, self.scale = embed(result.shooting.lambda0, active, self.rows), result.weight_scale
        # the check, and the cost's rollout: the shooting's own
        outcome, ran, motion = result.shooting.outcome, 0, result.shooting.outcome.motion
        if motion is None:  # a round on some of the pairs: one rollout over every pair
            (outcome, motion), ran = _every_pair(self.scheme, self.problem, self.lambda0, self.scale), 1
        self.outcome, self.motion = outcome, motion
        if outcome.payload is None:  # not finite over every pair (the same motion should not be)
            return False
        self.rollouts += ran
        self.history.append(
            ContinuationEntry(
                weight_scale=self.scale,
                converged=bool(result.converged),
                kind="every pair",
                iterations=0,
                rollouts=ran,
                jacobian_rollouts=0,
                min_clearance=trajectory_min_clearance(outcome.payload),
            )
        )
        near = outcome.payload.clearance.min(axis=0) < pair_influence(self.problem.proximity, s.influence_distance)
        grown = active | near  # came within d_i
        spent = self.scheme.effort is not None and self.scheme.effort.spent()  # the solve's effort budget: no more
        if active.all() or np.array_equal(grown, active) or spent:
            return False
        self.active, self.warm_full = grown, self.lambda0
        self.warm = WarmStart(lambda0=self.lambda0[costate_rows(grown, self.rows)], weight_scale=self.scale)
        return True

    def answer(self, result: Result) -> Result:
        """The last round's ``result`` over every pair: its sections, the rounds' totals and
        record, the active set, the cost, and the target judged over every pair."""
        scheme, problem, s = self.scheme, self.problem, self.scheme.settings
        report = dataclasses.replace(
            result.shooting,
            lambda0=self.lambda0,
            jacobian_point=None,  # motion used: dropped
            outcome=dataclasses.replace(self.outcome, motion=None),
            broyden_jacobian=embed_jacobian(result.shooting.jacobian_at_solution, self.active, self.rows),
        )
        full = Result(
            scheme.name,
            problem,
            self.outcome.payload,
            converged=result.converged,
            path_tolerance=scheme.path_tolerance(problem),
            shooting=report,
            wall_time_s=time.perf_counter() - self.began,
            settings=scheme.record(),
        )
        full.adopt_sections(result)
        # a later round's warm start is the set's own; the set runs only without the caller's
        full.warm_start = None
        full.totals = RolloutTotals(self.rollouts, self.jacobian_rollouts)
        full.continuation = self.history
        full.active_set = ActiveSetRecord(self.labels, self.round)
        full.cost = CostRecord(*own_cost(scheme, problem, self.lambda0, self.scale, self.motion))
        if s.clearance_target is not None:
            full.target = dataclasses.replace(
                full.target, met=bool(result.converged and min_clearance(report) >= s.clearance_target)
            )
        return full


def _round(scheme, problem, active: np.ndarray, labels: list, given: np.ndarray | None):
    """A round's problem on the ``active`` pairs (``labels``) and its scheme: ``scheme``'s settings
    (with ``given``, lambda(t0) on those pairs), watched for the other pairs coming near."""
    s = scheme.settings
    sub = problem if active.all() else dataclasses.replace(problem, proximity=problem.proximity.restricted(labels))
    settings = (
        s if given is None else dataclasses.replace(s, shooting=dataclasses.replace(s.shooting, lambda0=tuple(given)))
    )
    # over every pair, the shooting's last rollout records its motion: it is the check over every pair
    sub_scheme = type(scheme)(
        settings,
        limits=scheme.limits,
        chosen=scheme.chosen,
        effort=scheme.effort,
        watch=pair_watch(problem, active, pair_influence(problem.proximity, s.influence_distance)),
        recording=bool(active.all()),
    )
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
