"""The global scheme's attempts raced over processes (redundancy.schemes.costate.race), in two rounds:
the attempt that meets the target with the least effort wins, whatever the processes; one
outrun stops."""

from __future__ import annotations

import dataclasses

import pytest

import redundancy
from redundancy.schemes import defaults
from redundancy.schemes.costate.race import RACE_AFTER
from redundancy.schemes.costate.scheme import GlobalCostate
from redundancy.schemes.costate.starts import ATTEMPT_BUDGET, DESCENT_BUDGET, MOTION_BUDGET, MOTION_START, Start
from redundancy.solver.checks import Verdict
from redundancy.solver.sections import ClearanceTargetRecord, ContinuationEntry, RolloutTotals

from helpers import SETS

#: (widened influence distance, zero start, substeps, the fitted start's kind) -> (rollouts, meets the target)
PLAN = {
    (False, False, 1, None): (3 * RACE_AFTER, False),  # the first attempt: long, and it misses
    # the start fitted to a local motion: a quick miss
    (False, False, 1, "maciejewski-klein"): (RACE_AFTER // 4, False),
    (False, False, 1, "descended"): (RACE_AFTER // 4, False),  # and the one after a descent from that motion
    (False, False, 1, "gradient-projection"): (RACE_AFTER // 4, False),  # and the one fitted to another
    (True, False, 1, None): (RACE_AFTER // 2, True),  # the widened one meets
    (False, True, 1, None): (RACE_AFTER // 4, True),  # the zero start meets
    (False, False, 4, None): (2 * RACE_AFTER, True),  # more substeps: meets, with more effort
    "dp fit": (RACE_AFTER // 4, False),
}  # the first attempt's dp phase (where it applies): a quick miss
#: the motion start's own effort (its motion and the fit), and the descent's (redundancy.schemes.costate.starts)
FIT, DESCENT = 2, 3
#: the motion attempt's effort when its three starts miss as PLAN says
MOTION_MISS = FIT + RACE_AFTER // 4 + DESCENT + RACE_AFTER // 4 + FIT + RACE_AFTER // 4
#: the first attempt's effort when the widened start begins (the first rollout past RACE_AFTER)
WIDENED_AT = RACE_AFTER + 1


def _stand_in(motion, d):
    """A continuation that spends its PLAN effort in counted (empty) rollouts, then returns
    least norm's motion, meeting the target or not as PLAN says (in a child process too: fork)."""

    def continuation(self, problem, progress, warm=None, first=None, **options):
        s = self.settings
        key = (
            "dp fit"
            if first and first.record.kind == "dp fit"
            else (
                s.influence_distance > 1.5 * d,
                s.shooting.lambda0 is not None,
                s.steps_per_segment,
                first.record.kind if first else None,
            )
        )
        rollouts, met = PLAN[key]
        run = self.effort.counted(lambda lambda0, jacobian: None, substeps=s.steps_per_segment)
        for _ in range(rollouts):
            run(None, False)
        result = dataclasses.replace(
            motion,
            settings=self.record(),
            totals=RolloutTotals(rollouts + (FIT if first else 0), 0),
            target=ClearanceTargetRecord(problem.settings.clearance_target, met),
            continuation=[first.record] if first else [],
        )
        if met:
            result.__dict__["_verdict"] = Verdict(())  # the one that meets passes every check
        return result

    return continuation


def _local_motion(scheme, problem, local):
    """A stand-in for redundancy.schemes.costate.starts.local_motion: its effort, no motion."""
    scheme.effort.charge(FIT)


def _motion_start(scheme, problem, motion, name):
    """A stand-in for motion_start: a start named by the local scheme (PLAN's key)."""
    return Start(None, ContinuationEntry(weight_scale=1.0, converged=True, kind=name), 1.0)


def _descended_start(scheme, *args):
    """A stand-in for descended_start: its effort, a start."""
    scheme.effort.charge(DESCENT)
    return Start(None, ContinuationEntry(weight_scale=1.0, converged=True, kind="descended"), 1.0)


def _stand_ins(monkeypatch, problem, oracle: bool = False):
    """The stand-ins; without ``oracle``, no dp phase (redundancy.schemes.costate.starts) leads the
    first attempt."""
    from redundancy.schemes import make_scheme
    from redundancy.schemes.costate import starts

    d = make_scheme(problem, "global-costate").settings.influence_distance
    motion = redundancy.solve(problem, scheme="least-norm")
    monkeypatch.setattr(GlobalCostate, "continuation", _stand_in(motion, d))
    monkeypatch.setattr(starts, "local_motion", _local_motion)
    monkeypatch.setattr(starts, "motion_start", _motion_start)
    monkeypatch.setattr(starts, "descended_start", _descended_start)
    if not oracle:
        monkeypatch.setattr(starts, "oracle_applies", lambda scheme, problem: False)


STARTS = ["first order", MOTION_START, "first order", "zero", "first order"]


def _raced(monkeypatch, processes: int, plan: dict | None = None, oracle: bool = False):
    """The stand-in solve on ``processes``, with PLAN's entries ``plan`` changed."""
    problem = _problem(processes)
    for key, value in (plan or {}).items():
        monkeypatch.setitem(PLAN, key, value)
    _stand_ins(monkeypatch, problem, oracle)
    return redundancy.solve(problem)


def _problem(processes: int):
    import numpy as np

    problem = redundancy.load("thesis_vertical")
    path = problem.path
    fine = dataclasses.replace(
        path, targets=np.linspace(path.targets[0], path.targets[-1], 101), dt=path.duration / 100
    )  # 100 segments: 1 substep chosen, so 3 more attempts
    bare = dataclasses.replace(
        problem.settings,
        Q=None,
        cost=None,
        influence_distance=None,
        clearance_target=0.5,
        integrator="exact",
        start_processes=processes,
    )
    return dataclasses.replace(problem, path=fine, settings=bare)


@pytest.mark.parametrize("processes", [1, 2, 4])
def test_the_widened_start_races_the_first_and_the_first_to_meet_the_target_wins(monkeypatch, processes):
    """The motion start runs beside the first attempt from its start (both its starts miss);
    the widened influence distance begins at RACE_AFTER and meets the target after 20 more: it
    wins, and the first attempt (3 RACE_AFTER long, a miss) stops past that point; the second
    round (the zero start, more substeps) is not run. One process (one attempt after another)
    and 2 or 4 (raced) give the same answer."""
    result = _raced(monkeypatch, processes)
    attempts = result.race.attempts
    assert [a.start for a in attempts] == STARTS
    assert [a.won for a in attempts] == [False, False, True, False, False]
    assert result.settings["influence_distance"] == pytest.approx(2 * attempts[0].influence_distance)
    motion, widened = attempts[1], attempts[2]
    assert motion.effort == MOTION_MISS and motion.begun_at_effort == 0
    assert motion.clearance_target_met is False
    assert widened.effort == RACE_AFTER // 2 and widened.begun_at_effort == WIDENED_AT
    assert attempts[3].status == attempts[4].status == "not run"
    first = attempts[0]
    if processes == 1:  # the first attempt ran to its end before the others began
        assert first.effort == 3 * RACE_AFTER and first.clearance_target_met is False
    else:  # raced: stopped past the point where the widened one met the target, or (if that ended late) at its end
        assert RACE_AFTER < first.effort <= 3 * RACE_AFTER
        assert first.status == "stopped" or first.clearance_target_met is False
    assert result.totals.rollouts == first.effort + MOTION_MISS + RACE_AFTER // 2


@pytest.mark.parametrize("processes", [1, 2, 4])
def test_where_the_first_round_misses_the_second_races_and_the_first_to_meet_wins(monkeypatch, processes):
    """The motion start and the widened one miss too: the zero start and more substeps race,
    both begun where the first round ended; both meet the target, the zero start with less
    effort wins; more substeps (each rollout counts 4) is stopped past that effort, or ends
    with more. The same answer on 1, 2 or 4 processes."""
    result = _raced(monkeypatch, processes, {(True, False, 1, None): (RACE_AFTER // 2, False)})
    attempts = result.race.attempts
    assert [a.won for a in attempts] == [False, False, False, True, False]
    assert result.race.attempt_won.startswith("zero") and result.settings["substeps"] == 1
    assert [a.clearance_target_met for a in attempts[:4]] == [False, False, False, True]
    assert attempts[3].begun_at_effort == attempts[4].begun_at_effort == 3 * RACE_AFTER  # the first's end
    winner, substeps = attempts[3].effort, attempts[4]
    assert winner == RACE_AFTER // 4
    if processes == 1:
        assert substeps.status == "stopped" and substeps.effort == 4 * (winner // 4 + 1)
    assert winner < substeps.effort <= 4 * 2 * RACE_AFTER
    assert substeps.status == "stopped" or substeps.effort == 4 * 2 * RACE_AFTER


@pytest.mark.parametrize("processes", [1, 2, 4])
def test_the_motion_start_beside_the_first_attempt_wins_where_it_meets_the_target_first(monkeypatch, processes):
    """The start fitted to a local scheme's motion meets the target before the first attempt
    reaches RACE_AFTER: it wins, its effort counts its motion and fit, the first attempt stops
    past that point or ran to its end (on one process, or where the stand-in's empty rollouts
    outran the motion start's process), and the widened start is not run (or stopped at once)."""
    result = _raced(monkeypatch, processes, {(False, False, 1, "maciejewski-klein"): (RACE_AFTER // 4, True)})
    attempts = result.race.attempts
    assert [a.won for a in attempts] == [False, True, False, False, False]
    assert result.race.attempt_won.startswith(MOTION_START) and attempts[1].fit == "maciejewski-klein"
    assert attempts[1].effort == FIT + RACE_AFTER // 4
    widened, first = attempts[2], attempts[0]
    assert widened.status == "not run" or (widened.status == "stopped" and widened.effort <= 1)
    if processes == 1:
        assert widened.status == "not run" and first.effort == 3 * RACE_AFTER
    assert first.status == "stopped" or first.effort == 3 * RACE_AFTER


@pytest.mark.parametrize("processes", [1, 2])
@pytest.mark.parametrize(
    "meets, effort",
    [("descended", FIT + RACE_AFTER // 4 + DESCENT + RACE_AFTER // 4), ("gradient-projection", MOTION_MISS)],
)
def test_after_a_motion_start_that_misses_the_descended_start_then_the_next_motion_s_follow(
    monkeypatch, processes, meets, effort
):
    """The shooting from the start fitted to Maciejewski-Klein's motion misses; the one from the
    start after the descent from that motion, then the one fitted to gradient projection's, are
    tried in turn: the first that meets the target is the attempt's answer, its record led by
    the starts before it, its effort counting them all."""
    result = _raced(monkeypatch, processes, {(False, False, 1, meets): (RACE_AFTER // 4, True)})
    attempts = result.race.attempts
    assert [a.won for a in attempts] == [False, True, False, False, False]
    assert attempts[1].effort == effort
    kinds = ["maciejewski-klein", "descended", "gradient-projection"]
    kinds = kinds[: kinds.index(meets) + 1]
    assert [entry.kind for entry in result.continuation] == kinds
    assert attempts[1].fit == {"descended": "maciejewski-klein, descended"}.get(meets, meets)


@pytest.mark.parametrize("processes", [1, 2])
def test_a_start_past_its_budget_gives_way_to_the_next_and_the_attempt_stops_past_its_own(monkeypatch, processes):
    """A first shooting that would meet the target only after more than MOTION_BUDGET stops
    there, and the descended start and the next motion's follow (here quick misses); where each
    would need more than its budget, the attempt stops at its whole budget. The widened start
    wins both."""
    result = _raced(monkeypatch, processes, {(False, False, 1, "maciejewski-klein"): (2 * MOTION_BUDGET, True)})
    attempts = result.race.attempts
    assert [a.won for a in attempts] == [False, False, True, False, False]
    motion, widened = attempts[1], attempts[2]
    missed = FIT + MOTION_BUDGET + 1 + DESCENT + RACE_AFTER // 4 + FIT + RACE_AFTER // 4
    if processes == 1 or motion.status != "stopped":  # ran to its end
        assert motion.clearance_target_met is False and motion.effort == missed
    else:  # raced: stopped past the point where the widened one met the target (if that ended first)
        assert motion.status == "stopped" and "another start met the target" in motion.why
        assert widened.begun_at_effort + widened.effort < motion.effort <= missed
    result = _raced(
        monkeypatch,
        processes,
        {
            (False, False, 1, "maciejewski-klein"): (2 * MOTION_BUDGET, True),
            (False, False, 1, "descended"): (4 * DESCENT_BUDGET, True),
            (False, False, 1, "gradient-projection"): (2 * MOTION_BUDGET, True),
        },
    )
    attempts = result.race.attempts
    assert [a.won for a in attempts] == [False, False, True, False, False]
    assert attempts[1].status == "stopped" and "budget" in attempts[1].why and attempts[1].effort == ATTEMPT_BUDGET + 1


@pytest.mark.parametrize("processes", [1, 2])
def test_no_attempt_begins_past_the_solve_s_effort_budget(monkeypatch, processes):
    """With an effort budget below the point where the widened start would begin (WIDENED_AT),
    it and the second round are not run (the budget is why): the answer is the best of the
    first attempt and the motion start, both begun at 0, and it says the effort it spent."""
    problem = _problem(processes)
    budget = RACE_AFTER - 10
    problem = dataclasses.replace(problem, settings=dataclasses.replace(problem.settings, effort_budget=budget))
    _stand_ins(monkeypatch, problem)
    result = redundancy.solve(problem)
    attempts = result.race.attempts
    assert [a.start for a in attempts] == STARTS and not any(a.won for a in attempts)
    assert all(f"the effort budget ({budget:g}) was spent" in a.why and a.status == "not run" for a in attempts[2:])
    assert attempts[1].effort == MOTION_MISS and attempts[0].effort == 3 * RACE_AFTER
    assert result.race.effort == 3 * RACE_AFTER and result.race.effort_budget == budget
    unlimited = _raced(monkeypatch, processes)  # the chosen budget is far above this race: the widened one wins
    assert unlimited.race.attempts[2].won and unlimited.race.effort_budget == defaults.EFFORT_BUDGET


def test_a_first_attempt_that_meets_the_target_early_has_only_the_motion_start_beside_it(monkeypatch):
    """Within RACE_AFTER the first attempt that meets the target is the answer where the motion
    start (beside it from its start) misses; no other start begins."""
    result = _raced(monkeypatch, 2, {(False, False, 1, None): (RACE_AFTER, True)})
    attempts = result.race.attempts
    assert [a.won for a in attempts] == [True, False, False, False, False]
    assert attempts[1].effort == MOTION_MISS and all(a.status == "not run" for a in attempts[2:])


@pytest.mark.slow
@pytest.mark.parametrize("processes", [1, 2])
def test_the_dp_phase_leads_the_first_attempt_and_the_race_begins_where_it_ends(monkeypatch, processes):
    """On the planar arm the first attempt begins with the shooting from dp's motion (the real dp
    and fit; its shooting a stand-in): where it meets the target it is the answer, and no other
    attempt began; where it misses, it leads ``attempts`` and the first attempt's record, and
    the motion start begins at its effort (dp's charge and its shooting's, also where that is more
    than RACE_AFTER, or stops past ORACLE_BUDGET), the widened one RACE_AFTER later; the widened one
    wins as without the phase."""
    import math

    from redundancy.schemes import make_scheme
    from redundancy.schemes.costate.starts import INFLUENCE_PER_CLEARANCE, ORACLE_BUDGET, ORACLE_START

    result = _raced(monkeypatch, processes, {"dp fit": (RACE_AFTER // 4, True)}, oracle=True)
    assert [a.start for a in result.race.attempts] == [ORACLE_START]
    assert result.race.attempt_won.startswith(ORACLE_START) and result.fit == ORACLE_START
    assert result.continuation[0].kind == "dp fit"
    phase = result.race.attempts[0].effort
    charge = result.continuation[0].effort  # dp's, by its nodes
    assert phase == pytest.approx(charge + RACE_AFTER // 4) and charge > 0
    # the influence distance: INFLUENCE_PER_CLEARANCE x dp's minimum clearance, or the chosen one if larger
    dp_clearance = result.continuation[0].min_clearance
    assert result.settings["influence_distance"] == pytest.approx(
        max(INFLUENCE_PER_CLEARANCE * dp_clearance, make_scheme(_problem(1)).settings.influence_distance)
    )

    for rollouts, met in ((RACE_AFTER + RACE_AFTER // 2, False), (3 * RACE_AFTER, True)):  # longer than RACE_AFTER
        result = _raced(monkeypatch, processes, {"dp fit": (rollouts, met)}, oracle=True)
        attempts = result.race.attempts
        assert [a.start for a in attempts] == [ORACLE_START] + STARTS
        assert [a.won for a in attempts] == [False, False, False, True, False, False]
        dp, first, motion, widened = attempts[:4]
        # dp's charge and the rollouts, up to the first past ORACLE_BUDGET (it stops there)
        phase = charge + min(rollouts, math.floor(ORACLE_BUDGET - charge) + 1)
        assert dp.effort == pytest.approx(phase)
        assert dp.clearance_target_met is False if not met else dp.status == "stopped" and "budget" in dp.why
        assert motion.begun_at_effort == pytest.approx(phase) and motion.effort == MOTION_MISS
        assert widened.begun_at_effort == pytest.approx(phase + WIDENED_AT - 1, abs=1)
        assert first.status == "stopped" or first.effort == pytest.approx(phase + 3 * RACE_AFTER)


@pytest.mark.slow
def test_a_real_race_on_a_shipped_pose_problem_gives_the_winning_start_s_own_answer():
    """Shipped pose 003 (a 7-DOF pose task; its first attempt ends at a fold after about a
    minute): raced over 2 processes, the start fitted to Maciejewski-Klein's motion, beside the
    first attempt from its start, meets the target first, and the answer is that attempt's own:
    the same motion and weight scale as the attempt run alone, in this process."""

    from redundancy.schemes import make_scheme
    from redundancy.schemes.costate.starts import motion_attempt

    config = SETS / "panda_pose" / "panda_pose_003.yaml"
    problem = redundancy.load(config)
    raced = redundancy.solve(
        dataclasses.replace(problem, settings=dataclasses.replace(problem.settings, start_processes=2))
    )
    assert raced.status().ok, raced.status().message
    assert raced.min_clearance >= problem.settings.clearance_target
    won = [a for a in raced.race.attempts if a.won]
    assert len(won) == 1 and won[0].start == MOTION_START and raced.race.attempt_won.startswith(MOTION_START)
    alone = motion_attempt(make_scheme(problem), problem)
    assert alone.target.met and alone.fit == won[0].fit
    assert abs(raced.q - alone.q).max() < 1e-12 and raced.target.weight_scale == alone.target.weight_scale


@pytest.mark.parametrize("budgets, running", [({MOTION_START: MOTION_BUDGET}, 2), ({}, 1)])
def test_an_attempt_with_a_budget_takes_no_core_of_its_own(budgets, running):
    """On 2 cores, beside the first attempt, one core is free: the motion start (budgeted) and
    the widened one both start at once; without the budget, only the first of them does."""
    import threading

    from redundancy.schemes.costate.continuation import FirstSolutions
    from redundancy.schemes.costate.race import Race

    settings = _problem(2).settings
    release = threading.Event()  # never set: the children wait until stopped
    race = Race(
        lambda *args: release.wait(60),
        [(settings, MOTION_START), (settings, "first order")],
        FirstSolutions(),
        cores=2,
        first_round=2,
        budgets=budgets,
    )
    try:
        assert race.parallel
        race.begin()  # the budgeted one at once, beside the first attempt
        race.start()
        assert len(race.running) == running and len(race.queue) == 2 - running
    finally:
        race.stop()


@pytest.mark.slow
def test_past_the_effort_budget_the_continuation_takes_no_further_step():
    """A real continuation (shipped planar 006, a target out of reach) with its Effort's budget
    spent after the first shooting: no tangent or further step, only the answer's polish to the
    tolerance and the check over every pair; with no budget it steps on. Both answers are whole
    (converged, on the path), the budgeted one after far less effort."""
    from redundancy.schemes import make_scheme
    from redundancy.schemes.costate.effort import Effort, _Unshared

    problem = redundancy.load(SETS / "planar_position" / "planar_position_006.yaml")
    problem = dataclasses.replace(
        problem, settings=dataclasses.replace(problem.settings, clearance_target=3.0, max_weight_scale=30.0)
    )
    base = make_scheme(problem)
    kinds, efforts = {}, {}
    for deadline in (1.0, float("inf")):
        scheme = GlobalCostate(
            base.settings, limits=base.limits, chosen=base.chosen, effort=Effort(_Unshared(), deadline=deadline)
        )
        result = scheme.continuation(problem, None)
        assert result.converged and not result.off_path_points() and result.target.met is False
        kinds[deadline] = [entry.kind for entry in result.continuation]
        efforts[deadline] = scheme.effort.value
    assert kinds[1.0] == ["first order", "step", "polish", "every pair"]
    assert kinds[float("inf")].count("step") > 1 and efforts[1.0] < efforts[float("inf")] / 2
