"""Shooting on the initial costate: find lambda(t0) such that lambda(t1) = 0.

Robot-free: it sees only a *rollout*, a function from lambda(t0) (any dimension m) to a
:class:`RolloutOutcome` holding lambda(t1). This is the thesis' "variation of extremals"
(appendix A): guess lambda(t0), integrate state and costate forward, correct the guess from the
terminal costate, repeat.

Methods
-------
``influence``
    The thesis' update, eq. (75), ``lambda0 <- lambda0 - Pp(t1)^-1 lambda(t1)``, with the influence
    matrices integrated as the thesis' program does (appendix C, lines 342-361), one Euler step
    per path step with the rollout's ``A_k = J_k R^-1 J_k^T`` (eqs. 66-68)::

        Px[k+1] = Px[k] + A_k Pp[k] dt,   Pp[k+1] = Pp[k] - Px[k] dt,   Px[0] = 0, Pp[0] = I.

    This is not eq. (73) as printed (``Pp' = -Q1 Px``), which diverges on the thesis' cases;
    the program's form converges linearly (about 30 iterations).
``newton``
    Newton on the rollout's true map lambda(t0) -> residual r, with the Jacobian J either exact
    (the rollout propagates its variational equations: ``sensitivities="exact"``) or from central
    finite differences of whole rollouts (``"finite-difference"``, 2 m extra rollouts per
    iteration). The step ``d = J^-1 r`` is globalised by a backtracking line search with a
    watchdog (Chamberlain, Powell, Lemarechal and Pedersen 1982)::

        lambda0 <- lambda0 - a d,   a = 1, 1/2, ... until |r(lambda0 - a d)| < (1 - 1e-4 a) |r|

    Where the search would cut the step below ``a = 1/8`` (a valley of |r| in which damped
    steps stall) the full step is kept instead ("relaxed") and so are up to
    ``WATCHDOG_STEPS - 1`` more full steps, whatever |r| does. If none of them brings
    |r| < (1 - 1e-4) |r_c| of the checkpoint c (the point where the search was left) or one meets
    a non-finite rollout or a singular J, the iteration goes back to c and resumes its search
    from a/2 ("restart"); with a >= 1/8 it is plain backtracking. ``line_search=False`` gives
    undamped Newton. (A trust region or Levenberg-Marquardt step decreases |r| monotonically too
    and is drawn into the same valleys: non-zero local minima of |r| where J is near singular;
    leaving one needs non-monotone steps.)
``newton-watchdog``
    The same with the full step kept as soon as it fails the test (the watchdog alone, as
    Chamberlain et al.): fewer rollouts on valleys, other iterates where the search halves once.
``newton-broyden``
    Newton whose Jacobian is updated by Broyden's rank-one formula (Broyden 1965, the "good"
    update) instead of a rollout with sensitivities: from the exact J (or a given one, e.g. the
    previous continuation step's), each update costs one plain rollout::

        d = B^-1 r,  lambda0 <- lambda0 - d,  B <- B + (r' - r + B d) (-d)^T / d^T d

    kept while |r'| <= BROYDEN_DECREASE |r|. Where a step does not, B is refreshed by one
    rollout with sensitivities at lambda0 and the step retried, backtracked as ``newton``'s line
    search if it must be, down to a = 1/8 (and B updated along it); where none of those decreases
    |r| (a valley: shorter steps stall there), ``newton`` (its watchdog) goes on.

Every update is named in ``ShootingReport.steps``: "full", "damped a", "relaxed", "restart a",
"broyden" (a quasi-Newton step), "refresh" (a new exact J, no update).

The residual is lambda(t1) - lambda_f: lambda_f = 0 without a terminal cost (eq. 23), or
-dh/dx_k(t1) with one (eq. A.1-4b). Method ``influence`` then uses eq. (A.3-20),
``lambda0 <- lambda0 - (Pp - dlambda_f/dx Px)^-1 residual``, when the rollout gives
``terminal_hessian`` (dlambda_f/dx); with the program's Pp (no Q1) that update diverges on the
planar cases, so the global scheme asks for ``newton`` with a terminal cost.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

__all__ = ["RolloutOutcome", "ShootingReport", "shoot", "influence_matrices"]

from ..settings import SENSITIVITIES, SHOOTING_METHODS as METHODS

WATCHDOG_STEPS = 3  #: full steps kept without sufficient decrease before the watchdog fires
BROYDEN_DECREASE = 0.5  #: a quasi-Newton step is kept when it at least halves |residual|
#: the line search keeps the full step instead when it would cut the step below this
RELAX_BELOW = {"newton": 1.0 / 8, "newton-watchdog": 1.0}
Method = Literal["influence", "newton", "newton-watchdog", "newton-broyden"]


@dataclass(frozen=True, eq=False)
class RolloutOutcome:
    """What one rollout returns to the shooting solver."""

    residual: np.ndarray  #: lambda(t1) - lambda_f, shape (m,); zero at the solution
    terminal_costate: np.ndarray | None = None  #: lambda(t1) (default: the residual)
    residual_jacobian: np.ndarray | None = None  #: d residual / d lambda0 (m x m), if exact
    #: A_k = d2H/dlambda2 at steps k = 0..N-1, shape (N, m, m); needed by method ``influence``
    costate_hessians: np.ndarray | None = None
    dt: float | None = None  #: step of the influence-matrix recursion (method ``influence``)
    #: d lambda_f / d x_k(t1) (m x m): the terminal-cost term of eq. (A.3-20), method ``influence``
    terminal_hessian: np.ndarray | None = None
    payload: Any = None  #: anything the caller wants back (e.g. the trajectory)
    failure: str | None = None  #: why the rollout gave no finite residual, if it did not
    jacobian_extra: Any = None  #: anything else the caller computes with the Jacobian (e.g. a continuation's tangent)
    motion: Any = None  #: the rollout and its dynamics, where they recorded the motion (e.g. for its cost)

    def __post_init__(self):
        if self.terminal_costate is None:
            object.__setattr__(self, "terminal_costate", self.residual)


@dataclass(eq=False)
class ShootingReport:
    """Result of :func:`shoot`: the best lambda(t0) found and how it was reached."""

    method: str
    converged: bool
    iterations: int  #: updates of lambda(t0) made
    lambda0: np.ndarray  #: best initial costate found (the converged one if converged)
    outcome: RolloutOutcome  #: the rollout at ``lambda0``
    residual_norms: list[float] = field(default_factory=list)  #: |residual| per iteration
    rollouts: int = 0  #: rollouts run in total, finite-difference ones included
    message: str = ""
    #: per update: "full" (the Newton step, accepted by the line search), "damped a" (cut to
    #: a), "relaxed" (a full step under the watchdog), "restart a" (back to the watchdog's
    #: checkpoint, its step cut to a)
    steps: list[str] = field(default_factory=list)
    #: (lambda0, outcome) of the last rollout run with its Jacobian: at the converged lambda0
    #: when the last step was a full one, else one step before it
    jacobian_point: tuple[np.ndarray, RolloutOutcome] | None = None
    #: of ``rollouts``, those run with sensitivities (the exact Jacobian; about 4 plain ones each
    #: on a 7-DOF arm)
    jacobian_rollouts: int = 0
    #: ``newton-broyden``'s B after its last update (an estimate of J at ``lambda0``), or None
    broyden_jacobian: np.ndarray | None = None

    @property
    def jacobian_at_solution(self) -> np.ndarray | None:
        """d residual / d lambda0 at ``lambda0``: the exact one if the last rollout with
        sensitivities was there, else Broyden's estimate (``broyden_jacobian``), else None."""
        point = self.jacobian_point
        if point is not None and np.array_equal(point[0], self.lambda0) and point[1].residual_jacobian is not None:
            return point[1].residual_jacobian
        return self.broyden_jacobian

    @property
    def newton_iterations(self) -> int:
        """Updates made with an exact (or finite-difference) Jacobian: all but the Broyden
        steps (a "refresh" entry makes no update)."""
        return sum(step not in ("broyden", "refresh") for step in self.steps)

    @property
    def terminal_costate_norm(self) -> float:  # |lambda(t1)|
        return float(np.linalg.norm(self.outcome.terminal_costate))

    @property
    def residual_norm(self) -> float:  # |lambda(t1) - lambda_f|: what convergence is judged on
        return float(np.linalg.norm(self.outcome.residual))


