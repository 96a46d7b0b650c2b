"""The continuation's record (``Result.continuation``): one entry per shooting or start
(redundancy.solver.sections.ContinuationEntry), with its weight scale, kind, iterations, rollouts
and the minimum clearance of its motion as the clearance target counts it."""

from __future__ import annotations

import numpy as np

from ...solver.sections import ContinuationEntry
from ...solver.shooting import ShootingReport

__all__ = ["min_clearance", "trajectory_min_clearance", "continuation_entry", "start_entry", "stopped_entry"]


def min_clearance(report: ShootingReport) -> float:
    """The smallest clearance along the report's trajectory; -inf when no rollout was finite."""
    return trajectory_min_clearance(report.outcome.payload)


def trajectory_min_clearance(trajectory) -> float:
    """The smallest clearance along a Trajectory as the clearance target counts it (a self pair
    with the target added: it is held above 0); -inf for None (no finite rollout), inf without pairs."""
    if trajectory is None:
        return float("-inf")
    c = trajectory.target_clearance
    return float(c.min()) if c.size else float("inf")


def continuation_entry(scale: float, report: ShootingReport, kind: str = "step") -> ContinuationEntry:
    """The entry of one shooting at the weight scale ``scale``."""
    clearance = min_clearance(report)
    return ContinuationEntry(
        weight_scale=float(scale),
        converged=bool(report.converged),
        kind=kind,
        iterations=int(report.iterations),
        rollouts=int(report.rollouts),
        jacobian_rollouts=int(report.jacobian_rollouts),
        min_clearance=clearance if np.isfinite(clearance) else None,
    )


def start_entry(kind: str, scale: float, rollouts: int, jacobian_rollouts: int, motion) -> ContinuationEntry:
    """The entry of a start (redundancy.schemes.costate.starts) at the weight scale ``scale``,
    with the rollouts it took and the minimum clearance of ``motion`` (a Trajectory, or None)."""
    clearance = trajectory_min_clearance(motion)
    return ContinuationEntry(
        weight_scale=scale,
        converged=True,
        kind=kind,
        iterations=0,
        rollouts=rollouts,
        jacobian_rollouts=jacobian_rollouts,
        min_clearance=clearance if np.isfinite(clearance) else None,
    )


def stopped_entry(kind: str, scale: float | None, why) -> ContinuationEntry:
    """The entry of a start or shooting that stopped past its budget (``why``: the exception or
    message) at the weight scale ``scale`` (None: before it had one)."""
    return ContinuationEntry(weight_scale=scale, kind=kind, converged=False, stopped=str(why))
