"""``direct``: the global costate's cost minimised over the null-space motion (redundancy.schemes.direct),
its adjoint gradient (redundancy.solver.adjoint) and the one cost function both schemes report."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import yaml

import redundancy
from redundancy.errors import ConfigError, ExitCode
from redundancy.schemes import make_scheme
from redundancy.solver.adjoint import evaluate_cost, step_count
from redundancy.solver.costs import make_cost
from redundancy.solver.limits import JointLimitGuard

from helpers import planar_problem


@pytest.mark.parametrize(
    "integrator, cost, limited",
    [
        ("exact", "quadratic", False),
        ("one-step", "quadratic", False),
        ("exact", "bounded", False),
        ("exact", "quadratic", True),
    ],
)
def test_the_adjoint_gradient_equals_finite_differences(integrator, cost, limited):
    """dJ/dalpha by the backward sweep against central differences of whole rollouts, with a
    terminal weight, unequal R, the exact integrator's projection in the chain and (limited)
    the joint-limit correction holding joint 1 at 33 deg (it would reach 31.8)."""
    problem = planar_problem(segments=6)
    n = step_count(problem, integrator=integrator, substeps=4)
    alphas = np.random.default_rng(3).normal(size=(n, 3)) * 50.0
    limits = JointLimitGuard(np.radians([33.0, 300.0, 0.0]), np.radians([90.0, 360.0, 180.0]), 0.0) if limited else None
    options = dict(
        Q=np.array([650.0, 650.0]) if cost == "quadratic" else np.array([5e4, 5e4]),
        R=np.array([1.0, 2.0, 3.0]),
        cost=make_cost(cost, influence_distance=2.0),
        integrator=integrator,
        substeps=4,
        terminal_weight=0.002,
        limits=limits,
    )
    exact = evaluate_cost(problem, alphas, gradient=True, **options)
    assert exact.running != 0.0 and exact.terminal != 0.0  # every term is in the check
    if limited:
        assert 33.0 - 1e-9 < np.degrees(exact.trajectory.q[:, 0].min()) < 33.1  # held at the bound
    step = 1e-4
    for i, j in [(0, 0), (3, 1), (n // 2, 0), (n - 1, 2)]:
        up, down = alphas.copy(), alphas.copy()
        up[i, j] += step
        down[i, j] -= step
        fd = (evaluate_cost(problem, up, **options).cost - evaluate_cost(problem, down, **options).cost) / (2 * step)
        assert exact.gradient[i, j] == pytest.approx(fd, rel=1e-6, abs=1e-9), (i, j)


def test_the_costate_motion_is_a_point_of_the_direct_problem():
    """global-costate's alphas (eq. 31, made the cheapest with the same N alpha) replayed by the
    direct scheme's rollout give its trajectory, and its reported cost is theirs; eq. (31)'s own
    alphas move the arm the same and cost more."""
    problem = planar_problem(segments=8)
    scheme = make_scheme(problem)
    result = scheme.solve(problem)
    cheapest = scheme.controls(problem, result.shooting.lambda0)
    literal = scheme.controls(problem, result.shooting.lambda0, cheapest=False)
    replay, replay_literal = scheme.cost(problem, cheapest), scheme.cost(problem, literal)
    assert np.abs(replay.trajectory.q - result.trajectory.q).max() < 1e-12
    assert np.abs(replay_literal.trajectory.q - result.trajectory.q).max() < 1e-12
    assert result.cost.cost == replay.cost
    assert result.cost.eq31 == pytest.approx(replay_literal.cost, rel=1e-12)  # its terms summed apart
    assert replay_literal.cost > replay.cost and replay_literal.running == pytest.approx(replay.running, rel=1e-12)


def _direct(problem, **direct):
    settings = dataclasses.replace(
        problem.settings, name="direct", direct=dataclasses.replace(problem.settings.direct, **direct)
    )
    problem = dataclasses.replace(problem, settings=settings)
    return make_scheme(problem).solve(problem)


@pytest.mark.slow
@pytest.mark.parametrize("integrator", ["one-step", "exact"])
def test_direct_costs_no_more_than_global_costate_on_the_thesis_path(integrator):
    """thesis_horizontal (the planar 3R arm, the thesis' quadratic cost, Q = 650): from alpha = 0
    the optimiser reaches a cost <= the costate extremal's on the same discretisation (both by
    redundancy.solver.adjoint.evaluate_cost); from the extremal (one-step) it does not increase it
    and ends at the same optimum. With the exact integrator the tip is on the path at every point."""
    problem = redundancy.load("thesis_horizontal")
    settings = problem.settings
    if integrator == "exact":  # the same extremal (lambda(t1) = 0), found in fewer rollouts
        settings = dataclasses.replace(
            settings, integrator=integrator, shooting=dataclasses.replace(settings.shooting, method="newton")
        )
    problem = dataclasses.replace(problem, settings=settings)
    costate = make_scheme(problem).solve(problem)
    assert costate.converged
    direct = _direct(problem)
    assert direct.converged, direct.status().message
    # the thesis' cost rewards distance only on average: its cheaper optimum enters the ball at the
    # path's end, which the verdict reports (a collision, exit 7), as it does for the extremal's
    assert direct.status().code in (ExitCode.OK, ExitCode.COLLISION)
    gap = costate.cost.cost - direct.cost.cost
    print(
        f"{integrator}: J(global-costate) {costate.cost.cost:.6g}, J(direct) {direct.cost.cost:.6g}, "
        f"gap {gap:.4g} ({gap / abs(costate.cost.cost):.2%}), {direct.descent.iterations} iterations"
    )
    assert direct.cost.cost <= costate.cost.cost + 1e-9 * abs(costate.cost.cost)
    assert direct.cost.cost < direct.cost.initial
    if integrator == "exact":
        assert not direct.off_path_points() and direct.max_tracking_error <= 1e-9 * problem.reach
    else:  # the one-step closed loop lags as the costate scheme's does (< 0.11, the thesis' lag)
        assert direct.max_tracking_error < 0.11
    if integrator == "exact":
        return  # the start from the extremal once, on the thesis' own integrator
    warm = _direct(problem, init="global-costate")
    assert warm.cost.initial == pytest.approx(costate.cost.cost, rel=1e-12)  # its start is the extremal
    assert warm.cost.cost <= warm.cost.initial
    assert warm.reference.gap == pytest.approx(costate.cost.cost - warm.cost.cost, rel=1e-12)
    assert warm.cost.cost == pytest.approx(direct.cost.cost, rel=1e-6)  # the same optimum


def test_a_stopped_optimisation_says_so():
    problem = planar_problem(segments=6)
    result = _direct(problem, max_iterations=1)
    status = result.status()
    assert not result.converged and status.code == ExitCode.NOT_CONVERGED
    assert "L-BFGS-B" in status.message and result.descent.iterations == 1


def test_the_yaml_mirror_and_its_errors(tmp_path):
    from helpers import planar_config

    data = planar_config(
        scheme={"name": "direct", "direct": {"init": "global-costate", "max_iterations": 40, "tol": 1e-9, "memory": 5}}
    )
    path = tmp_path / "scene.yaml"
    path.write_text(yaml.safe_dump(data))
    settings = redundancy.load(path).settings
    assert settings.name == "direct" and settings.direct.init == "global-costate"
    assert (settings.direct.max_iterations, settings.direct.tol, settings.direct.memory) == (40, 1e-9, 5)
    data["scheme"]["direct"] = {"init": "random"}
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError) as info:
        redundancy.load(path)
    assert "scheme.direct.init" in str(info.value)
    data["scheme"] = {"name": "direct", "Q": [1.0, 2.0], "cost": "bounded", "influence_distance": 1.0}
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError) as info:
        make_scheme(redundancy.load(path))
    assert "scheme.Q" in str(info.value)


def test_a_config_with_only_a_clearance_target_gives_direct_the_costate_weights():
    """``scheme: {name: direct, clearance_target: d}``: the same chosen Q, cost and influence
    distance as global-costate, at the weight scale its continuation ends at."""
    problem = planar_problem(segments=8)
    bare = dataclasses.replace(problem.settings, Q=None, cost=None, clearance_target=0.3)
    problem = dataclasses.replace(problem, settings=bare)
    costate = make_scheme(problem, "global-costate")
    direct = make_scheme(problem, "direct")
    assert (direct.settings.Q, direct.settings.cost, direct.settings.influence_distance) == (
        costate.settings.Q,
        costate.settings.cost,
        costate.settings.influence_distance,
    )
    result = direct.solve(problem)
    reference = costate.solve(problem)
    assert result.reference.weight_scale == reference.target.weight_scale
    assert result.reference.cost == pytest.approx(reference.cost.cost, rel=1e-12)
    assert result.cost.cost <= reference.cost.cost + 1e-9 * abs(reference.cost.cost)
    assert result.target is not None
