"""The costate scheme's cost descended over the null-space controls by L-BFGS-B, with the
exact gradient of the adjoint sweep (Bryson and Ho's gradient method with quasi-Newton steps):
the direct scheme's optimiser, and the first-order step of the descended motion start.

``cost_of(alphas) -> CostEvaluation`` with its gradient (redundancy.solver.adjoint.evaluate_cost
through GlobalCostate.cost). The variables are scaled as ``z = sqrt(h) alpha`` (the control
term's Hessian is then R1, whatever the step h in s) and the cost by its value at the start, so
the tolerances are relative. A trial step whose rollout goes non-finite is a wall for the line
search; the answer is never worse than the start (L-BFGS-B returns its last iterate).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import NonFiniteRollout
from .adjoint import CostEvaluation

__all__ = ["Descent", "descend"]


@dataclass(frozen=True, eq=False)
class Descent:
    best: CostEvaluation  #: the cost, motion and gradient at the answer
    first: CostEvaluation  #: at the start
    converged: bool
    iterations: int
    evaluations: int  #: rollouts with the adjoint sweep
    message: str  #: L-BFGS-B's


def descend(
    cost_of,
    alphas0: np.ndarray,
    *,
    step_s: float,
    max_iterations: int,
    max_evaluations: int | None = None,
    tol: float = 1e-10,
    gradient_tol: float = 1e-8,
    memory: int = 20,
    on_iteration=None,
) -> Descent:
    """L-BFGS-B from ``alphas0`` (steps x nv) on ``cost_of`` (module docstring); ``step_s``: the
    rollout's step h; ``max_evaluations``: of ``cost_of`` (default 20 per iteration);
    ``on_iteration(iteration, evaluation)`` after each iteration. Raises
    NonFiniteRollout if the start's own rollout is not finite."""
    from scipy.optimize import minimize  # here: it would add seconds to every `import redundancy`

    shape, root_h = alphas0.shape, np.sqrt(step_s)
    first = cost_of(alphas0)
    cost_scale = abs(first.cost) if first.cost != 0.0 else 1.0
    cache = {alphas0.tobytes(): first}
    evaluations = [1]

    def evaluate(alphas):
        key = alphas.tobytes()
        if key not in cache:
            cache.clear()
            evaluations[0] += 1
            cache[key] = cost_of(alphas)
        return cache[key]

    def objective(z):
        try:
            ev = evaluate(z.reshape(shape) / root_h)
        except NonFiniteRollout:  # a trial step threw the arm away
            return 1e3 * (1.0 + abs(first.cost) / cost_scale), np.zeros_like(z)
        return ev.cost / cost_scale, (ev.gradient / root_h).ravel() / cost_scale

    iteration = [0]

    def callback(z):
        iteration[0] += 1
        if on_iteration is not None:
            on_iteration(iteration[0], evaluate(z.reshape(shape) / root_h))

    res = minimize(
        objective,
        (alphas0 * root_h).ravel(),
        jac=True,
        method="L-BFGS-B",
        callback=callback,
        options={
            "maxiter": max_iterations,
            "ftol": tol,
            "gtol": gradient_tol,
            "maxcor": memory,
            "maxfun": max_evaluations or 20 * max_iterations,
        },
    )
    try:
        best = evaluate(res.x.reshape(shape) / root_h)
    except NonFiniteRollout:  # only if it stopped on the wall
        best = first
    if best.cost > first.cost:
        best = first
    message = res.message if isinstance(res.message, str) else str(res.message)
    return Descent(best, first, bool(res.success), int(res.nit), evaluations[0], message)
