"""The global scheme's attempts raced over processes (redundancy.schemes.race), in two rounds:
the attempt that meets the target with the least effort wins, whatever the processes; one
outrun stops."""

from __future__ import annotations

import dataclasses

import pytest

import redundancy
from redundancy.schemes.global_costate import GlobalCostate
from redundancy.schemes.race import RACE_AFTER

#: (widened influence distance, zero start, substeps) -> (rollouts, meets the target)
PLAN = {(False, False, 1): (3 * RACE_AFTER, False),  # the first attempt: long, and it misses
        (True, False, 1): (RACE_AFTER // 2, True),  # the widened one meets
        (False, True, 1): (RACE_AFTER // 4, True),  # the zero start meets
        (False, False, 4): (2 * RACE_AFTER, True)}  # more substeps: meets, with more effort


def _stand_in(motion, d):
    """A continuation that spends its PLAN effort in counted (empty) rollouts, then returns
    least norm's motion, meeting the target or not as PLAN says (in a child process too: fork)."""

    def continuation(self, problem, progress, warm=None, **options):
        s = self.settings
        rollouts, met = PLAN[(s.influence_distance > 1.5 * d, s.shooting.lambda0 is not None, s.steps_per_segment)]
        run = self.effort.counted(lambda lambda0, jacobian: None, substeps=s.steps_per_segment)
        for _ in range(rollouts):
            run(None, False)
        return dataclasses.replace(motion, settings=self.record(), extra={
            "clearance_target_met": met, "rollouts_total": rollouts, "jacobian_rollouts_total": 0})

    return continuation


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
    """The first round: the widened influence distance races the first attempt (3 RACE_AFTER
    long, a miss) and wins; the second round (the zero start, more substeps) is not run. One
    process (one attempt after another) and 2 or 4 (raced) give the same answer."""
    from redundancy.schemes import make_scheme

    problem = _problem(processes)
    d = make_scheme(problem, "global-costate").settings.influence_distance
    motion = redundancy.solve(problem, scheme="least-norm")
    monkeypatch.setattr(GlobalCostate, "_continuation", _stand_in(motion, d))
    result = redundancy.solve(problem)
    attempts = result.extra["attempts"]
    assert [a["start"] for a in attempts] == ["first order", "first order", "zero", "first order"]
    assert [a["won"] for a in attempts] == [False, True, False, False]
    assert result.settings["influence_distance"] == pytest.approx(2 * d)
    assert attempts[1]["effort"] == RACE_AFTER // 2 and "not run" in attempts[2] and "not run" in attempts[3]
    first = attempts[0]
    if processes == 1:  # the first attempt ran to its end before the widened one began
        assert first["effort"] == 3 * RACE_AFTER and first["clearance_target_met"] is False
    else:  # raced: stopped past the winner's effort, or (if the winner ended late) at its own end
        assert RACE_AFTER < first["effort"] <= 3 * RACE_AFTER
        assert "stopped" in first or first["clearance_target_met"] is False
    assert result.extra["rollouts_total"] == first["effort"] + RACE_AFTER // 2


@pytest.mark.parametrize("processes", [1, 2, 4])
def test_where_the_first_round_misses_the_second_races_and_the_least_effort_wins(monkeypatch, processes):
    """The widened start misses too: the zero start and more substeps race; both meet the
    target, the zero start with less effort wins; more substeps (each rollout counts 4) is
    stopped past that effort, or ends with more. The same answer on 1, 2 or 4 processes."""
    from redundancy.schemes import make_scheme

    problem = _problem(processes)
    d = make_scheme(problem, "global-costate").settings.influence_distance
    motion = redundancy.solve(problem, scheme="least-norm")
    monkeypatch.setitem(PLAN, (True, False, 1), (RACE_AFTER // 2, False))
    monkeypatch.setattr(GlobalCostate, "_continuation", _stand_in(motion, d))
    result = redundancy.solve(problem)
    attempts = result.extra["attempts"]
    assert [a["won"] for a in attempts] == [False, False, True, False]
    assert result.extra["attempt_won"].startswith("zero") and result.settings["substeps"] == 1
    assert [a.get("clearance_target_met") for a in attempts[:3]] == [False, False, True]
    winner, substeps = attempts[2]["effort"], attempts[3]
    assert winner == RACE_AFTER // 4
    if processes == 1:
        assert "stopped" in substeps and substeps["effort"] == 4 * (winner // 4 + 1)
    assert winner < substeps["effort"] <= 4 * 2 * RACE_AFTER
    assert "stopped" in substeps or substeps["effort"] == 4 * 2 * RACE_AFTER


def test_a_first_attempt_that_meets_the_target_early_runs_alone(monkeypatch):
    """Within RACE_AFTER the first attempt that meets the target is the answer, no other starts."""
    problem = _problem(2)
    from redundancy.schemes import make_scheme

    d = make_scheme(problem, "global-costate").settings.influence_distance
    motion = redundancy.solve(problem, scheme="least-norm")
    monkeypatch.setitem(PLAN, (False, False, 1), (RACE_AFTER, True))
    monkeypatch.setattr(GlobalCostate, "_continuation", _stand_in(motion, d))
    result = redundancy.solve(problem)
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
