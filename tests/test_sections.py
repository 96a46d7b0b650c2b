"""A Result's typed sections (redundancy.solver.sections): summary.json writes each section's keys
after the figures every result has, in the order of SECTIONS whatever order a solve set them in,
and a section that names a key every result has (iterations, rollouts) writes its value in that
key's place."""

from __future__ import annotations

import json
import pickle

import pytest

import redundancy
from redundancy.solver.sections import (
    AttemptRecord,
    ClearanceTargetRecord,
    ContinuationEntry,
    DescentRecord,
    FreeStartAttempt,
    FreeStartRecord,
    RaceRecord,
    RolloutTotals,
    WarmStartRecord,
)


@pytest.fixture(scope="module")
def plain():
    """A least-norm solve of the thesis' scene: no section of its own."""
    return redundancy.solve(redundancy.load("thesis_horizontal"), scheme="least-norm")


def _tail(summary: dict) -> list[str]:
    keys = list(summary)
    return keys[keys.index("wall_time_s") + 1 :]


def _fresh(result):
    """A copy of ``result`` without its sections."""
    return redundancy.Result(
        result.scheme_name,
        result.problem,
        result.trajectory,
        result.converged,
        path_tolerance=result.path_tolerance,
        settings=result.settings,
    )


def test_sections_are_written_in_one_order_whatever_order_they_were_set_in(plain):
    first, second = _fresh(plain), _fresh(plain)
    note = WarmStartRecord(used=False, reason="no costate")
    first.totals, first.warm_start, first.race = RolloutTotals(3, 1), note, RaceRecord(effort=4.0)
    second.race, second.warm_start, second.totals = RaceRecord(effort=4.0), note, RolloutTotals(3, 1)
    assert (
        _tail(first.summary())
        == _tail(second.summary())
        == ["rollouts_total", "jacobian_rollouts_total", "warm_start", "effort"]
    )
    assert first.summary()["warm_start"] == {"used": False, "reason": "no costate"}
    assert _tail(plain.summary()) == [] and plain.totals is None and plain.target is None


def test_a_section_set_again_takes_its_new_value(plain):
    result = _fresh(plain)
    result.target = ClearanceTargetRecord(0.3, False)
    result.race = RaceRecord(attempts=[], attempt_won=None)
    result.target = ClearanceTargetRecord(0.3, True, 2.0, 4.0, [1300.0, 1300.0])
    summary = result.summary()
    assert _tail(summary) == [
        "clearance_target",
        "clearance_target_met",
        "weight_scale",
        "weight_scale_tried",
        "weights",
        "attempts",
        "attempt_won",
    ]
    assert summary["clearance_target_met"] is True and result.weight_scale == 2.0
    result.descent = DescentRecord(7, 9, "L-BFGS-B: converged", 1e-3)
    keys = list(result.summary())
    assert keys.index("iterations") < keys.index("wall_time_s")  # every result's key, in its place
    assert result.summary()["iterations"] == 7 and result.summary()["rollouts"] == 9


def test_adopted_sections_replace_those_the_other_result_has(plain):
    mine, other = _fresh(plain), _fresh(plain)
    mine.totals, mine.fit = RolloutTotals(1, 0), "first order"
    other.totals, other.race = RolloutTotals(5, 2), RaceRecord(effort=2.0)
    mine.adopt_sections(other)
    assert (mine.totals, mine.race, mine.fit) == (other.totals, other.race, "first order")


def test_a_warm_note_under_a_record_is_the_record_written_over_it():
    note = WarmStartRecord(used=False, reason="its pairs differ")
    record = WarmStartRecord(
        used=True,
        weight_scale=2.0,
        converged=True,
        method="newton-broyden",
        iterations=3,
        newton_iterations=1,
        rollouts=4,
        jacobian_rollouts=1,
    )
    merged = {**note.summary()["warm_start"], **record.summary()["warm_start"]}  # as two dicts merge
    assert note.over(record).summary()["warm_start"] == merged
    assert list(note.over(record).summary()["warm_start"]) == list(merged)
    assert note.over(None) == note and WarmStartRecord().over(record) == record


SHOT = {"weight_scale": 2.0, "converged": True, "kind": "step", "iterations": 3, "rollouts": 9, "jacobian_rollouts": 2}


