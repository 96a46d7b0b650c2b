"""Shooting on the initial costate: find lambda(t0) such that lambda(t1) = 0.

Robot-free: it sees only a *rollout*, a function from lambda(t0) (any dimension m) to a
:class:`RolloutOutcome` holding lambda(t1). This is the thesis' "variation of extremals"
(appendix A): guess lambda(t0), integrate state and costate forward, correct the guess from the
terminal costate, repeat.

Methods
-------
``thesis``
    The update of eq. (75), ``lambda0 <- lambda0 - Pp(t1)^-1 lambda(t1)``, with the influence
    matrices integrated as the thesis' program does (appendix C, lines 342-361), one Euler step
    per path step with the rollout's ``A_k = J_k R^-1 J_k^T`` (eqs. 66-68)::

        Px[k+1] = Px[k] + A_k Pp[k] dt,   Pp[k+1] = Pp[k] - Px[k] dt,   Px[0] = 0, Pp[0] = I.

    This is not eq. (73) as printed (``Pp' = -Q1 Px``), which diverges on the thesis' cases;
    the program's form converges linearly (about 30 iterations).
``newton``
    Newton on the rollout's true map lambda(t0) -> lambda(t1), with the Jacobian from central
    finite differences of whole rollouts (2 m extra rollouts per iteration).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

__all__ = ["RolloutOutcome", "ShootingReport", "shoot", "thesis_influence", "METHODS"]

METHODS = ("thesis", "newton")
Method = Literal["thesis", "newton"]


@dataclass(frozen=True, eq=False)
class RolloutOutcome:
    """What one rollout returns to the shooting solver."""

    terminal_costate: np.ndarray  #: lambda(t1), shape (m,)
    #: A_k = d2H/dlambda2 at steps k = 0..N-1, shape (N, m, m); needed by method ``thesis``
    costate_hessians: np.ndarray | None = None
    dt: float | None = None  #: step of the influence-matrix recursion (method ``thesis``)
    payload: Any = None  #: anything the caller wants back (e.g. the trajectory)


@dataclass(eq=False)
class ShootingReport:
    """Result of :func:`shoot`: the best lambda(t0) found and how it was reached."""

    method: str
    converged: bool
    iterations: int  #: updates of lambda(t0) made
    lambda0: np.ndarray  #: best initial costate found (the converged one if converged)
    outcome: RolloutOutcome  #: the rollout at ``lambda0``
    residual_norms: list[float] = field(default_factory=list)  #: |lambda(t1)| per iteration
    rollouts: int = 0  #: rollouts run in total, finite-difference ones included
    message: str = ""

    @property
    def terminal_costate_norm(self) -> float:
        return float(np.linalg.norm(self.outcome.terminal_costate))


def thesis_influence(costate_hessians: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Px(t1), Pp(t1) by the thesis program's recursion (see the module docstring)."""
    m = costate_hessians.shape[1]
    Px = np.zeros((m, m))
    Pp = np.eye(m)
    for A in costate_hessians:
        Px, Pp = Px + A @ Pp * dt, Pp - Px * dt
    return Px, Pp


def shoot(
    rollout: Callable[[np.ndarray], RolloutOutcome],
    lambda0: np.ndarray,
    *,
    method: Method = "newton",
    tol: float = 1e-10,
    max_iterations: int = 50,
    fd_step: float = 1e-6,
    progress: Callable[[int, float], None] | None = None,
) -> ShootingReport:
    """Solve lambda(t1)(lambda0) = 0 from the guess ``lambda0``.

    Stops when |lambda(t1)| <= ``tol`` (converged), after ``max_iterations`` updates, or when
    a rollout or an update is not finite (not converged); the report carries the best iterate.
    ``fd_step`` is the relative finite-difference step of method ``newton``.
    """
    if method not in METHODS:
        raise ValueError(f"unknown shooting method {method!r}; use one of {METHODS}")
    lam = np.array(lambda0, dtype=float)
    residuals: list[float] = []
    rollouts = 0
    best: tuple[float, np.ndarray, RolloutOutcome] | None = None
    message = ""
    iteration = 0
    while True:
        outcome = rollout(lam)
        rollouts += 1
        residual = np.asarray(outcome.terminal_costate, dtype=float)
        norm = float(np.linalg.norm(residual)) if np.all(np.isfinite(residual)) else float("inf")
        residuals.append(norm)
        if progress is not None:
            progress(iteration, norm)
        if best is None or norm < best[0]:
            best = (norm, lam.copy(), outcome)
        if norm <= tol:
            return ShootingReport(method, True, iteration, lam, outcome, residuals, rollouts,
                                  f"converged: |lambda(t1)| = {norm:.3g} <= {tol:g}")
        if not np.isfinite(norm):
            message = f"rollout not finite at iteration {iteration}"
            break
        if iteration >= max_iterations:
            message = f"not converged after {max_iterations} iterations"
            break
        if method == "thesis":
            if outcome.costate_hessians is None or outcome.dt is None:
                raise ValueError("method 'thesis' needs the rollout's costate_hessians and dt")
            _, jacobian = thesis_influence(outcome.costate_hessians, outcome.dt)
        else:
            jacobian = np.empty((lam.size, lam.size))
            for i in range(lam.size):
                h = fd_step * max(1.0, abs(lam[i]))
                e = np.zeros(lam.size)
                e[i] = h
                plus = rollout(lam + e).terminal_costate
                minus = rollout(lam - e).terminal_costate
                rollouts += 2
                jacobian[:, i] = (plus - minus) / (2.0 * h)
        try:
            step = np.linalg.solve(jacobian, residual)
        except np.linalg.LinAlgError:
            message = f"singular shooting Jacobian at iteration {iteration}"
            break
        if not np.all(np.isfinite(step)):
            message = f"update not finite at iteration {iteration}"
            break
        lam = lam - step
        iteration += 1
    norm, lam_best, outcome_best = best
    return ShootingReport(method, False, iteration, lam_best, outcome_best, residuals, rollouts,
                          f"{message}; best |lambda(t1)| = {norm:.3g} > tol {tol:g}")