def influence_matrices(costate_hessians: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Px(t1), Pp(t1) by the thesis program's recursion (see the module docstring)."""
    m = costate_hessians.shape[1]
    Px, Pp = np.zeros((m, m)), np.eye(m)
    for A in costate_hessians:
        Px, Pp = Px + A @ Pp * dt, Pp - Px * dt
    return Px, Pp


def shoot(  # noqa: C901, PLR0912, PLR0915  one damped Newton loop: the watchdog's checkpoint, the line search, the best iterate and the counts are its shared state
    rollout: Callable[[np.ndarray, bool], RolloutOutcome],
    lambda0: np.ndarray,
    *,
    method: Method = "newton",
    sensitivities: str = "exact",
    tol: float = 1e-10,
    max_iterations: int = 50,
    fd_step: float = 1e-6,
    line_search: bool = True,
    progress: Callable[[int, float], None] | None = None,
    jacobian: np.ndarray | None = None,
    outcome: RolloutOutcome | None = None,
) -> ShootingReport:
    """Solve residual(lambda0) = 0 from the guess ``lambda0``.

    ``rollout(lambda0, jacobian)`` runs one rollout; with ``jacobian=True`` it must fill
    ``residual_jacobian`` (used by newton with exact sensitivities, asked for at full steps and
    at the points it accepts: the shorter line-search trials run without it). Stops when
    |residual| <= ``tol`` (converged), after ``max_iterations`` updates,
    or when a rollout or an update is not finite or J singular (not converged; under the
    watchdog it goes back to the checkpoint instead); the report carries the best iterate.
    ``fd_step`` is the relative finite-difference step. ``jacobian``: the first B of ``newton-broyden``
    (default: the exact one at ``lambda0``). ``outcome``: the rollout at ``lambda0`` if already run
    (used by newton if it has the Jacobian, by newton-broyden with ``jacobian``).
    """
    if method not in METHODS:
        raise ValueError(f"unknown shooting method {method!r}; use one of {METHODS}")
    if sensitivities not in SENSITIVITIES:
        raise ValueError(f"unknown sensitivities {sensitivities!r}; use one of {SENSITIVITIES}")
    if method == "newton-broyden":
        return _broyden(
            rollout,
            lambda0,
            jacobian=jacobian,
            sensitivities=sensitivities,
            tol=tol,
            max_iterations=max_iterations,
            fd_step=fd_step,
            line_search=line_search,
            progress=progress,
            outcome=outcome,
        )
    exact = method.startswith("newton") and sensitivities == "exact"
    relax_below = RELAX_BELOW.get(method, 0.0)
    steps: list[str] = []
    checkpoint: tuple[float, np.ndarray, np.ndarray, float] | None = None  # |r|, lambda0, step, alpha
    relaxed = 0  # full steps taken since the checkpoint (0: not watching)
    lam = np.array(lambda0, dtype=float)
    residuals: list[float] = []
    rollouts = 0
    best: tuple[float, np.ndarray, RolloutOutcome] | None = None
    jacobian_point, jacobian_rollouts = None, 0

    def evaluate(point: np.ndarray, jacobian: bool = False) -> tuple[RolloutOutcome, float]:
        nonlocal rollouts, jacobian_point, jacobian_rollouts
        outcome = rollout(point, jacobian)
        rollouts += 1
        jacobian_rollouts += bool(jacobian)
        if jacobian and outcome.residual_jacobian is not None:
            jacobian_point = (np.array(point, dtype=float), outcome)
        return outcome, _norm(outcome.residual)

    if outcome is None or (exact and outcome.residual_jacobian is None):
        outcome, norm = evaluate(lam, exact)
    else:  # the rollout at lambda0 is known
        norm, jacobian_point = _norm(outcome.residual), (lam.copy(), outcome) if exact else None
    message = ""
    iteration = 0
    while True:
        residual = np.asarray(outcome.residual, dtype=float)
        residuals.append(norm)
        if progress is not None:
            progress(iteration, norm)
        if best is None or norm < best[0]:
            best = (norm, lam.copy(), outcome)
        if norm <= tol:
            return ShootingReport(
                method,
                True,
                iteration,
                lam,
                outcome,
                residuals,
                rollouts,
                f"converged: |residual| = {norm:.3g} <= {tol:g}",
                steps,
                jacobian_point,
                jacobian_rollouts,
            )
        if not np.isfinite(norm):
            message = f"rollout not finite at iteration {iteration}" + (
                f" ({outcome.failure})" if outcome.failure else ""
            )
            break
        if iteration >= max_iterations:
            message = f"not converged after {max_iterations} iterations"
            break
        if method == "influence":
            if outcome.costate_hessians is None or outcome.dt is None:
                raise ValueError("method 'influence' needs the rollout's costate_hessians and dt")
            Px, Pp = influence_matrices(outcome.costate_hessians, outcome.dt)
            jacobian = Pp if outcome.terminal_hessian is None else Pp - outcome.terminal_hessian @ Px
        elif exact:
            if outcome.residual_jacobian is None:  # trial points are run without sensitivities
                outcome, norm = evaluate(lam, True)
            jacobian = outcome.residual_jacobian
        else:
            jacobian = _finite_difference_jacobian(rollout, lam, fd_step)
            rollouts += 2 * lam.size
        try:
            step = np.linalg.solve(jacobian, residual)
            problem = None if np.all(np.isfinite(step)) else "update not finite"
        except np.linalg.LinAlgError:
            problem = "singular shooting Jacobian"
        if relaxed and norm < (1.0 - 1e-4) * checkpoint[0]:
            relaxed = 0  # the full steps reached a sufficient decrease: go on from here
        if relaxed and relaxed < WATCHDOG_STEPS and problem is None:
            trial, trial_norm = evaluate(lam - step, exact)  # one more full step, kept as it is
            if np.isfinite(trial_norm):
                relaxed += 1
                steps.append("relaxed")
                lam, outcome, norm = lam - step, trial, trial_norm
                iteration += 1
                continue
        if relaxed:  # the watchdog fires: back to the checkpoint, resume its line search
            norm, lam, step, alpha = checkpoint
            relaxed, kind, alpha = 0, "restart", alpha / 2.0
            trial, trial_norm = evaluate(lam - alpha * step)
        elif problem is not None:
            message = f"{problem} at iteration {iteration}"
            break
        else:
            alpha, kind = 1.0, "damped"
            # the full step with its Jacobian: accepted (as most are), the next iteration needs it
            trial, trial_norm = evaluate(lam - step, exact)
            full = trial, trial_norm
        if method.startswith("newton") and line_search:
            while not trial_norm < (1.0 - 1e-4 * alpha) * norm and alpha > 1.0 / 256:
                if kind == "damped" and alpha / 2.0 < relax_below and np.isfinite(full[1]):
                    # a stall: keep the full step instead, watched for WATCHDOG_STEPS steps
                    checkpoint, relaxed = (norm, lam.copy(), step, alpha), 1
                    alpha, (trial, trial_norm), kind = 1.0, full, "relaxed"
                    break
                alpha /= 2.0
                trial, trial_norm = evaluate(lam - alpha * step)
        steps.append(kind if kind == "relaxed" else "full" if alpha == 1.0 else f"{kind} {alpha:g}")
        lam = lam - alpha * step
        outcome, norm = trial, trial_norm
        iteration += 1
    norm, lam_best, outcome_best = best
    return ShootingReport(
        method,
        False,
        iteration,
        lam_best,
        outcome_best,
        residuals,
        rollouts,
        f"{message}; best |residual| = {norm:.3g} > tol {tol:g}",
        steps,
        jacobian_point,
        jacobian_rollouts,
    )


def _broyden(  # noqa: PLR0915  one quasi-Newton loop sharing B, the iterate and the counts, and its hand-over to newton
    rollout,
    lambda0,
    *,
    jacobian,
    sensitivities,
    tol,
    max_iterations,
    fd_step,
    line_search,
    progress,
    outcome=None,
) -> ShootingReport:
    """Method ``newton-broyden`` (module docstring): quasi-Newton steps while they halve
    |residual|, then ``newton`` from the last point if a fresh exact step does not."""
    exact = sensitivities == "exact"
    lam = np.array(lambda0, dtype=float)
    rollouts, steps, residuals = 0, [], []
    jacobian_point, jacobian_rollouts = None, 0

    def evaluate(point, with_jacobian):
        nonlocal rollouts, jacobian_point, jacobian_rollouts
        outcome = rollout(point, with_jacobian and exact)
        rollouts += 1
        jacobian_rollouts += bool(with_jacobian and exact)
        if with_jacobian and not exact:
            outcome = dataclasses.replace(
                outcome, residual_jacobian=_finite_difference_jacobian(rollout, point, fd_step)
            )
            rollouts += 2 * point.size
        if with_jacobian and outcome.residual_jacobian is not None:
            jacobian_point = (np.array(point, dtype=float), outcome)
        return outcome, _norm(outcome.residual)

    if outcome is None or jacobian is None:
        outcome, norm = evaluate(lam, jacobian is None)
    else:  # the rollout at lambda0 is known
        norm = _norm(outcome.residual)
    B = outcome.residual_jacobian if jacobian is None else np.array(jacobian, dtype=float)
    fresh = jacobian is None  # B is the exact J at lam
    iteration, message = 0, ""
    while True:
        residuals.append(norm)
        if progress is not None:
            progress(iteration, norm)
        if norm <= tol:
            return ShootingReport(
                "newton-broyden",
                True,
                iteration,
                lam,
                outcome,
                residuals,
                rollouts,
                f"converged: |residual| = {norm:.3g} <= {tol:g}",
                steps,
                jacobian_point,
                jacobian_rollouts,
                B,
            )
        if not np.isfinite(norm) or iteration >= max_iterations or B is None:
            message = (
                "rollout not finite"
                if not np.isfinite(norm)
                else f"not converged after {max_iterations} iterations"
                if B is not None
                else "no Jacobian"
            )
            break
        try:
            step = np.linalg.solve(B, outcome.residual)
        except np.linalg.LinAlgError:
            step = None
        trial = trial_norm = None
        if step is not None and np.all(np.isfinite(step)):
            trial, trial_norm = evaluate(lam - step, False)
        if trial is not None and trial_norm <= BROYDEN_DECREASE * norm:
            B = B + np.outer(trial.residual - outcome.residual + B @ step, -step) / (step @ step)
            lam, outcome, norm, fresh = lam - step, trial, trial_norm, False
            steps.append("broyden")
            iteration += 1
            continue
        if not fresh:  # a new exact J here, and the step again
            residuals.pop()
            outcome, norm = evaluate(lam, True)
            B, fresh = outcome.residual_jacobian, True
            steps.append("refresh")
            continue
        # the exact Newton step: backtracking as newton's line search, B updated along the step
        alpha = 1.0
        while trial is not None and not trial_norm < (1.0 - 1e-4 * alpha) * norm and alpha > RELAX_BELOW["newton"]:
            alpha /= 2.0
            trial, trial_norm = evaluate(lam - alpha * step, False)
        if trial is not None and trial_norm < (1.0 - 1e-4 * alpha) * norm:
            d = -alpha * step
            B = B + np.outer(trial.residual - outcome.residual - B @ d, d) / (d @ d)
            lam, outcome, norm, fresh = lam + d, trial, trial_norm, False
            steps.append("full" if alpha == 1.0 else f"damped {alpha:g}")
            iteration += 1
            continue
        # a valley of |r| (no step down to 1/8 decreases it): the globalised Newton (its watchdog) takes over
        rest = shoot(
            rollout,
            lam,
            method="newton",
            sensitivities=sensitivities,
            tol=tol,
            outcome=outcome,
            max_iterations=max_iterations - iteration,
            fd_step=fd_step,
            line_search=line_search,
            progress=None if progress is None else (lambda i, n: progress(iteration + i, n)),  # noqa: B023  called within this shoot()
        )
        best = rest if rest.residual_norm <= norm or not np.isfinite(norm) else None
        return ShootingReport(
            "newton-broyden",
            rest.converged,
            iteration + rest.iterations,
            rest.lambda0 if best else lam,
            rest.outcome if best else outcome,
            residuals[:-1] + rest.residual_norms,
            rollouts + rest.rollouts,
            rest.message if best else f"{rest.message}; the quasi-Newton iterate was better",
            steps + rest.steps,
            rest.jacobian_point or jacobian_point,
            jacobian_rollouts + rest.jacobian_rollouts,
        )
    return ShootingReport(
        "newton-broyden",
        False,
        iteration,
        lam,
        outcome,
        residuals,
        rollouts,
        f"{message}; best |residual| = {norm:.3g} > tol {tol:g}",
        steps,
        jacobian_point,
        jacobian_rollouts,
    )


def _norm(residual) -> float:  # |r|, inf where not finite
    r = np.asarray(residual, dtype=float)
    return float(np.linalg.norm(r)) if np.all(np.isfinite(r)) else float("inf")


def _finite_difference_jacobian(rollout, point: np.ndarray, fd_step: float) -> np.ndarray:
    """d residual / d lambda0 by central differences of whole rollouts (2 m of them), the step
    ``fd_step`` relative to each |lambda0_i| (at least fd_step)."""
    jacobian = np.empty((point.size, point.size))
    for i in range(point.size):
        h = fd_step * max(1.0, abs(point[i]))
        e = np.zeros(point.size)
        e[i] = h
        jacobian[:, i] = (rollout(point + e, False).residual - rollout(point - e, False).residual) / (2.0 * h)
    return jacobian
