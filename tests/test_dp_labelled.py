"""The shipped planar set labelled by ``dp``: the global scheme, given only the clearance target,
reaches it on feasible problems, and no scheme claims a target that dp proves out of reach.

Labels: a problem is feasible when dp's best minimum clearance (the maximin over the
discretised self-motion, from the given start) is at least its target. The shipped problems are
feasible by construction (their witness motions clear the target); the infeasible ones are the
same scenes with the target raised above dp's best.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

import redundancy
from redundancy.errors import ExitCode, SolveError
from redundancy.schemes import SCHEMES

pytestmark = pytest.mark.slow  # every test a dp labelling or a solve of a shipped set

SET = Path(__file__).resolve().parent.parent / "configs" / "problems" / "planar_position"
PROBLEMS = sorted(SET.glob("*.yaml"))
RAISED_BY = 0.3  #: planar units above dp's best: the infeasible variants' target


def _met(result, target: float) -> bool:
    """The sweep's success rule: exit 0, min clearance >= target, on the path."""
    return result.status().ok and result.min_clearance >= target and not result.off_path_points()


@pytest.fixture(scope="module")
def labelled():
    """(problem, dp result, feasible) for every shipped planar problem."""
    out = []
    for path in PROBLEMS:
        problem = redundancy.load(path)
        best = redundancy.solve(problem, scheme="dp")
        out.append((problem, best, best.min_clearance >= problem.settings.clearance_target))
    return out


def test_dp_labels_the_shipped_set_feasible_as_constructed(labelled):
    assert len(labelled) == 12
    assert all(feasible for _, _, feasible in labelled)


#: the problems the minimal config is solved on here: the whole set (planar_position_008, left
#: out while it took 41 s from the zero start in the second round, is met by the dp phase in
#: about 0.5 s: redundancy.schemes.costate.starts)
SOLVED_HERE = tuple(f"planar_position_{i:03d}" for i in range(12))


def test_the_minimal_config_reaches_the_feasible(labelled):
    by_name = {problem.name: (problem, feasible) for problem, _, feasible in labelled}
    missed = [
        name
        for name in SOLVED_HERE
        if not _met(redundancy.solve(by_name[name][0]), by_name[name][0].settings.clearance_target)
    ]
    assert all(by_name[name][1] for name in SOLVED_HERE) and not missed, missed


def test_a_target_dp_proves_out_of_reach_is_claimed_by_no_scheme(labelled):
    """Every scheme of the registry on a shipped problem whose target is raised above dp's best."""
    problem, dp, _ = labelled[6]  # a quick one
    target = dp.min_clearance + RAISED_BY
    # the continuation gives up at a weight scale of 30 rather than 1000 (the suite's budget; the
    # verdict is the same: exit 4 with the best found)
    settings = dataclasses.replace(problem.settings, clearance_target=target, max_weight_scale=30.0)
    raised = dataclasses.replace(problem, settings=settings)
    claimed = {}
    for name in SCHEMES:
        try:
            result = redundancy.solve(raised, scheme=name)
        except SolveError:  # e.g. an infeasible QP: it claims nothing
            continue
        claimed[name] = _met(result, target)
        if name == "global-costate":
            assert result.status().code == ExitCode.TARGET_NOT_MET
            assert "best min clearance" in result.status().message
            assert result.min_clearance <= dp.min_clearance + 1e-6 * problem.reach
    assert {"least-norm", "global-costate", "dp"} <= set(claimed)
    assert not any(claimed.values()), claimed


def test_a_target_out_of_reach_ends_at_the_effort_budget_with_its_best(labelled):
    """The minimal config with a small effort budget on a target dp proves out of reach: exit 4,
    saying the budget was spent and the best clearance (dp's motion's, from the planar arm's dp
    phase); every attempt that ran began before the budget, and those after it were not run."""
    problem, dp, _ = labelled[6]
    budget = 40.0
    settings = dataclasses.replace(
        problem.settings, clearance_target=dp.min_clearance + RAISED_BY, effort_budget=budget
    )
    result = redundancy.solve(dataclasses.replace(problem, settings=settings))
    status = result.status()
    assert status.code == ExitCode.TARGET_NOT_MET
    assert f"its effort budget of {budget:g} rollouts spent" in status.message and "\n" not in status.message
    assert result.race.effort >= budget and result.race.effort_budget == budget
    attempts = result.race.attempts
    ran = [a for a in attempts if a.status != "not run"]
    assert all(a.begun_at_effort < budget for a in ran)
    assert len(ran) < len(attempts)
    assert all("effort budget" in a.why for a in attempts if a.status == "not run")
    assert dp.min_clearance - 0.05 <= result.min_clearance <= dp.min_clearance + 1e-6 * problem.reach