def test_a_continuation_entry_writes_the_keys_it_has_in_one_order():
    """A shooting's entry has seven keys (min_clearance None: no finite motion); the dp fit's two
    more; one stopped past its budget only its scale, kind, converged and why."""
    shot = ContinuationEntry(**SHOT, min_clearance=None)
    assert shot.as_dict() == {**SHOT, "min_clearance": None} and list(shot.as_dict()) == [*SHOT, "min_clearance"]
    fit = ContinuationEntry(**SHOT, min_clearance=0.5, dp_nodes=40, effort=1.5)
    assert list(fit.as_dict())[-3:] == ["min_clearance", "dp_nodes", "effort"] and fit.as_dict()["dp_nodes"] == 40
    stopped = ContinuationEntry(weight_scale=None, converged=False, kind="dp fit", stopped="past its budget")
    assert list(stopped.as_dict().items()) == [
        ("weight_scale", None),
        ("kind", "dp fit"),
        ("converged", False),
        ("stopped", "past its budget"),
    ]
    with pytest.raises(TypeError):  # keyword-only
        ContinuationEntry(2.0, True, "step")


def test_an_attempt_record_writes_its_answer_or_why_it_had_none():
    timeline = {"effort": 12.5, "begun_at_effort": 40.0, "won": False}
    done = AttemptRecord(
        start="zero",
        influence_distance=None,  # the settings' own: written as it is
        substeps=4,
        clearance_target_met=True,
        converged=True,
        min_clearance=0.31,
        wall_time_s=0.2,
        fit="maciejewski-klein",
        **timeline,
    )
    assert list(done.as_dict()) == [
        "start",
        "influence_distance",
        "substeps",
        "clearance_target_met",
        "converged",
        "min_clearance",
        "wall_time_s",
        "fit",
        "effort",
        "begun_at_effort",
        "won",
    ]
    assert "fit" not in AttemptRecord(start="zero", substeps=4, **timeline).as_dict()
    not_run = AttemptRecord(
        start="zero", influence_distance=0.2, substeps=1, status="not run", why="budget", **timeline
    )
    assert not_run.as_dict() == {
        "start": "zero",
        "influence_distance": 0.2,
        "substeps": 1,
        "not run": "budget",
        **timeline,
    }
    stopped = AttemptRecord(start="dp motion", status="stopped", why="dp finds no motion", **timeline)
    assert stopped.as_dict() == {"start": "dp motion", "stopped": "dp finds no motion", **timeline}
    with pytest.raises(TypeError):  # keyword-only
        AttemptRecord("zero", effort=1.0, begun_at_effort=0.0, won=False)


def test_a_free_start_writes_each_start_s_solve():
    failed = FreeStartAttempt(start=1, q0=[0.1, 0.2], exit=5, error="a step the robot cannot take")
    passed = FreeStartAttempt(start=2, q0=[0.3, 0.4], exit=0, min_clearance=None, wall_time_s=0.5)
    record = FreeStartRecord([0.3, 0.4], 2, "by", start=2, starts=4, passed=True, attempts=[failed, passed])
    written = record.summary()["free_start"]
    assert list(written) == ["q0", "tried", "by", "start", "starts", "passed", "attempts"]
    assert written["attempts"] == [
        {"start": 1, "q0": [0.1, 0.2], "exit": 5, "error": "a step the robot cannot take"},
        {"start": 2, "q0": [0.3, 0.4], "exit": 0, "min_clearance": None, "wall_time_s": 0.5},
    ]


def test_sections_survive_pickling_and_json(plain):
    """An attempt's Result comes back from its process pickled, its sections with it."""
    result = _fresh(plain)
    result.race, result.totals = RaceRecord(effort=2.0, effort_budget=10.0), RolloutTotals(5, 2)
    result.problem = None  # not sent back (redundancy.schemes.costate.race): the parent has it
    again = pickle.loads(pickle.dumps(result))
    result.problem = again.problem = plain.problem
    assert json.dumps(again.to_dict()["summary"]) == json.dumps(result.to_dict()["summary"])
    assert _tail(again.summary()) == ["rollouts_total", "jacobian_rollouts_total", "effort", "effort_budget"]
