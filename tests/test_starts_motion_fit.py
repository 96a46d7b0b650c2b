"""The global scheme's start fitted to another scheme's motion (redundancy.schemes.costate.starts):
on an extremal of the scheme itself the fit gives back that extremal's weight scale and
lambda(t0); a motion without a null-space part gives no start; where it gives one, the solve's
attempt from it is the one shooting from that start, won or not."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import redundancy
from redundancy.schemes import make_scheme
from redundancy.schemes.costate.signals import NoMotionStart
from redundancy.schemes.costate.starts import (
    FIRST_ORDER_SCALE,
    MOTION_START,
    first_order_costate,
    fitted_start,
    motion_start,
)

from helpers import SETS

PROBLEM = SETS / "planar_position" / "planar_position_000.yaml"


def _one_step_problem(terminal_weight: float = 0.0):
    """Shipped planar 000 with the one-step integrator (each step ``dq = J_e+ e + h N alpha``, so
    a rollout's null-space velocity is eq. 32's push exactly) and no joint-limit guard."""
    problem = redundancy.load(PROBLEM)
    settings = dataclasses.replace(problem.settings, integrator="one-step", terminal_weight=terminal_weight)
    return dataclasses.replace(problem, settings=settings)


@pytest.mark.parametrize("scale, terminal_weight", [(0.5, 0.0), (2.0, 0.0), (1.0, 0.5)])
def test_the_fit_gives_back_an_extremal_s_own_weight_scale_and_costate(scale, terminal_weight):
    """The fit along an extremal of the scheme (shot to lambda(t1) = 0, or to -w dl/dx_k with a
    terminal weight w in s, at ``scale`` x Q) is that extremal: the same weight scale and
    lambda(t0), to the shooting's tolerance (an independent check: the fit knows nothing of the
    shooting)."""
    problem = _one_step_problem(terminal_weight)
    scheme = make_scheme(problem)
    guess = first_order_costate(
        scheme.residual_map(problem, scale=FIRST_ORDER_SCALE), FIRST_ORDER_SCALE, scheme.costate_size(problem)
    ).lambda0
    report = scheme.shoot(problem, scale, scale * guess, None)
    assert report.converged and np.any(report.lambda0 != 0.0)
    G0, fitted = fitted_start(scheme, problem, report.outcome.payload.q)
    assert fitted == pytest.approx(scale, rel=1e-8)
    np.testing.assert_allclose(fitted * G0, report.lambda0, rtol=0, atol=1e-8 * np.abs(report.lambda0).max())


def test_least_norm_s_motion_gives_no_start():
    """Least norm's motion has no null-space part: nothing to fit a push to."""
    problem = _one_step_problem()
    scheme = make_scheme(problem)
    motion = redundancy.solve(problem, scheme="least-norm").trajectory
    assert motion.clearance.min() < scheme.settings.influence_distance  # G is not zero: the pairs come near
    with pytest.raises(NoMotionStart, match="no null-space part"):
        fitted_start(scheme, problem, motion.q)


@pytest.mark.slow
@pytest.mark.parametrize("processes", [1, 2])
def test_a_raced_solve_won_by_the_motion_start_gives_that_start_s_own_answer(monkeypatch, processes):
    """Shipped planar 004: the first-order costate's continuation is long (about 80 plain-rollout
    equivalents) and the start fitted to Maciejewski-Klein's motion meets the target with less:
    it wins, on one process or raced over two, and the answer is the continuation from that
    start alone (the same motion and weight scale), its record led by the fit. (Without the dp
    phase, which meets the target before either: tests/test_starts_dp_fit.py.)"""
    from redundancy.schemes.costate import starts

    monkeypatch.setattr(starts, "oracle_applies", lambda scheme, problem: False)
    problem = redundancy.load(SETS / "planar_position" / "planar_position_004.yaml")
    problem = dataclasses.replace(problem, settings=dataclasses.replace(problem.settings, start_processes=processes))
    raced = redundancy.solve(problem)
    assert raced.status().ok and raced.min_clearance >= problem.settings.clearance_target
    assert raced.race.attempt_won.startswith(MOTION_START)
    efforts = {a.start: a.effort for a in raced.race.attempts[:2]}
    assert efforts[MOTION_START] < efforts["first order"]
    scheme = make_scheme(problem)
    start = motion_start(scheme, problem)
    alone = scheme.continuation(problem, None, first=start)
    assert alone.continuation[0] == start.record and start.record.kind == "motion fit"
    assert alone.continuation[1].weight_scale == start.scale > 0
    assert abs(raced.q - alone.q).max() < 1e-12 and raced.target.weight_scale == alone.target.weight_scale


def test_an_attempt_from_the_motion_start_whose_shooting_misses_ends_there():
    """Shipped planar 008: Maciejewski-Klein's motion hits the ball, and the shooting from its
    start converges to an extremal that still does: the attempt ends with that shooting (no
    tangent, no steps, no lower scales), short of the target."""
    problem = redundancy.load(SETS / "planar_position" / "planar_position_008.yaml")
    scheme = make_scheme(problem)
    start = motion_start(scheme, problem)
    result = scheme.continuation(problem, None, first=start)
    kinds = [entry.kind for entry in result.continuation]
    assert result.converged and result.target.met is False
    assert result.min_clearance < problem.settings.clearance_target
    assert kinds[0] == "motion fit" and kinds.count("step") == 1 and not {"tangent", "sensitivities"} & set(kinds)
    assert result.target.weight_scale == start.scale


@pytest.mark.slow
def test_where_the_motion_start_s_shooting_fails_the_descended_start_meets_the_target():
    """Shipped planar 000: the shooting from the start fitted to Maciejewski-Klein's motion does
    not converge; five L-BFGS iterations on the scheme's cost from that motion lead to a motion
    whose fit gives a start, and the one shooting from it converges and meets the target. The
    attempt's answer is that one, its record led by both starts'."""
    from redundancy.schemes.costate.starts import DESCENT_EVALUATIONS, DESCENT_ITERATIONS, motion_attempt

    problem = redundancy.load(PROBLEM)
    scheme = make_scheme(problem)
    plain = scheme.continuation(problem, None, first=motion_start(scheme, problem))
    assert not plain.converged and plain.min_clearance < problem.settings.clearance_target
    result = motion_attempt(make_scheme(problem), problem)
    assert result.fit == "maciejewski-klein, descended" and result.converged
    assert result.target.met and result.min_clearance >= problem.settings.clearance_target
    kinds = [entry.kind for entry in result.continuation]
    assert kinds[0] == "motion fit" and "descended fit" in kinds
    descended = result.continuation[kinds.index("descended fit")]
    # L-BFGS's rollouts with their sweeps: at least one per iteration, and within the cap (+ its last point's)
    assert DESCENT_ITERATIONS < descended.rollouts <= DESCENT_EVALUATIONS + 1
    assert result.target.weight_scale == descended.weight_scale > 0
