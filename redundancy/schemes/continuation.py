"""The continuation's pieces: lambda0 predicted along the weight scale (by extrapolation or along
the tangent of the curve of extremals), the minimum clearance of a shooting, and its record."""

from __future__ import annotations

import numpy as np

from ..solver.shooting import ShootingReport

__all__ = ["predict", "tangent", "min_clearance", "continuation_entry"]


def predict(accepted: list, trial_log: float) -> np.ndarray:
    """lambda0 at log scale ``trial_log`` from the converged ones: lambda0 / scale (the costate
    grows with the weights) extrapolated linearly in log scale from the last two, or held."""
    ell1, r1 = accepted[-1]
    g1 = r1.lambda0 / np.exp(ell1)
    if len(accepted) > 1:
        ell0, r0 = accepted[-2]
        g1 = g1 + (g1 - r0.lambda0 / np.exp(ell0)) * (trial_log - ell1) / (ell1 - ell0)
    return np.exp(trial_log) * g1


def min_clearance(report: ShootingReport) -> float:
    """The smallest clearance along the report's trajectory; -inf when no rollout was finite."""
    trajectory = report.outcome.payload
    if trajectory is None:
        return float("-inf")
    c = trajectory.clearance
    return float(c.min()) if c.size else float("inf")


def continuation_entry(scale: float, report: ShootingReport, kind: str = "step") -> dict:
    clearance = min_clearance(report)
    return {"weight_scale": float(scale), "converged": bool(report.converged), "kind": kind,
            "iterations": int(report.iterations), "rollouts": int(report.rollouts),
            "jacobian_rollouts": int(report.jacobian_rollouts),
            "min_clearance": clearance if np.isfinite(clearance) else None}


def tangent(report: ShootingReport) -> tuple[np.ndarray, float] | None:
    """(d lambda0 / d log s, d min clearance / d log s) along the curve of extremals r(lambda0,
    log s) = 0 at the report's solution: ``J dlambda0 = -dr/dlog s`` and ``dg = g_s + g_lambda
    dlambda0``, from the sensitivities of the report's last rollout with its Jacobian (at the
    solution, or one Newton step before it); None without them."""
    point = report.jacobian_point
    if not report.converged or point is None or point[1].jacobian_extra is None:
        return None
    outcome, extra = point[1], point[1].jacobian_extra
    try:
        direction = -np.linalg.solve(outcome.residual_jacobian, extra["d_residual"])
    except np.linalg.LinAlgError:
        return None
    slope = float(extra["d_clearance"][-1] + extra["d_clearance"][:-1] @ direction)
    if not (np.all(np.isfinite(direction)) and np.isfinite(slope)):
        return None
    return direction, slope
