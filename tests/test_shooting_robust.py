"""Issue 9, point 2: Newton's globalisation. A monotone backtracking line search stalls in valleys
of |residual| (non-zero local minima, J near singular) where undamped Newton converges; the
watchdog of redundancy.solver.shooting keeps full steps there and goes back when they do not pay
off."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import redundancy
import redundancy.solver.shooting as shooting
from redundancy.io.build import build_problem
from redundancy.io.schema import SceneConfig
from redundancy.schemes import GlobalCostate, make_scheme
from redundancy.solver.shooting import RolloutOutcome, shoot

from helpers import ROOT, SETS, costate_scheme, read_config


@pytest.fixture
def backtracking(monkeypatch):
    """``method: newton`` as before the watchdog: monotone backtracking only."""
    monkeypatch.setitem(shooting.RELAX_BELOW, "newton", 0.0)


def scalar(f, df, limit=np.inf):
    """A one-dimensional rollout r = f(x); non-finite beyond |x| > limit."""

    def run(x, jacobian=False):
        r = f(x[0]) if abs(x[0]) <= limit else np.inf
        return RolloutOutcome(np.array([r]), residual_jacobian=np.array([[df(x[0])]]) if jacobian else None)

    return run


# r = x^3 - 2x + 2: one root, x* = -1.7693; |r| has a local minimum 0.911 at x = sqrt(2/3), r' = 0
cubic = scalar(lambda x: x**3 - 2 * x + 2, lambda x: 3 * x**2 - 2)
ROOT_CUBIC = -1.7692923542386314


def test_backtracking_stalls_in_a_local_minimum_of_the_residual_where_the_watchdog_converges(backtracking):
    plain = shoot(cubic, np.array([2.0]), line_search=False)
    stalled = shoot(cubic, np.array([2.0]), max_iterations=50)
    assert plain.converged and plain.iterations == 8
    assert not stalled.converged and stalled.lambda0 == pytest.approx([np.sqrt(2 / 3)], abs=1e-2)
    assert stalled.residual_norm == pytest.approx(0.911, abs=1e-3)  # the local minimum of |r|
    shooting.RELAX_BELOW["newton"] = 1.0 / 8  # the default again (monkeypatch restores it anyway)
    for method in ("newton", "newton-watchdog"):
        report = shoot(cubic, np.array([2.0]), method=method)
        assert report.converged and report.lambda0 == pytest.approx([ROOT_CUBIC], abs=1e-10)
        assert report.iterations == plain.iterations  # the full steps of undamped Newton
        assert report.steps == ["full", "full", "relaxed", "relaxed", "relaxed", "full", "full", "full"]
    print(
        f"cubic from 2: undamped {plain.iterations}, backtracking stalls at |r| = "
        f"{stalled.residual_norm:.3f}, watchdog {report.iterations} iterations ({report.rollouts} rollouts)"
    )


@pytest.mark.parametrize("x0", [3.0, 10.0])
def test_arctan_undamped_newton_diverges_the_watchdog_goes_back_and_converges(x0, backtracking):
    """Newton on arctan diverges from |x0| > 1.39: the full steps are refused (newton: the line
    search accepts a >= 1/8 here, the steps of plain backtracking) or watched and undone
    (newton-watchdog: back to the checkpoint after WATCHDOG_STEPS, then its line search)."""
    run = scalar(np.arctan, lambda x: 1.0 / (1.0 + x * x))
    with np.errstate(over="ignore"):
        plain = shoot(run, np.array([x0]), line_search=False, max_iterations=20)
    searched = shoot(run, np.array([x0]))
    assert not plain.converged
    shooting.RELAX_BELOW["newton"] = 1.0 / 8
    newton = shoot(run, np.array([x0]))
    watchdog = shoot(run, np.array([x0]), method="newton-watchdog")
    for report in (newton, watchdog):
        assert report.converged and abs(report.lambda0[0]) < 1e-10
    assert newton.steps == searched.steps and newton.rollouts == searched.rollouts
    assert watchdog.steps[:4] == ["relaxed"] * shooting.WATCHDOG_STEPS + [watchdog.steps[3]]
    assert watchdog.steps[3].startswith("restart")
    print(
        f"arctan from {x0}: backtracking {searched.iterations} iterations ({searched.rollouts} rollouts), "
        f"newton {newton.iterations} ({newton.rollouts}), "
        f"newton-watchdog {watchdog.iterations} ({watchdog.rollouts})"
    )


def test_a_non_finite_rollout_is_never_kept_as_a_full_step():
    """arctan, non-finite beyond |x| = 30: the full step from 10 (to -138) is refused and the
    line search backs off, without the solve stopping."""
    run = scalar(np.arctan, lambda x: 1.0 / (1.0 + x * x), limit=30.0)
    for method in ("newton", "newton-watchdog"):
        report = shoot(run, np.array([10.0]), method=method)
        assert report.converged and np.all(np.isfinite(report.residual_norms))
        assert report.steps[0] != "relaxed"


def test_the_watchdog_goes_back_when_its_full_steps_meet_a_singular_jacobian():
    """arctan from 3, its Jacobian made singular where the first full step lands (x = 3 - 10
    atan 3 = -9.49): the solve does not stop there but returns to 3 and backtracks."""
    x1 = 3.0 - 10.0 * np.arctan(3.0)

    def run(x, jacobian=False):
        J = 0.0 if abs(x[0] - x1) < 1e-9 else 1.0 / (1.0 + x[0] ** 2)
        return RolloutOutcome(np.arctan(x), residual_jacobian=np.array([[J]]) if jacobian else None)

    report = shoot(run, np.array([3.0]), method="newton-watchdog")
    assert report.steps[:2] == ["relaxed", "restart 0.25"]
    assert report.converged and abs(report.lambda0[0]) < 1e-10


# --- the planar 3R arm of issue 9 ---------------------------------------------------------------
def stall_problem(
    integrator="exact", method="newton", line_search=True, q0_deg=(26, 323, 63), center=(6.4, 4.7), radius=1.2, Q=900
):
    data = read_config("thesis_horizontal")
    data["robot"]["q0_deg"] = list(q0_deg)
    data["obstacles"] = [{"name": "ball", "shape": "sphere", "center": [*center, 0.0], "radius": radius}]
    data["path"].update(step=[-0.2838, 0.4117, 0.0], segments=11, dt=0.0024)
    data["scheme"] = {
        "name": "global-costate",
        "Q": [Q, Q],
        "R": [1, 1, 1],
        "cost": "quadratic",
        "integrator": integrator,
        "shooting": {"method": method, "line_search": line_search, "max_iterations": 50},
    }
    return build_problem(SceneConfig.model_validate(data), base_dir=ROOT)


@pytest.mark.slow
def test_planar_stall_case_converges_with_the_exact_integrator(backtracking):
    stalled = redundancy.solve(stall_problem()).shooting
    assert not stalled.converged and stalled.residual_norm > 1.0  # stalls at |lambda(t1)| ~ 2.5
    shooting.RELAX_BELOW["newton"] = 1.0 / 8
    undamped = redundancy.solve(stall_problem(line_search=False)).shooting
    report = redundancy.solve(stall_problem()).shooting
    watchdog = redundancy.solve(stall_problem(method="newton-watchdog")).shooting
    for r in (undamped, report, watchdog):
        assert r.converged and r.terminal_costate_norm <= 1e-10
    np.testing.assert_allclose(report.lambda0, undamped.lambda0, rtol=1e-8)
    assert report.iterations <= undamped.iterations + 5 and watchdog.iterations <= undamped.iterations
    print(
        f"planar stall, exact: backtracking stalls at {stalled.residual_norm:.2f} ({stalled.rollouts} "
        f"rollouts), undamped {undamped.iterations}/{undamped.rollouts}, newton "
        f"{report.iterations}/{report.rollouts}, newton-watchdog {watchdog.iterations}/{watchdog.rollouts}"
    )


@pytest.mark.slow
def test_planar_stall_case_with_the_one_step_integrator_needs_about_undamped_newtons_iterations(backtracking):
    slow = redundancy.solve(stall_problem("one-step")).shooting
    # 35 iterations and 251 rollouts to converge on one machine; on an AVX2 one, rounding takes
    # its line search elsewhere and 50 do not converge: slow either way
    assert slow.iterations >= 30 and slow.rollouts >= 150
    shooting.RELAX_BELOW["newton"] = 1.0 / 8
    undamped = redundancy.solve(stall_problem("one-step", line_search=False)).shooting
    report = redundancy.solve(stall_problem("one-step")).shooting
    watchdog = redundancy.solve(stall_problem("one-step", method="newton-watchdog")).shooting
    assert report.converged and watchdog.converged
    assert report.iterations <= undamped.iterations + 3 and watchdog.iterations <= undamped.iterations
    assert report.rollouts < slow.rollouts / 5
    print(
        f"planar stall, one-step integrator: backtracking {slow.iterations}/{slow.rollouts}, undamped "
        f"{undamped.iterations}/{undamped.rollouts}, newton {report.iterations}/{report.rollouts}, "
        f"newton-watchdog {watchdog.iterations}/{watchdog.rollouts}"
    )


# seeded variations of the stall case (numpy seed 0, see the report) where backtracking stalls
STALLS = {
    "2": dict(q0_deg=(27.8, 320.4, 65.9), center=(6.43, 4.54), radius=1.18, Q=758),
    "5": dict(q0_deg=(24.5, 322.9, 66.1), center=(6.75, 4.59), radius=1.22, Q=846),
    "16": dict(q0_deg=(27.8, 319.1, 65.1), center=(6.41, 5.04), radius=1.07, Q=1002),
    "28": dict(q0_deg=(22.1, 325.2, 66.8), center=(6.47, 4.56), radius=1.11, Q=951),
    "53": dict(q0_deg=(25.2, 320.9, 65.0), center=(6.51, 4.88), radius=1.07, Q=855),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", list(STALLS))
def test_variations_of_the_stall_case_converge(case):
    for method in ("newton", "newton-watchdog"):
        report = redundancy.solve(stall_problem(method=method, **STALLS[case])).shooting
        assert report.converged and report.terminal_costate_norm <= 1e-10, (method, report.message)
        print(f"variation {case} {method}: {report.iterations} iterations, {report.rollouts} rollouts")


# --- no change where backtracking already worked --------------------------------------------------
@pytest.mark.parametrize("integrator", ["exact", "one-step"])
@pytest.mark.parametrize("config", ["thesis_horizontal", "thesis_vertical", "thesis_diagonal"])
def test_newton_on_the_thesis_paths_is_unchanged(config, integrator, monkeypatch):
    def solve():
        problem = redundancy.load(config)
        base = make_scheme(problem).settings
        settings = dataclasses.replace(
            base, integrator=integrator, shooting=dataclasses.replace(base.shooting, method="newton")
        )
        return GlobalCostate(settings).solve(problem)

    result = solve()
    monkeypatch.setitem(shooting.RELAX_BELOW, "newton", 0.0)
    before = solve()
    assert result.converged and result.shooting.iterations <= 5
    assert result.shooting.residual_norms == before.shooting.residual_norms
    assert result.shooting.rollouts == before.shooting.rollouts
    np.testing.assert_array_equal(result.shooting.lambda0, before.shooting.lambda0)
    np.testing.assert_array_equal(result.trajectory.q, before.trajectory.q)


@pytest.mark.slow
def test_newton_on_a_panda_scene_keeps_the_reference_iterates():
    """panda_line_sphere cuts its first step: newton keeps it (a >= 1/8), the reference numbers
    stay; newton-watchdog keeps the full step instead and reaches the same lambda(t0)."""
    reference = np.load(ROOT / "tests" / "data" / "builtin_trajectories.npz")
    key = "panda_line_sphere__global-costate__"
    problem = redundancy.load("panda_line_sphere")
    report = redundancy.solve(problem).shooting
    assert report.steps[0] in ("damped 0.5", "damped 0.25", "damped 0.125")
    # the same iterates to rounding (machines differ in the last bits: 1.6e-15 seen)
    np.testing.assert_allclose(report.lambda0, reference[key + "lambda0"], rtol=1e-12, atol=1e-13)
    assert [report.iterations, report.rollouts] == reference[key + "counts"].tolist()
    watchdog = costate_scheme(problem, method="newton-watchdog").solve(problem).shooting
    assert watchdog.converged and watchdog.steps[0] == "relaxed" and watchdog.iterations <= report.iterations
    np.testing.assert_allclose(watchdog.lambda0, reference[key + "lambda0"], rtol=1e-9, atol=1e-9)


# --- newton-broyden --------------------------------------------------------------------------------
@pytest.mark.slow
def test_broyden_reaches_newtons_solution_with_fewer_rollouts_with_sensitivities():
    """On the thesis' horizontal path (exact integrator) and a shipped Panda problem, Broyden's
    updates reach the lambda(t0) exact Newton reaches, running fewer rollouts with sensitivities."""
    for problem in (
        redundancy.load("thesis_horizontal"),
        redundancy.load(SETS / "panda_position" / "panda_position_004.yaml"),
    ):
        scheme = make_scheme(problem)
        run = scheme.residual_map(problem)
        counts = {}

        def counted(method, run=run, scheme=scheme, problem=problem, counts=counts):  # called with method only
            calls = []

            def rollout(lam, jacobian):
                calls.append(jacobian)
                return run(lam, jacobian)

            report = shoot(rollout, np.zeros(scheme.costate_size(problem)), method=method, tol=1e-10)
            counts[method] = (sum(calls), len(calls))
            return report

        newton, broyden = counted("newton"), counted("newton-broyden")
        print(
            f"{problem.name}: (with sensitivities, all) newton {counts['newton']}, "
            f"broyden {counts['newton-broyden']}; steps {broyden.steps}"
        )
        assert newton.converged and broyden.converged and "broyden" in broyden.steps
        np.testing.assert_allclose(broyden.lambda0, newton.lambda0, rtol=1e-7, atol=1e-9 * np.abs(newton.lambda0).max())
        assert counts["newton-broyden"][0] < counts["newton"][0]
        assert broyden.rollouts == counts["newton-broyden"][1]


def test_broyden_from_a_given_jacobian_runs_no_rollout_with_sensitivities_when_its_steps_pay_off():
    """A linear residual r = A x - b from B = A: one step, one plain rollout after the first."""
    A = np.array([[3.0, 1.0], [1.0, 2.0]])
    b = np.array([1.0, -1.0])
    calls = []

    def run(x, jacobian=False):
        calls.append(jacobian)
        return RolloutOutcome(A @ x - b, residual_jacobian=A if jacobian else None)

    report = shoot(run, np.zeros(2), method="newton-broyden", jacobian=A)
    assert report.converged and report.iterations == 1 and calls == [False, False]
    np.testing.assert_allclose(report.lambda0, np.linalg.solve(A, b))
