"""The shooting solver, robot-free on a closed form, then on the thesis' three paths."""

from __future__ import annotations

import numpy as np
import pytest

import redundancy
from redundancy.solver.shooting import RolloutOutcome, influence_matrices, shoot

from helpers import costate_scheme


def linear_rollout(A, Q, c, x0, dt, N):
    """x[k+1] = x[k] + dt A lambda[k],  lambda[k+1] = lambda[k] - dt Q (x[k] - c); with
    ``jacobian`` the exact d lambda(t1)/d lambda0 from the variational equations."""

    def run(lam0, jacobian=False):
        m = len(lam0)
        x, lam = x0.copy(), lam0.copy()
        Sx, Sl = np.zeros((m, m)), np.eye(m)
        for _ in range(N):
            x, lam = x + dt * A @ lam, lam - dt * Q @ (x - c)
            Sx, Sl = Sx + dt * A @ Sl, Sl - dt * Q @ Sx
        return RolloutOutcome(
            lam, residual_jacobian=Sl if jacobian else None, costate_hessians=np.array([A] * N), dt=dt
        )

    return run


def closed_form_lambda0(A, Q, c, x0, dt, N):
    """lambda(t1) = M lambda0 + b is affine: solve M lambda0 = -b from the transition matrix."""
    m = len(x0)
    step = np.block([[np.eye(m), dt * A], [-dt * Q, np.eye(m)]])
    T = np.linalg.matrix_power(step, N)
    affine = np.zeros(2 * m)
    for _ in range(N):
        affine = step @ affine + np.concatenate([np.zeros(m), dt * Q @ c])
    M = T[m:, m:]
    b = T[m:, :m] @ x0 + affine[m:]
    return np.linalg.solve(M, -b)


@pytest.fixture
def linear_case():
    rng = np.random.default_rng(3)
    B = rng.normal(size=(2, 3))
    A = B @ B.T
    return dict(A=A, c=np.array([1.0, -2.0]), x0=np.array([0.3, 0.4]), dt=0.01, N=40)


def test_newton_solves_a_linear_problem_in_one_step_up_to_rounding(linear_case):
    Q = np.diag([30.0, 50.0])
    expected = closed_form_lambda0(Q=Q, **linear_case)
    report = shoot(
        linear_rollout(Q=Q, **linear_case), np.zeros(2), method="newton", sensitivities="finite-difference", tol=1e-10
    )
    assert report.converged and report.iterations <= 2
    # the first step is exact but for the finite-difference rounding (~1e-16 |lambda| / h)
    assert report.residual_norms[1] < 1e-6 * report.residual_norms[0]
    np.testing.assert_allclose(report.lambda0, expected, rtol=1e-9)


def test_newton_with_exact_sensitivities_solves_a_linear_problem_in_one_step(linear_case):
    Q = np.diag([30.0, 50.0])
    report = shoot(linear_rollout(Q=Q, **linear_case), np.zeros(2), method="newton", tol=1e-10)
    assert report.converged and report.iterations == 1 and report.rollouts == 2
    np.testing.assert_allclose(report.lambda0, closed_form_lambda0(Q=Q, **linear_case), rtol=1e-10)


def test_line_search_keeps_a_poor_jacobian_from_diverging():
    """A Newton step from a Jacobian 10x too small overshoots; the line search halves it."""

    def run(lam0, jacobian=False):
        r = np.tanh(lam0 - 1.0)
        jac = np.diag(0.1 / np.cosh(np.clip(lam0 - 1.0, -50, 50)) ** 2) if jacobian else None
        return RolloutOutcome(r, residual_jacobian=jac)

    plain = shoot(run, np.zeros(1), method="newton", line_search=False, max_iterations=20)
    searched = shoot(run, np.zeros(1), method="newton", line_search=True, max_iterations=60)
    assert not plain.converged
    assert searched.converged and searched.lambda0 == pytest.approx([1.0], abs=1e-9)


