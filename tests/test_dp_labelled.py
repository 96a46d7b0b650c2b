"""The shipped planar set labelled by ``dp``: the global scheme, given only the clearance target,
reaches it on the feasible problems, and no scheme claims a target that dp proves out of reach.

Labels: a problem is feasible when dp's best minimum clearance (the maximin over the
discretised self-motion, from the given start) is at least its target. The shipped problems are
feasible by construction (their witness motions clear the target); the infeasible ones are the
same scenes with the target raised above dp's best.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest

import redundancy
from redundancy.errors import ExitCode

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


def test_the_minimal_config_reaches_95_percent_of_the_feasible(labelled):
    feasible = [(p, dp) for p, dp, ok in labelled if ok]
    reached = [p.name for p, _ in feasible if _met(redundancy.solve(p), p.settings.clearance_target)]
    assert len(reached) >= math.ceil(0.95 * len(feasible)), sorted({p.name for p, _ in feasible} - set(reached))


@pytest.mark.parametrize("index", [0, 5])
def test_a_target_dp_proves_out_of_reach_is_claimed_by_no_scheme(labelled, index):
    problem, dp, _ = labelled[index]
    target = dp.min_clearance + RAISED_BY
    raised = dataclasses.replace(problem, settings=dataclasses.replace(problem.settings, clearance_target=target))
    for name in ("least-norm", "global-costate", "dp"):
        result = redundancy.solve(raised, scheme=name)
        assert not _met(result, target), name
    costate = redundancy.solve(raised, scheme="global-costate")
    assert costate.status().code == ExitCode.TARGET_NOT_MET
    assert "best min clearance" in costate.status().message
    assert costate.min_clearance <= dp.min_clearance + 1e-6 * problem.reach
