"""A Result's typed sections (redundancy.solver.sections): summary.json writes each section's keys
after the figures every result has, in the order of SECTIONS whatever order a solve set them in,
and a section that names a key every result has (iterations, rollouts) writes its value in that
key's place."""

from __future__ import annotations

import json
import pickle

import pytest

import redundancy
from redundancy.solver.sections import ClearanceTargetRecord, DescentRecord, RaceRecord, RolloutTotals, WarmStartRecord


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


def test_sections_survive_pickling_and_json(plain):
    """An attempt's Result comes back from its process pickled, its sections with it."""
    result = _fresh(plain)
    result.race, result.totals = RaceRecord(effort=2.0, effort_budget=10.0), RolloutTotals(5, 2)
    result.problem = None  # not sent back (redundancy.schemes.costate.race): the parent has it
    again = pickle.loads(pickle.dumps(result))
    result.problem = again.problem = plain.problem
    assert json.dumps(again.to_dict()["summary"]) == json.dumps(result.to_dict()["summary"])
    assert _tail(again.summary()) == ["rollouts_total", "jacobian_rollouts_total", "effort", "effort_budget"]
