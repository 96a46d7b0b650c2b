"""``scheme: {name: global-costate, clearance_target: d}`` is a whole config: the weights, cost and
influence distance are chosen from the problem's scales (redundancy.schemes.defaults)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import redundancy
from redundancy.schemes import defaults, make_scheme
from redundancy.solver.checks import Verdict
from redundancy.solver.sections import ClearanceTargetRecord, RolloutTotals

from helpers import SETS

SHIPPED = SETS  # frozen before the limits: the minimal config's mechanisms on known instances


@pytest.mark.slow
def test_the_rules_scale_with_reach_and_duration():
    """Q = 100 / (L^2 T^2), d_i = max(3 target, 0.08 L), target 1 % of L: halving the path's
    duration quadruples Q; the thesis arm (L = 18) and the Panda get their own scales."""
    planar = redundancy.load("thesis_horizontal")
    bare = dataclasses.replace(planar.settings, Q=None, cost=None, clearance_target=None, influence_distance=None)
    settings, chosen = defaults.complete(bare, planar)
    L, T = planar.reach, planar.path.duration
    assert L == pytest.approx(18.0)
    assert chosen == ["Q", "clearance_target", "cost", "effort_budget", "influence_distance"]
    assert settings.effort_budget == defaults.EFFORT_BUDGET
    assert settings.Q == pytest.approx((100 / (L**2 * T**2),) * 2)
    assert settings.clearance_target == pytest.approx(0.18) and settings.influence_distance == pytest.approx(1.44)
    faster = dataclasses.replace(planar, path=dataclasses.replace(planar.path, dt=planar.path.dt / 2))
    assert defaults.complete(bare, faster)[0].Q[0] == pytest.approx(4 * settings.Q[0])
    given = dataclasses.replace(bare, clearance_target=1.0, cost="quadratic")
    kept, chosen = defaults.complete(given, planar)
    assert kept.clearance_target == 1.0 and kept.cost == "quadratic" and chosen == ["Q", "effort_budget"]
    # a config that gives Q is taken as written (the thesis' scenes): only the cost is filled, no budget
    assert make_scheme(planar).settings.Q == (650.0, 650.0) and make_scheme(planar).settings.cost == "quadratic"
    assert make_scheme(planar).settings.effort_budget is None


@pytest.mark.slow
@pytest.mark.parametrize("name", ["panda_position/panda_position_003", "panda_position/panda_position_005"])
def test_the_minimal_config_meets_its_target_on_shipped_problems(name):
    problem = redundancy.load(SHIPPED / f"{name}.yaml")
    target = problem.settings.clearance_target
    result = redundancy.solve(problem)
    assert result.status().ok, result.status().message
    assert result.min_clearance >= target and result.max_tracking_error < 1e-9
    assert result.settings["cost"] == "bounded" and "Q" in result.settings["chosen"]
    least_norm = redundancy.solve(problem, scheme="least-norm")
    assert least_norm.min_clearance < 0  # the problem needed avoiding
    print(
        f"{name}: min clearance {result.min_clearance:.4f} m (least norm {least_norm.min_clearance:.4f}), "
        f"weight scale {result.target.weight_scale:.3g}, {result.wall_time_s:.1f} s"
    )


@pytest.mark.slow
def test_a_missed_target_is_tried_with_a_wider_influence_distance_and_from_zero(monkeypatch):
    """On the planar arm the first attempt begins with the start fitted to dp's motion (at its own
    influence distance: redundancy.schemes.costate.starts). When it and the continuation miss the
    target, the scheme tries from the start fitted to Maciejewski-Klein's motion (the descended
    start after it, then gradient projection's), then, where the influence distance was chosen,
    with it doubled, then from lambda0 = 0 (not least norm's first-order costate), and keeps the
    attempt that meets the target; with an influence distance given, it is not widened and there
    is no dp start (every explicit key overrides). One process here (start_processes 1): the
    stand-in records the attempts in this process; tests/test_race.py races them."""
    from redundancy.schemes.costate.scheme import INFLUENCE_WIDENING, GlobalCostate
    from redundancy.schemes.costate.starts import MOTION_START, ORACLE_START

    problem = redundancy.load("thesis_vertical")
    bare = dataclasses.replace(
        problem.settings, Q=None, cost=None, influence_distance=None, clearance_target=0.5, start_processes=1
    )
    problem = dataclasses.replace(problem, settings=bare)
    seen = []
    real = GlobalCostate.continuation

    def continuation(self, problem, progress, warm=None, **options):
        result = real(self, problem, progress, warm, **options)
        if options.get("every_pair"):  # the active set's own rounds (redundancy.schemes.costate.active_set)
            return result
        seen.append(
            (self.settings.influence_distance, self.settings.shooting.lambda0 is None, options.get("first") is not None)
        )
        met = self.settings.shooting.lambda0 is not None  # the zero start meets the target, by every check
        result.target = dataclasses.replace(result.target, met=met)
        if met:
            result.__dict__["_verdict"] = Verdict(())  # no check fails
        return result

    monkeypatch.setattr(GlobalCostate, "continuation", continuation)
    result = redundancy.solve(problem)
    dp, d = seen[0][0], seen[1][0]
    # dp's start, the first, then (d, True, True) three times: the local motions' three
    assert seen == [
        (dp, True, True),
        (d, True, False),
        (d, True, True),
        (d, True, True),
        (d, True, True),
        (pytest.approx(INFLUENCE_WIDENING * d), True, False),
        (d, False, False),
    ]
    attempts = result.race.attempts
    assert [a.start for a in attempts] == [ORACLE_START, "first order", MOTION_START, "first order", "zero"]
    assert [a.clearance_target_met for a in attempts] == [False, False, False, False, True]
    assert [a.won for a in attempts] == [False, False, False, False, True]
    assert result.race.attempt_won.startswith("zero")
    assert result.settings["influence_distance"] == pytest.approx(d) and result.shooting.lambda0 is not None
    seen.clear()
    given = dataclasses.replace(problem, settings=dataclasses.replace(bare, influence_distance=2.0))
    assert len(redundancy.solve(given).race.attempts) == 3 and [i for i, *_ in seen] == [2.0] * 5


def test_the_chosen_substeps_give_100_rollout_steps():
    """1 substep on the generated 100-segment Panda paths, 4 on the planar sets' 18 segments;
    none chosen with the one-step integrator or substeps given."""
    from redundancy.settings import DEFAULT_SUBSTEPS

    panda = redundancy.load(SHIPPED / "panda_position" / "panda_position_003.yaml")
    planar = redundancy.load(SHIPPED / "planar_position" / "planar_position_000.yaml")
    assert (panda.path.segments, planar.path.segments) == (100, 18)
    for problem, substeps in ((panda, 1), (planar, DEFAULT_SUBSTEPS)):
        scheme = make_scheme(problem, "global-costate")
        assert "substeps" in scheme.chosen and scheme.settings.steps_per_segment == substeps
    given = dataclasses.replace(panda, settings=dataclasses.replace(panda.settings, substeps=3))
    scheme = make_scheme(given, "global-costate")
    assert "substeps" not in scheme.chosen and scheme.settings.steps_per_segment == 3


@pytest.mark.slow
def test_a_missed_target_is_tried_at_the_default_substeps_where_fewer_were_chosen(monkeypatch):
    """Where the chosen substeps (1, on a 100-segment path), dp's start, the motion start, the
    widened influence distance and the zero start all miss, a fifth attempt runs at DEFAULT_SUBSTEPS
    with the chosen influence distance (the attempts stand in by a least-norm motion: their
    order and the pick are checked here; the continuation itself is tested on shipped problems
    above)."""
    import numpy as np

    from redundancy.schemes.costate.scheme import INFLUENCE_WIDENING, GlobalCostate
    from redundancy.settings import DEFAULT_SUBSTEPS

    problem = redundancy.load("thesis_vertical")
    path = problem.path
    fine = dataclasses.replace(
        path, targets=np.linspace(path.targets[0], path.targets[-1], 101), dt=path.duration / 100
    )
    bare = dataclasses.replace(
        problem.settings,
        Q=None,
        cost=None,
        influence_distance=None,
        clearance_target=0.5,
        integrator="exact",
        start_processes=1,
    )
    problem = dataclasses.replace(problem, path=fine, settings=bare)
    seen = []
    motion = redundancy.solve(problem, scheme="least-norm")  # what each stand-in attempt returns

    def continuation(self, problem, progress, warm=None, **options):  # a stand-in: the attempts' order is the point
        seen.append((self.settings.influence_distance, self.settings.steps_per_segment))
        met = self.settings.steps_per_segment == DEFAULT_SUBSTEPS
        result = dataclasses.replace(
            motion,
            settings=self.record(),
            continuation=[],
            totals=RolloutTotals(1, 0),
            target=ClearanceTargetRecord(problem.settings.clearance_target, met),
        )
        if met:
            result.__dict__["_verdict"] = Verdict(())  # the one that meets passes every check
        return result

    monkeypatch.setattr(GlobalCostate, "continuation", continuation)
    result = redundancy.solve(problem)
    dp, d = seen[0][0], seen[1][0]
    assert seen == [
        (dp, 1),
        (d, 1),
        (d, 1),
        (d, 1),
        (d, 1),  # dp's start, the first, the local motions' three
        (pytest.approx(INFLUENCE_WIDENING * d), 1),
        (d, 1),
        (d, DEFAULT_SUBSTEPS),
    ]
    assert [(a.substeps, a.clearance_target_met) for a in result.race.attempts] == [
        (1, False),
        (1, False),
        (1, False),
        (1, False),
        (1, False),
        (DEFAULT_SUBSTEPS, True),
    ]
    assert result.settings["substeps"] == DEFAULT_SUBSTEPS


def test_the_first_order_costate_is_the_slope_of_lambda0_at_zero_weights():
    """The continuation's start, ``-r(0; s) / s`` at s = 1e-6: lambda(t0) solved by the shooting
    at small weight scales s (independently, from zero, to the scheme's tol) is s times it, to
    first order: the relative gap shrinks in proportion to s."""
    from redundancy.schemes.costate.starts import FIRST_ORDER_SCALE, first_order_costate

    problem = redundancy.load(SHIPPED / "panda_position" / "panda_position_003.yaml")
    scheme = make_scheme(problem)
    size = scheme.costate_size(problem)
    start = first_order_costate(scheme.residual_map(problem, scale=FIRST_ORDER_SCALE), FIRST_ORDER_SCALE, size)
    guess, entry = start.lambda0, start.record
    assert entry.kind == "first order" and entry.rollouts == 1 and np.linalg.norm(guess) > 0
    from redundancy.schemes import LeastNorm  # at the same rollout steps

    least_norm = LeastNorm(
        dataclasses.replace(problem.settings, name="least-norm", substeps=scheme.settings.steps_per_segment)
    ).solve(problem)
    assert entry.min_clearance == pytest.approx(least_norm.min_clearance, abs=1e-6)  # least norm's motion
    gaps = []
    for s in (1e-2, 1e-3):
        solved = scheme.shoot(problem, s, np.zeros(size), None)
        assert solved.converged
        gaps.append(np.linalg.norm(solved.lambda0 / s - guess) / np.linalg.norm(guess))
    assert gaps[1] < 0.2 * gaps[0] and gaps[1] < 1e-2, gaps
    print(
        f"relative gap of lambda0(s) / s to the first-order costate: {gaps[0]:.2e} at s = 1e-2, {gaps[1]:.2e} at 1e-3"
    )


@pytest.mark.slow
def test_the_answer_is_polished_to_the_shooting_tolerance():
    """The first shooting and the tangent steps stop at 1e-6 |lambda0| (INTERMEDIATE_TOL); the
    one that meets the target is then shot on to ``shooting.tol``: the result's residual is
    within it, and ``continuation`` says so (a ``polish`` entry, the first one ``first order``;
    after it the check over every pair, redundancy.schemes.costate.active_set)."""
    problem = redundancy.load(SHIPPED / "panda_position" / "panda_position_003.yaml")
    result = redundancy.solve(problem)
    history = result.continuation
    assert result.status().ok and history[0].kind == "first order"
    assert history[-1].kind == "every pair" and history[-2].converged
    # a polish follows a loose intermediate answer (one that stopped within the tol needs none)
    assert history[-2].kind in ("polish", "step")
    assert result.shooting.residual_norm <= problem.settings.shooting.tol
    # and from its own lambda(t0), a fresh rollout gives the same residual, within the tol
    again = make_scheme(problem).residual_map(problem, scale=result.target.weight_scale)(result.lambda0, False)
    assert np.linalg.norm(again.residual) <= problem.settings.shooting.tol
