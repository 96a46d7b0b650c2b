"""The global scheme's active set of pairs (redundancy.schemes.costate.active_set): costates only for the
pairs that come within the influence distance, the same extremal as over every pair, and a pair
that comes near joins."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import redundancy
from redundancy.kinematics.state import KinematicState
from redundancy.schemes import make_scheme
from redundancy.schemes.costate.active_set import costate_rows, embed, embed_jacobian, pair_watch
from redundancy.schemes.costate.signals import PairsJoin
from redundancy.solver.sections import ContinuationEntry

from helpers import SETS

PROBLEM = SETS / "panda_position" / "panda_position_000.yaml"


@pytest.fixture(scope="module")
def solved():
    """The first attempt's continuation on the active pairs (the race's other attempts aside)."""
    problem = redundancy.load(PROBLEM)
    scheme = make_scheme(problem)
    return problem, scheme, scheme.continuation(problem, None)


def test_a_restricted_proximity_gives_the_same_pairs():
    problem = redundancy.load(PROBLEM)
    labels = problem.pair_labels[1::2]
    part = problem.proximity.restricted(labels)
    state = KinematicState(problem.robot, problem.q0)
    every, some = problem.proximity.compute(state, 0.0), part.compute(state, 0.0)
    index = [problem.pair_labels.index(label) for label in labels]
    assert [p.label for p in part.pairs] == labels
    np.testing.assert_array_equal(some.clearance, every.clearance[index])
    np.testing.assert_array_equal(some.jacobian, every.jacobian[index])


def test_embedding_puts_the_active_pairs_rows_in_place():
    active = np.array([False, True, False, True])
    np.testing.assert_array_equal(costate_rows(active, 3), [3, 4, 5, 9, 10, 11])
    np.testing.assert_array_equal(embed(np.arange(1.0, 7.0), active, 3), [0, 0, 0, 1, 2, 3, 0, 0, 0, 4, 5, 6])
    J = embed_jacobian(np.full((6, 6), 2.0), active, 3)
    assert J[3, 9] == 2.0 and J[0, 0] == 1.0 and J[0, 3] == 0.0 and J.shape == (12, 12)


@pytest.mark.slow
def test_the_active_set_gives_the_extremal_over_every_pair(solved):
    """The answer on the active pairs, checked over every pair: the pairs left out stay beyond the
    influence distance all along (so their cost and costate are zero), the residual over every
    pair (a fresh rollout) is within the tolerance, and the continuation over every pair from the
    same start reaches the same weights and motion."""
    problem, scheme, result = solved
    assert result.target.met
    active = np.isin(problem.pair_labels, result.active_set.pairs)
    assert 0 < active.sum() < active.size
    rows = len(problem.robot.point_rows)
    assert result.trajectory.clearance[:, ~active].min() >= scheme.settings.influence_distance
    outside = np.setdiff1d(np.arange(result.shooting.lambda0.size), costate_rows(active, rows))
    np.testing.assert_array_equal(result.shooting.lambda0[outside], 0.0)
    scale = result.target.weight_scale
    fresh = scheme.residual_map(problem, scale=scale)(result.shooting.lambda0, False)
    assert np.linalg.norm(fresh.residual) <= 2 * scheme.settings.shooting.tol
    every = scheme.continuation(problem, None, every_pair=True)
    assert every.target.weight_scale == pytest.approx(scale, rel=1e-9)
    assert np.abs(every.shooting.lambda0 - result.shooting.lambda0).max() < 1e-8
    assert np.abs(every.trajectory.q - result.trajectory.q).max() < 1e-8
    assert result.cost.cost == pytest.approx(every.cost.cost, rel=1e-8)


@pytest.mark.slow
def test_a_pair_that_comes_near_joins(solved):
    """The watch measures the other pairs' clearance along a shooting's motion by its own distance
    queries: within the influence distance none comes near (the answer's), within a distance just
    past the nearest of them, exactly those pairs join."""
    problem, scheme, result = solved
    active = np.isin(problem.pair_labels, result.active_set.pairs)
    pair_watch(problem, active, scheme.settings.influence_distance)(result.shooting, 1.0)  # does not raise
    closest = result.trajectory.clearance.min(axis=0)
    distance = 1.01 * closest[~active].min()
    with pytest.raises(PairsJoin) as join:
        pair_watch(problem, active, distance)(result.shooting, 2.0)
    np.testing.assert_array_equal(join.value.near, active | (closest < distance))
    assert join.value.scale == 2.0 and join.value.near.sum() > active.sum()


@pytest.mark.slow
def test_an_attempt_whose_first_solution_repeats_an_earlier_one_stops(solved):
    """continuation.check_seen: an attempt's first solution is recorded; the same motion at the
    same weights in a later attempt raises SameExtremal with the rollouts so far (not within the
    same attempt); another motion, or the same at other weights, is recorded beside it."""
    from redundancy.schemes.costate.continuation import SAME_MOTION, FirstSolutions, check_seen
    from redundancy.schemes.costate.signals import SameExtremal

    _, _, result = solved
    history = [
        ContinuationEntry(weight_scale=1.0, converged=True, kind="step", rollouts=5, jacobian_rollouts=1),
        ContinuationEntry(weight_scale=1.0, converged=True, kind="step", rollouts=2, jacobian_rollouts=0),
    ]
    seen = FirstSolutions()
    check_seen(seen, 1.0, result.shooting, history)
    check_seen(seen, 1.0, result.shooting, history)  # the same attempt: recorded again, no stop
    seen.next_attempt()
    with pytest.raises(SameExtremal) as same:
        check_seen(seen, 1.0, result.shooting, history)
    assert (same.value.rollouts, same.value.jacobian_rollouts) == (7, 1)
    check_seen(seen, 2.0, result.shooting, history)
    moved = result.trajectory.q.copy()
    moved[-1, 0] += 2 * SAME_MOTION
    shot = result.shooting
    other = dataclasses.replace(
        shot, outcome=dataclasses.replace(shot.outcome, payload=dataclasses.replace(result.trajectory, q=moved))
    )
    check_seen(seen, 1.0, other, history)
    assert len(seen.earlier) == 2 and len(seen.current) == 2


@pytest.mark.slow
def test_where_every_pair_is_active_the_shootings_rollout_is_the_check():
    """Shipped planar 004's dp phase widens the influence distance past both pairs: the round's
    shooting records its motion (``recording``), so the check over every pair runs no rollout of its
    own; a fresh rollout from the answer's lambda(t0) gives the same residual, motion and cost."""
    from redundancy.schemes.costate.motion import own_cost

    problem = redundancy.load(SETS / "planar_position" / "planar_position_004.yaml")
    result = redundancy.solve(problem)
    assert result.target.met and len(result.active_set.pairs) == problem.proximity.size
    check = result.continuation[-1]
    assert check.kind == "every pair" and check.rollouts == 0
    scheme = make_scheme(problem)
    wide = type(scheme)(
        dataclasses.replace(scheme.settings, influence_distance=result.settings["influence_distance"]),
        limits=scheme.limits,
        chosen=scheme.chosen,
    )
    scale = result.target.weight_scale
    fresh = wide.residual_map(problem, scale=scale)(result.shooting.lambda0, False)
    np.testing.assert_array_equal(fresh.residual, result.shooting.outcome.residual)
    np.testing.assert_array_equal(fresh.payload.q, result.trajectory.q)
    assert own_cost(wide, problem, result.shooting.lambda0, scale) == (result.cost.cost, result.cost.eq31)


@pytest.mark.slow
def test_the_round_over_every_pair_starts_from_the_last_solution(monkeypatch, solved):
    """Past ACTIVE_ROUNDS the last round takes every pair, from the costate of the last round's
    solution put in place over every pair (here the first round ends by a pair joining, so that
    solution is over more pairs than the round's, and fewer than every pair)."""
    import redundancy.schemes.costate.active_set as active_set

    problem, scheme, result = solved
    real, joined = active_set.pair_watch, []

    def watch_once(problem, active, distance):
        inner = real(problem, active, distance)

        def watch(report, scale):
            if not joined and report.converged:
                near = active.copy()
                near[np.flatnonzero(~active)[0]] = True  # one more pair joins
                joined.append(int(near.sum()))
                raise PairsJoin(report, scale, near)
            if inner is not None:
                inner(report, scale)

        return watch

    monkeypatch.setattr(active_set, "ACTIVE_ROUNDS", 1)
    monkeypatch.setattr(active_set, "pair_watch", watch_once)
    fresh = make_scheme(problem)
    answer = fresh.continuation(problem, None)
    assert joined and joined[0] < problem.proximity.size
    assert answer.active_set.rounds == 2 and len(answer.active_set.pairs) == problem.proximity.size
    assert answer.converged and answer.shooting.lambda0.size == fresh.costate_size(problem)
    assert answer.warm_start is None  # the second round's start is the set's own: no caller's warm start to report
