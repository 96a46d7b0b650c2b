"""The start fitted to dp's motion (redundancy.schemes.costate.starts): on the planar arm it leads the
first attempt, and it meets the target where the good motion passes the obstacle on the side no
other start reaches."""

from __future__ import annotations

import pytest

import redundancy
from redundancy.schemes import make_scheme
from redundancy.schemes.costate.starts import INFLUENCE_PER_CLEARANCE, ORACLE_START, oracle_applies, oracle_attempt

from helpers import SETS

pytestmark = pytest.mark.slow  # each test on one dp-started solve (a module fixture)


@pytest.fixture(scope="module")
def seed17_001():
    """Generated planar problem 001 of seed 17 (frozen, limits off: tests/data/README.md): least
    norm drives link 2 into the ball; dp keeps 2.2 of clearance, passing the ball on the other side."""
    return redundancy.load(SETS / "planar_seed17" / "planar_position_001.yaml")


def test_the_dp_start_meets_the_target_where_the_local_motions_stay_on_least_norm_s_side(seed17_001):
    """Maciejewski-Klein's and gradient projection's motions stay inside the ball (the starts
    fitted to them, and the first-order one, end at -0.47 to -0.59: BENCHMARKS.md); the solve
    meets the target from dp's motion, in its first phase, at the influence distance widened to
    INFLUENCE_PER_CLEARANCE x dp's clearance."""
    problem = seed17_001
    target = problem.settings.clearance_target
    for local in ("maciejewski-klein", "gradient-projection"):
        assert redundancy.solve(problem, scheme=local).min_clearance < 0.0
    result = redundancy.solve(problem)
    assert result.status().ok, result.status().message
    assert result.target.met and result.min_clearance >= target
    assert result.race.attempt_won.startswith(ORACLE_START) and len(result.race.attempts) == 1
    dp_fit = result.continuation[0]
    assert dp_fit.kind == "dp fit" and dp_fit.min_clearance > 2.0
    assert result.settings["influence_distance"] == pytest.approx(INFLUENCE_PER_CLEARANCE * dp_fit.min_clearance)
    assert result.max_tracking_error < 1e-9 * problem.reach


def test_the_dp_start_applies_only_where_the_product_chose_and_dp_is_in_closed_form(seed17_001):
    """Not on a tuned config (the thesis' own), not where the influence distance is given (the
    start would change it), not on a 7-DOF arm (dp by continuation takes about a minute there)."""
    import dataclasses

    assert oracle_applies(make_scheme(seed17_001), seed17_001)
    given = dataclasses.replace(seed17_001, settings=dataclasses.replace(seed17_001.settings, influence_distance=1.5))
    assert not oracle_applies(make_scheme(given), given)
    thesis = redundancy.load("thesis_vertical")
    assert not oracle_applies(make_scheme(thesis), thesis)
    pose = redundancy.load(SETS / "panda_pose" / "panda_pose_000.yaml")
    assert not oracle_applies(make_scheme(pose), pose)


def test_the_dp_start_alone_is_the_phase_s_answer(seed17_001):
    """oracle_attempt run alone gives the solve's answer: the same motion."""
    alone = oracle_attempt(make_scheme(seed17_001), seed17_001)
    raced = redundancy.solve(seed17_001)
    assert alone.fit == ORACLE_START and alone.target.met
    assert abs(alone.q - raced.q).max() < 1e-12
