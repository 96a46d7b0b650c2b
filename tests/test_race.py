"""The global scheme's attempts raced over processes (redundancy.schemes.race), in two rounds:
the attempt that meets the target with the least effort wins, whatever the processes; one
outrun stops."""

from __future__ import annotations

import dataclasses

import pytest

import redundancy
from redundancy.schemes.global_costate import GlobalCostate
from redundancy.schemes.motion_start import MOTION_BUDGET, MOTION_START
from redundancy.schemes.race import RACE_AFTER

#: (widened influence distance, zero start, substeps, from the motion start) -> (rollouts, meets the target)
PLAN = {(False, False, 1, False): (3 * RACE_AFTER, False),  # the first attempt: long, and it misses
        (False, False, 1, True): (RACE_AFTER // 4, False),  # the start fitted to a local motion: a quick miss
        (True, False, 1, False): (RACE_AFTER // 2, True),  # the widened one meets
        (False, True, 1, False): (RACE_AFTER // 4, True),  # the zero start meets
        (False, False, 4, False): (2 * RACE_AFTER, True)}  # more substeps: meets, with more effort
#: the motion start's own effort (its motion and the fit: redundancy.schemes.motion_start)
FIT = 2


def _stand_in(motion, d):
    """A continuation that spends its PLAN effort in counted (empty) rollouts, then returns
    least norm's motion, meeting the target or not as PLAN says (in a child process too: fork)."""

    def continuation(self, problem, progress, warm=None, first=None, **options):
        s = self.settings
        key = (s.influence_distance > 1.5 * d, s.shooting.lambda0 is not None, s.steps_per_segment, first is not None)
        rollouts, met = PLAN[key]
        run = self.effort.counted(lambda lambda0, jacobian: None, substeps=s.steps_per_segment)
        for _ in range(rollouts):
            run(None, False)
        return dataclasses.replace(motion, settings=self.record(), extra={
            "clearance_target_met": met, "rollouts_total": rollouts + (FIT if first else 0),
            "jacobian_rollouts_total": 0})

    return continuation


def _motion_start(scheme, problem):
    """A stand-in for redundancy.schemes.motion_start.motion_start: its effort, and a start."""
    scheme.effort.charge(FIT)
    return None, None, 1.0


def _stand_ins(monkeypatch, problem):
    from redundancy.schemes import global_costate, make_scheme

    d = make_scheme(problem, "global-costate").settings.influence_distance
    motion = redundancy.solve(problem, scheme="least-norm")
    monkeypatch.setattr(GlobalCostate, "_continuation", _stand_in(motion, d))
    monkeypatch.setattr(global_costate, "motion_start", _motion_start)


STARTS = ["first order", MOTION_START, "first order", "zero", "first order"]


def _raced(monkeypatch, processes: int, plan: dict | None = None):
    """The stand-in solve on ``processes``, with PLAN's entries ``plan`` changed."""
    problem = _problem(processes)
    for key, value in (plan or {}).items():
        monkeypatch.setitem(PLAN, key, value)
    _stand_ins(monkeypatch, problem)
    return redundancy.solve(problem)


def _problem(processes: int):
    import numpy as np

    problem = redundancy.load("thesis_vertical")
    path = problem.path
    fine = dataclasses.replace(path, targets=np.linspace(path.targets[0], path.targets[-1], 101),
                               dt=path.duration / 100)  # 100 segments: 1 substep chosen, so 3 more attempts
    bare = dataclasses.replace(problem.settings, Q=None, cost=None, influence_distance=None, clearance_target=0.5,
                               integrator="exact", start_processes=processes)
    return dataclasses.replace(problem, path=fine, settings=bare)


@pytest.mark.parametrize("processes", [1, 2, 4])
def test_the_widened_start_races_the_first_and_the_least_effort_wins(monkeypatch, processes):
    """The first round: the motion start (a quick miss), then the widened influence distance,
    race the first attempt (3 RACE_AFTER long, a miss); the widened one wins; the second round
    (the zero start, more substeps) is not run. One process (one attempt after another) and 2
    or 4 (raced) give the same answer."""
    result = _raced(monkeypatch, processes)
    attempts = result.extra["attempts"]
    assert [a["start"] for a in attempts] == STARTS
    assert [a["won"] for a in attempts] == [False, False, True, False, False]
    assert result.settings["influence_distance"] == pytest.approx(2 * attempts[0]["influence_distance"])
    assert attempts[1]["effort"] == FIT + RACE_AFTER // 4 and attempts[1]["clearance_target_met"] is False
    assert attempts[2]["effort"] == RACE_AFTER // 2 and "not run" in attempts[3] and "not run" in attempts[4]
    first = attempts[0]
    if processes == 1:  # the first attempt ran to its end before the others began
        assert first["effort"] == 3 * RACE_AFTER and first["clearance_target_met"] is False
    else:  # raced: stopped past the winner's effort, or (if the winner ended late) at its own end
        assert RACE_AFTER < first["effort"] <= 3 * RACE_AFTER
        assert "stopped" in first or first["clearance_target_met"] is False
    assert result.extra["rollouts_total"] == first["effort"] + FIT + RACE_AFTER // 4 + RACE_AFTER // 2


@pytest.mark.parametrize("processes", [1, 2, 4])
def test_where_the_first_round_misses_the_second_races_and_the_least_effort_wins(monkeypatch, processes):
    """The motion start and the widened one miss too: the zero start and more substeps race;
    both meet the target, the zero start with less effort wins; more substeps (each rollout
    counts 4) is stopped past that effort, or ends with more. The same answer on 1, 2 or 4
    processes."""
    result = _raced(monkeypatch, processes, {(True, False, 1, False): (RACE_AFTER // 2, False)})
    attempts = result.extra["attempts"]
    assert [a["won"] for a in attempts] == [False, False, False, True, False]
    assert result.extra["attempt_won"].startswith("zero") and result.settings["substeps"] == 1
    assert [a.get("clearance_target_met") for a in attempts[:4]] == [False, False, False, True]
    winner, substeps = attempts[3]["effort"], attempts[4]
    assert winner == RACE_AFTER // 4
    if processes == 1:
        assert "stopped" in substeps and substeps["effort"] == 4 * (winner // 4 + 1)
    assert winner < substeps["effort"] <= 4 * 2 * RACE_AFTER
    assert "stopped" in substeps or substeps["effort"] == 4 * 2 * RACE_AFTER


@pytest.mark.parametrize("processes", [1, 2, 4])
def test_the_motion_start_wins_where_it_meets_the_target_with_the_least_effort(monkeypatch, processes):
    """The start fitted to a local scheme's motion meets the target with less effort than the
    widened one: it wins, its effort counts its motion and fit, and the widened one (run after
    it, or beside it) is stopped past that effort or ends with more."""
    result = _raced(monkeypatch, processes, {(False, False, 1, True): (RACE_AFTER // 4, True)})
    attempts = result.extra["attempts"]
    assert [a["won"] for a in attempts] == [False, True, False, False, False]
    assert result.extra["attempt_won"].startswith(MOTION_START)
    assert attempts[1]["effort"] == FIT + RACE_AFTER // 4
    widened = attempts[2]
    assert "stopped" in widened or widened["effort"] == RACE_AFTER // 2
    if processes == 1:
        assert "stopped" in widened and widened["effort"] == FIT + RACE_AFTER // 4 + 1


@pytest.mark.parametrize("processes", [1, 2])
def test_a_motion_start_past_its_budget_stops_though_unbeaten(monkeypatch, processes):
    """A motion start that would meet the target only after more than MOTION_BUDGET stops there
    (it must not hold a core from the widened start), and the widened start wins."""
    result = _raced(monkeypatch, processes, {(False, False, 1, True): (2 * MOTION_BUDGET, True)})
    attempts = result.extra["attempts"]
    assert [a["won"] for a in attempts] == [False, False, True, False, False]
    assert "budget" in attempts[1]["stopped"] and MOTION_BUDGET < attempts[1]["effort"] <= MOTION_BUDGET + 1


def test_a_first_attempt_that_meets_the_target_early_runs_alone(monkeypatch):
    """Within RACE_AFTER the first attempt that meets the target is the answer, no other starts."""
    result = _raced(monkeypatch, 2, {(False, False, 1, False): (RACE_AFTER, True)})
    assert "attempts" not in result.extra and result.extra["clearance_target_met"]


def test_a_real_race_on_a_shipped_pose_problem_gives_the_winning_start_s_own_answer():
    """Shipped pose 003 (a 7-DOF pose task; its first attempt ends at a fold after about a minute):
    raced over 2 processes, the widened influence distance meets the target first, and the
    answer is that start's own: the same motion as a solve given that influence distance."""
    from pathlib import Path

    config = Path(__file__).resolve().parent.parent / "configs" / "problems" / "panda_pose" / "panda_pose_003.yaml"
    problem = redundancy.load(config)
    raced = redundancy.solve(dataclasses.replace(problem, settings=dataclasses.replace(problem.settings,
                                                                                      start_processes=2)))
    assert raced.status().ok, raced.status().message
    assert raced.min_clearance >= problem.settings.clearance_target
    won = [a for a in raced.extra["attempts"] if a["won"]]
    assert len(won) == 1 and raced.extra["attempt_won"].startswith(won[0]["start"])
    assert won[0]["influence_distance"] > raced.extra["attempts"][0]["influence_distance"]
    alone = redundancy.solve(dataclasses.replace(problem, settings=dataclasses.replace(
        problem.settings, influence_distance=won[0]["influence_distance"], start_processes=1)))
    assert alone.status().ok and "attempts" not in alone.extra
    assert abs(raced.q - alone.q).max() < 1e-12 and raced.extra["weight_scale"] == alone.extra["weight_scale"]


@pytest.mark.parametrize("budgets, running", [({MOTION_START: MOTION_BUDGET}, 2), ({}, 1)])
def test_an_attempt_with_a_budget_takes_no_core_of_its_own(budgets, running):
    """On 2 cores, beside the first attempt, one core is free: the motion start (budgeted) and
    the widened one both start at once; without the budget, only the first of them does."""
    import threading

    from redundancy.schemes.continuation import FirstSolutions
    from redundancy.schemes.race import Race

    settings = _problem(2).settings
    release = threading.Event()  # never set: the children wait until stopped
    race = Race(lambda *args: release.wait(60), [(settings, MOTION_START), (settings, "first order")],
                FirstSolutions(), cores=2, first_round=2, budgets=budgets)
    try:
        assert race.parallel
        race.start()
        assert len(race.running) == running and len(race.queue) == 2 - running
    finally:
        race.stop()