def test_thesis_influence_is_the_exact_jacobian_when_q_is_identity(linear_case):
    """The program integrates Pp' = -Px (no Q1): exact when Q1 = I, so one iteration suffices."""
    Q = np.eye(2)
    expected = closed_form_lambda0(Q=Q, **linear_case)
    report = shoot(linear_rollout(Q=Q, **linear_case), np.zeros(2), method="influence", tol=1e-10)
    assert report.converged and report.iterations == 1
    np.testing.assert_allclose(report.lambda0, expected, rtol=1e-9)


def test_thesis_influence_matches_finite_differences_of_the_linear_map(linear_case):
    A, dt, N = linear_case["A"], linear_case["dt"], linear_case["N"]
    run = linear_rollout(Q=np.eye(2), **linear_case)
    h = 1e-6
    fd = np.column_stack([(run(h * e).residual - run(-h * e).residual) / (2 * h) for e in np.eye(2)])
    _, Pp = influence_matrices(np.array([A] * N), dt)
    np.testing.assert_allclose(Pp, fd, atol=1e-8)


def test_thesis_method_converges_linearly_when_q_is_near_identity(linear_case):
    Q = np.diag([1.2, 0.8])
    expected = closed_form_lambda0(Q=Q, **linear_case)
    report = shoot(linear_rollout(Q=Q, **linear_case), np.zeros(2), method="influence", tol=1e-10, max_iterations=500)
    assert report.converged and report.iterations > 5
    np.testing.assert_allclose(report.lambda0, expected, rtol=1e-8)
    ratios = np.array(report.residual_norms[1:]) / np.array(report.residual_norms[:-1])
    assert np.all(ratios < 1.0)  # monotone decrease


def test_thesis_method_diverges_where_its_influence_matrices_are_poor(linear_case):
    """Its Pp omits Q1: with Q1 = 2 I on this system the iteration grows; Newton still converges."""
    Q = 2.0 * np.eye(2)
    thesis = shoot(linear_rollout(Q=Q, **linear_case), np.zeros(2), method="influence", max_iterations=30)
    newton = shoot(linear_rollout(Q=Q, **linear_case), np.zeros(2), method="newton", sensitivities="finite-difference")
    assert not thesis.converged and thesis.residual_norms[-1] > thesis.residual_norms[0]
    assert newton.converged
    np.testing.assert_allclose(newton.lambda0, closed_form_lambda0(Q=Q, **linear_case), rtol=1e-9)


def test_not_converged_is_reported_with_the_best_iterate(linear_case):
    Q = np.diag([30.0, 50.0])
    report = shoot(linear_rollout(Q=Q, **linear_case), np.zeros(2), method="influence", tol=1e-10, max_iterations=3)
    assert not report.converged
    assert report.iterations == 3 and len(report.residual_norms) == 4
    assert report.terminal_costate_norm == pytest.approx(min(report.residual_norms))
    assert "not converged" in report.message


def test_a_non_finite_rollout_stops_the_solve():
    def run(lam0, jacobian=False):
        return RolloutOutcome(np.array([np.nan, 1.0]))

    report = shoot(run, np.zeros(2), method="newton", max_iterations=10)
    assert not report.converged and report.rollouts == 1
    assert "not finite" in report.message


@pytest.mark.parametrize("config", ["thesis_horizontal", "thesis_vertical", "thesis_diagonal"])
def test_thesis_and_newton_agree_and_newton_needs_at_most_6_iterations(config):
    problem = redundancy.load(config)
    reports = {}
    for method in ("influence", "newton"):
        reports[method] = costate_scheme(problem, method=method).solve(problem).shooting
    print(
        f"{config}: influence {reports['influence'].iterations} iterations, "
        f"newton {reports['newton'].iterations} iterations"
    )
    assert reports["influence"].converged and reports["newton"].converged
    assert reports["newton"].iterations <= 6
    np.testing.assert_allclose(reports["newton"].lambda0, reports["influence"].lambda0, rtol=1e-8, atol=1e-8)
